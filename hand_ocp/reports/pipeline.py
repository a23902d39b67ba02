"""Joint angles -> torques -> lengths and moment arms -> activations and forces, every stage written.

The data flow of the thesis' block diagram (Fig 1.2) from model 2 on: :func:`run` takes a
motion (joint angles over time) and writes

* ``joint_angles.mot`` (OpenSim motion, degrees) with the smoothing-spline ``v`` and ``a`` in
  ``joint_velocities.sto`` / ``joint_accelerations.sto`` (rad/s, rad/s²);
* ``joint_torques.sto``: per joint ``<joint>_link`` (Eq 2.29b), ``<joint>_passive`` (applied by
  the tissues) and ``<joint>_required`` (what the muscles must supply), N·m;
* ``musculotendon.csv`` / ``.npz``: ``l_mt``, ``ldot_mt`` and ``J`` (exact AD);
* ``activations_activation.sto``, ``activations_force.sto``, ``activations_reserve.sto``;
* ``pipeline_summary.png`` and the summary rows it returns.

``hand-ocp pipeline --markers`` first turns markers into joint angles with the optimal marker
IK of :mod:`hand_ocp.kinematics`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from hand_ocp import checks, io
from hand_ocp.activation_estimation import derivatives_from_spline
from hand_ocp.kinematics import singular_message
from hand_ocp.musculotendon_paths import length_rate
from hand_ocp.reports import figures as plots


def run(hand, t, q, out_dir, mode="frame", dofs=None, convention="physical", progress=None, stage=None, max_iter=500):
    """Run every stage on a motion and write its outputs into ``out_dir``.

    Parameters
    ----------
    hand : Hand
        With muscle paths and Hill parameters.
    t : numpy.ndarray, shape (T,)
        s, T >= 5.
    q : numpy.ndarray, shape (T, nq)
        rad.
    out_dir : str or Path
    mode, dofs, convention, max_iter : passed to :meth:`Hand.estimate_activations`.
    progress : callable, optional
        Per-frame callback of the estimation (frame mode).
    stage : callable, optional
        ``stage(name)`` when a stage starts.

    Returns
    -------
    rows : list of dict
        One summary row per stage: ``stage``, ``seconds``, ``outputs`` (paths),
        ``summary`` (one line of text).
    result : ActivationResult
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = stage or (lambda name: None)
    rows = []

    def record(name, start, outputs, summary):
        rows.append({"stage": name, "seconds": time.perf_counter() - start, "outputs": [str(p) for p in outputs], "summary": summary})

    say("kinematics: joint velocities and accelerations")
    tic = time.perf_counter()
    q = np.atleast_2d(checks.states(q, hand.joint_names, "q"))
    v, a = derivatives_from_spline(np.asarray(t, float), q, names=hand.joint_names)
    names = hand.joint_names
    files = [
        io.write_storage(out / "joint_angles.mot", t, {n: np.degrees(q[:, j]) for j, n in enumerate(names)}, name="joint angles", in_degrees=True),
        io.write_storage(out / "joint_velocities.sto", t, {n: v[:, j] for j, n in enumerate(names)}, name="joint velocities (rad/s)"),
        io.write_storage(out / "joint_accelerations.sto", t, {n: a[:, j] for j, n in enumerate(names)}, name="joint accelerations (rad/s2)"),
    ]
    record("joint angles -> v, a (smoothing spline)", tic, files, f"{len(t)} frames, {hand.nq} DoFs")

    say("skeletal dynamics: link, passive and required torques")
    tic = time.perf_counter()
    tau_link = hand.inverse_dynamics(q, v, a)
    tau_passive = hand.passive_torque(q, v)
    tau = hand.joint_torque(q, v, a, convention=convention)
    columns = {}
    for j, n in enumerate(names):
        columns[f"{n}_link"], columns[f"{n}_passive"], columns[f"{n}_required"] = tau_link[:, j], tau_passive[:, j], tau[:, j]
    files = [io.write_storage(out / "joint_torques.sto", t, columns, name="joint torques (N·m)")]
    jmax = int(np.argmax(np.abs(tau).max(axis=0)))
    record("torques (Eq 2.29)", tic, files, f"max |required| {np.abs(tau).max():.3f} N·m at {names[jmax]}")

    say("musculotendon kinematics: lengths and exact moment arms")
    tic = time.perf_counter()
    lengths = hand.musculotendon_length(q)
    J = hand.moment_arms(q)
    ldot = length_rate(J, v)
    files = list(io.write_moment_arms(out / "musculotendon", t, q, lengths, ldot, J, hand.path_names, names, "ad", "ldot uses q' of the smoothing spline."))
    record("lengths, moment arms (Eqs 3.1, 3.13, 3.16)", tic, files, f"l_mt {lengths.min() * 1e3:.1f}-{lengths.max() * 1e3:.1f} mm, max |J| {np.abs(J).max() * 1e3:.1f} mm")

    say(f"activation estimation ({mode} mode)")
    tic = time.perf_counter()
    res = hand.estimate_activations(t, q, v, a, mode=mode, dofs=dofs, convention=convention, progress=progress, max_iter=max_iter)
    files = list(io.write_activations(out / "activations", res))
    record(
        "activations, forces (Eq 3.31)",
        tic,
        files,
        f"{int(res.success.sum())}/{len(t)} frames converged, peak u {res.u.max():.2f}, peak |reserve| {np.abs(res.reserve).max():.2e} N·m",
    )

    say("plots")
    tic = time.perf_counter()
    l_norm = hand.normalised_muscle_length(q)
    fig = plots.pipeline_summary(t, q, tau, l_norm, res, names, hand.path_names)
    files = [plots.save(fig, out / "pipeline_summary.png")]
    record("summary figure", tic, files, "angles, torques, l_m/l_m,o, activations")
    return rows, res


def format_summary(rows):
    """The summary rows as a fixed-width table."""
    lines = [f"{'stage':<44} {'time [s]':>9}  result"]
    for r in rows:
        lines.append(f"{r['stage']:<44} {r['seconds']:9.2f}  {r['summary']}")
    return "\n".join(lines)


def kinematics_summary(res, X):
    """Marker-IK result as text: RMS and max E_i per marker (mm), missing frames, gaps, singular
    frames and angles outside the range of motion (``X``: the measured markers (T, n, 3))."""
    from_thesis = res.method == "thesis"
    w = max([6] + [len(n) for n in res.marker_names])
    lines = [f"{'marker':<{w}} {'RMS E_i [mm]':>12} {'max E_i [mm]':>12} {'missing frames':>15}"]
    for i, name in enumerate(res.marker_names):
        e = res.marker_error[:, i]
        seen = np.isfinite(e)
        rms = np.sqrt(np.mean(e[seen] ** 2)) * 1e3 if seen.any() else float("nan")
        mx = np.max(e[seen]) * 1e3 if seen.any() else float("nan")
        lines.append(f"{name:<{w}} {rms:12.3f} {mx:12.3f} {int(np.isnan(X[:, i]).any(axis=1).sum()):15d}")
    for name, runs in res.gaps.items():
        lines.append(f"gap: {name} missing in frames " + ", ".join(f"{a}-{b - 1}" for a, b in runs) + (" (the angles that need it are NaN there in the .mot)" if from_thesis else " (bridged)"))
    for code, frames in res.singular.items():
        lines.append(f"note: {singular_message(code)}: {len(frames)} frame(s), first {frames[:5].tolist()}")
    for joint, frames in res.out_of_range.items():
        lines.append(f"warning: {joint} is outside its range of motion in {len(frames)} frame(s), first {frames[:5].tolist()}")
    return "\n".join(lines)
