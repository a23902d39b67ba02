"""Activation estimation on realistic motion files beside a synthetic motion.

Run:  .venv/bin/python -m benchmarks.bench_tasks

Motions: the thesis' grasp tasks D2 and D3 as committed motion files
(``hand_ocp/data/motions/d2_grasp_release.mot``, ``d3_...``: 100 Hz, the fastest joint at
3 rad/s; v and a by the quintic GCV spline, as a user's trial would get them) and a synthetic
sum of sinusoids of every flexion DoF (0.7 Hz, 15 % of the upper limit, analytic v and a).
Measured in one run, per motion: frame mode on a new Hand (first call, setup and the
compilation of the active-set solver included where this machine has not compiled it before)
and second calls (the median of 5), ms per frame end to end with the spline and with v and a
given; the same frames by IPOPT, and the IPOPT / active-set solve-time ratio; the active-set
answer against IPOPT at tol 1e-12 (target <= 1e-6 in u) and at its default 1e-10; trajectory
mode, first and second call; frame vs trajectory max |du|; the reserve share. Then
trajectory mode on 100 and 1000 frames of the task files back to back (second calls), and the
growth from 100 to 1000 frames (target <= 12x).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from hand_ocp import Hand, io
from hand_ocp.activation_estimation import derivatives_from_spline
from hand_ocp.names import ACTIVE_SET_SUCCESS
from hand_ocp.reports import motions, postures


def cases(hand):
    out = {}
    for name in postures.TASK_MOTIONS:
        t, q, _missing = io.read_motion(postures.TASK_FOLDER / f"{name}.mot", hand.joint_names)
        out[f"{name} (realistic file)"] = (t, q, None, None)
    t = np.arange(200) / 100.0
    hi = hand.pinocchio_model.upperPositionLimit
    amplitudes = {n: (0.15 * u, 0.15 * u) for n, u in zip(hand.joint_names, hi) if n.endswith("_flex")}
    out["sum of sinusoids (synthetic)"] = (t, *motions.sinusoid(hand.joint_names, t, amplitudes, 2 * np.pi * 0.7))
    return out


def timed(fn):
    start = time.perf_counter()
    result = fn()
    return result, time.perf_counter() - start


def best(fn, repeats=5):
    """The median of ``repeats`` timed calls (a call takes tens of ms: one is at the mercy of the machine)."""
    runs = [timed(fn) for _ in range(repeats)]
    return runs[0][0], float(np.median([r[1] for r in runs]))


def main(argv=None):
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    print("# bench_tasks: frame and trajectory modes on realistic motion files and a synthetic motion")
    summary = {}
    for name, (t, q, v, a) in cases(Hand.default()).items():
        hand = Hand.default().with_passive("thesis")  # a new Hand: nothing built yet
        if v is None:  # one spline for every solver below, so they solve the same problems
            v, a = derivatives_from_spline(t, q)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            first, t_first = timed(lambda: hand.estimate_activations(t, q, diagnose=False))
            frame, t_frame = best(lambda: hand.estimate_activations(t, q, diagnose=False))
            given, t_given = best(lambda: hand.estimate_activations(t, q, v, a, diagnose=False))
            fast = hand.estimate_activations(t, q, v, a, diagnose=False)
            hand.estimate_activations(t, q, v, a, diagnose=False, solver="ipopt")
            ipopt, t_ipopt = timed(lambda: hand.estimate_activations(t, q, v, a, diagnose=False, solver="ipopt"))
            tight = hand.estimate_activations(t, q, v, a, diagnose=False, solver="ipopt", tol=1e-12)
            traj, t_traj = timed(lambda: hand.estimate_activations(t, q, v, a, mode="trajectory", diagnose=False))
            _, t_traj2 = timed(lambda: hand.estimate_activations(t, q, v, a, mode="trajectory", diagnose=False))
        T = t.size
        share = np.nansum(np.abs(frame.reserve)) / np.sum(np.abs(frame.tau))
        du = float(np.nanmax(np.abs(fast.u - traj.u)))
        du_tight, du_ipopt = float(np.nanmax(np.abs(fast.u - tight.u))), float(np.nanmax(np.abs(fast.u - ipopt.u)))
        ratio = ipopt.timing["solve"] / fast.timing["solve"]
        # strictly convex frames: the lower objective is the better answer (each with its own reserves)
        objective = lambda r: np.sum(r.u**2, axis=1) + 1e6 * np.sum(r.reserve**2, axis=1)  # noqa: E731  weights 1, W_r = 1e6
        higher = int(np.sum(objective(fast) > objective(tight) * (1 + 1e-9)))
        solved = sum(s == ACTIVE_SET_SUCCESS for s in fast.status)
        print(f"{name}: {T} frames; frame mode (active-set solver, {solved}/{T} frames by it) first call {1e3 * t_first / T:.2f} ms/frame, "
              f"second call {1e3 * t_frame / T:.3f} ms/frame with the spline, {1e3 * t_given / T:.3f} with v and a given "
              f"(solve {1e3 * fast.timing['solve'] / T:.3f} ms/frame); IPOPT frame mode {1e3 * t_ipopt / T:.2f} ms/frame "
              f"(solve {1e3 * ipopt.timing['solve'] / T:.2f}): IPOPT / active-set solve time {ratio:.1f}x; "
              f"active-set vs IPOPT tol 1e-12 max |du| {du_tight:.1e} (frames where its objective is higher: {higher}), vs IPOPT tol 1e-10 {du_ipopt:.1e}; trajectory {t_traj:.2f} s, "
              f"second call {t_traj2:.2f} s; frame vs trajectory max |du| {du:.1e}; reserves {100 * share:.1f} % of the required torque")  # fmt: skip
        summary[f"{name}: frame mode, second call [ms/frame]"] = (f"{1e3 * t_frame / T:.3f}", "<= 0.5")
        summary[f"{name}: frame mode, second call, v and a given [ms/frame]"] = (f"{1e3 * t_given / T:.3f}", "")
        summary[f"{name}: IPOPT / active-set solve time"] = (f"{ratio:.1f}x", "")
        summary[f"{name}: active-set vs IPOPT (tol 1e-12) max |du|"] = (f"{du_tight:.1e}", "<= 1e-6")
        summary[f"{name}: trajectory, second call [s per 100 frames]"] = (f"{100 * t_traj2 / T:.2f}", "<= 1")
        summary[f"{name}: frame vs trajectory max |du|"] = (f"{du:.1e}", "<= 1e-4")
    summary.update(scaling())
    return summary


def scaling(sizes=(100, 1000)):
    """Trajectory mode on the first 100 and 1000 frames of the task files played one after the
    other (D2, D3, D2, ...; 100 Hz; each starts and ends at rest), second calls: the growth. The
    first 100 frames are one grasp, easier than the mix of 1000; so also each 100-frame piece of
    the 1000 frames as its own trial: 1000 frames against the mean of its pieces (same frames),
    and with ``smoothness`` (one coupled NLP) the same two sizes."""
    hand = Hand.default()
    files = [io.read_motion(postures.TASK_FOLDER / f"{name}.mot", hand.joint_names)[1] for name in postures.TASK_MOTIONS]
    q = np.concatenate([files[k % len(files)] for k in range(2 + max(sizes) // min(len(f) for f in files))])
    small, big = min(sizes), max(sizes)
    seconds, out = {}, {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for label, options in (("", {}), (", smoothness 1e-3", {"smoothness": 1e-3})):
            for T in sizes:
                t = np.arange(T) / 100.0
                hand.estimate_activations(t, q[:T], mode="trajectory", diagnose=False, **options)
                res, seconds[T] = timed(lambda: hand.estimate_activations(t, q[:T], mode="trajectory", diagnose=False, **options))
                print(f"task files back to back{label}, {T} frames: trajectory mode, second call {seconds[T]:.2f} s "
                      f"({res.iterations[0]} IPOPT iterations in the first NLP, setup {res.timing['setup']:.2f} s, solve {res.timing['solve']:.2f} s)")  # fmt: skip
            ratio = seconds[big] / seconds[small]
            print(f"growth{label} {big} / {small} frames: {ratio:.1f}x")
            out[f"trajectory{label}, task files back to back: {big} / first {small} frames"] = (f"{ratio:.1f}x", "" if label else "<= 12x")
            out[f"trajectory{label}, task files back to back, {small} frames, second call [s]"] = (f"{seconds[small]:.2f}", "<= 1" if not label else "")
            if label:
                continue
            t = np.arange(small) / 100.0
            pieces = [timed(lambda: hand.estimate_activations(t, q[k : k + small], mode="trajectory", diagnose=False))[1] for k in range(0, big, small)]
            mean = float(np.mean(pieces))
            print(f"its {big // small} pieces of {small} frames: {min(pieces):.2f}-{max(pieces):.2f} s, mean {mean:.2f} s; {big} frames / mean piece: {seconds[big] / mean:.1f}x")
            out[f"trajectory, {big} frames / mean of its {small}-frame pieces"] = (f"{seconds[big] / mean:.1f}x", "<= 12x")
    return out


if __name__ == "__main__":
    main()
