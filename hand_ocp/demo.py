"""The skeletal-dynamics demo: the default hand through the thesis' Eq 2.34 motion.

:func:`skeletal_dynamics_report` computes every number the thesis prints for §2.3.2 and
:func:`run` writes the URDF, a torque table and plots like Figs 2.18-2.21.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from hand_ocp import motions, plots

#: Figures printed in thesis §2.3.2 (N·m).
THESIS_LINK_PTP_MCP = {"index": 0.013, "middle": 0.017, "ring": 0.013, "little": 0.007}
THESIS_LINK_PTP_MIDDLE = {"mcp_flex": 0.017, "pip_flex": 0.006, "dip_flex": 0.001}
THESIS_DAMPING_MAX_INDEX = {"mcp_flex": 0.14, "pip_flex": 0.05, "dip_flex": 0.02}
THESIS_STIFFNESS_MCP_90 = 0.151


def eq_2_34_time(duration=10.0, rate=100.0):
    """Sample times of the demo motion, s (``duration`` s at ``rate`` Hz, both ends included)."""
    return np.linspace(0.0, duration, int(round(duration * rate)) + 1)


def skeletal_dynamics_report(hand, t=None):
    """Torques of the Eq 2.34 motion and the figures of thesis §2.3.2.

    Parameters
    ----------
    hand : Hand
        A 26-DoF hand.
    t : array_like, optional
        Sample times, s; default 0-10 s at 100 Hz.

    Returns
    -------
    dict
        ``t, q, v, a`` (T, nq); ``tau_link, tau_d, tau_s, tau_joint, tau_joint_thesis``
        (T, nq) N·m; ``link_ptp_mcp`` {finger: N·m}; ``link_ptp_middle`` {dof: N·m};
        ``damping_max_index`` {dof: N·m}; ``stiffness_index_mcp_90deg`` N·m.
    """
    t = eq_2_34_time() if t is None else np.asarray(t, dtype=float)
    q, v, a = motions.eq_2_34(hand.joint_names, t)
    names = hand.joint_names
    out = {"t": t, "q": q, "v": v, "a": a}
    out["tau_link"] = hand.inverse_dynamics(q, v, a)
    out["tau_d"] = hand.damping_torque(v)
    out["tau_s"] = hand.stiffness_torque(q)
    out["tau_joint"] = hand.joint_torque(q, v, a)
    out["tau_joint_thesis"] = hand.joint_torque(q, v, a, convention="thesis")
    col = {n: i for i, n in enumerate(names)}
    out["link_ptp_mcp"] = {f: float(np.ptp(out["tau_link"][:, col[f"{f}_mcp_flex"]])) for f in motions.FINGERS}
    out["link_ptp_middle"] = {d: float(np.ptp(out["tau_link"][:, col[f"middle_{d}"]])) for d in motions.EQ_2_34}
    out["damping_max_index"] = {d: float(np.abs(out["tau_d"][:, col[f"index_{d}"]]).max()) for d in motions.EQ_2_34}
    q90 = np.zeros(hand.nq)
    q90[col["index_mcp_flex"]] = np.pi / 2
    out["stiffness_index_mcp_90deg"] = float(hand.stiffness_torque(q90)[col["index_mcp_flex"]])
    return out


def full_pipeline(hand, out_dir, log=print, duration=2.0, rate=50.0, noise=0.0005):
    """Synthetic markers of a whole-hand grasp -> optimal IK -> the whole pipeline.

    The markers (Fig 2.7 set, 0.5 mm noise, a moving hand base) are written to
    ``out_dir/grasp_markers.c3d`` first, then read back as a user's file would be.
    """
    from hand_ocp import io, pipeline
    from hand_ocp.skeletal_kinematics import MarkerData

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = hand.pinocchio_model
    t = np.arange(int(duration * rate) + 1) / rate
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    base = np.tile(np.eye(4), (t.size, 1, 1))
    base[:, :3, 3] = np.array([0.35, 0.10, 0.80]) + 0.01 * np.sin(np.pi * t)[:, None]  # the forearm drifts 1 cm
    synthetic = hand.synthesize_markers(q, rate=rate, noise=noise, seed=0, base_pose=base)
    c3d = io.write_c3d(out / "grasp_markers.c3d", synthetic.names, synthetic.positions, rate)
    names, X, rate = io.read_markers(c3d)
    thesis = hand.markers_to_angles(MarkerData(names, X, rate), method="thesis")
    kin = hand.markers_to_angles(MarkerData(names, X, rate), smoothness=1e-4)
    for label, res in (("thesis method (Algorithm 2.2)", thesis), ("optimal IK, whole trajectory", kin)):
        rms = np.degrees(np.sqrt(np.mean((res.q - q) ** 2)))
        log(f"full pipeline: {len(names)} synthetic markers ({noise * 1e3:.1f} mm noise) of a {duration:.0f} s grasp -> "
            f"{label}: RMS E_i {np.sqrt(np.nanmean(res.marker_error ** 2)) * 1e3:.2f} mm, joint-angle RMS error {rms:.2f}° vs the truth, "
            f"{res.timing['solve'] * 1e3:.0f} ms")  # fmt: skip
    thesis_files = io.write_kinematics(out / "grasp_q_thesis.mot", thesis, hand.joint_names)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # reserves are in the summary
        rows, _ = pipeline.run(hand, kin.t, kin.q, out)
    for line in pipeline.format_summary(rows).splitlines():
        log("  " + line)
    return [c3d, *thesis_files] + [Path(p) for r in rows for p in r["outputs"]]


def kinematic_models(hand, out_dir, log=print):
    """Thesis §2.3.1 B-C on synthetic tasks: surface vs skeletal angles (Figs 2.15-2.16), the
    palm arc against a rigid palm and 4-/5-/6-DoF thumbs (Figs 2.11-2.13)."""
    from hand_ocp import skeletal_kinematics as sk

    out = Path(out_dir)
    model = hand.pinocchio_model
    t = np.linspace(0.0, 1.0, 41)
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t, closure=0.8)
    res = hand.markers_to_angles(hand.synthesize_markers(q, rate=40.0), method="thesis")
    files = [plots.save(plots.surface_vs_skeletal(res, hand.joint_names), out / "fig2_15_surface_vs_skeletal.png")]
    markers = hand.synthesize_markers(motions.opposition(hand.joint_names, t), rate=40.0)
    palm = sk.compare_models(hand, markers, sk.PALM_MODELS)
    thumb = sk.compare_models(hand, markers, sk.THUMB_MODELS)
    little, first = ["MCP4", "Tip4", "MCP5", "PIP5", "DIP5", "Tip5"], ["CMC1", "MCP1", "IP1", "Tip1"]
    log("thumb-little finger opposition (synthetic Task S2), max E_i [mm] of the best fit of each model:")
    for line in (sk.comparison_table(palm, little) + "\n" + sk.comparison_table(thumb, first)).splitlines():
        log("  " + line)
    files.append(plots.save(plots.model_comparison(palm, little, "Palm arc against a rigid palm, opposition (cf. thesis Figs 2.11-2.12)"), out / "fig2_12_palm_arc.png"))
    files.append(plots.save(plots.model_comparison(thumb, first, "Thumb models, opposition (cf. thesis Fig 2.13)"), out / "fig2_13_thumb_models.png"))
    return files


def thesis_activation_scenario(hand, duration=2 * np.pi, rate=50.0):
    """The thesis' activation scenario: Eq 3.17's q8 = 45° sin 2t + 45° at the index MCP, the
    index muscles, torque balance at the index MCP F/E only; with hand_ocp's passive-torque
    sign and with the thesis' literal sign (Eq 2.29b as printed).
    """
    t = eq_2_34_time(duration, rate)
    amplitudes = {"index_mcp_flex": (np.radians(45.0), np.radians(45.0))}
    q, v, a = motions.sinusoid(hand.joint_names, t, amplitudes, 2.0)
    results = {}
    for label, convention in (("passive sign of hand_ocp", "physical"), ("thesis' literal sign (Eq 2.29b)", "thesis")):
        results[label] = hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flex"], convention=convention)
    return {"t": t, "q": q[:, hand.joint_names.index("index_mcp_flex")], "results": results}


def format_dof_table(hand):
    """The DoF table as fixed-width text."""
    lines = [f"{'q':>3}  {'joint':<17} {'thesis DoF':<18} {'range [deg]':>15}  passive torque"]
    for row in hand.dof_table():
        rng = f"[{row['lower_deg']:.0f}, {row['upper_deg']:.0f}]"
        lines.append(f"{row['q']:>3}  {row['name']:<17} {row['label']:<18} {rng:>15}  {row['passive_torque']}")
    return "\n".join(lines)


def format_report(report, hand):
    """The comparison with thesis §2.3.2 as text."""
    g = hand.gravity_vector
    lines = [
        f"Eq 2.34 motion, {report['t'][0]:.0f}-{report['t'][-1]:.0f} s, {len(report['t'])} samples; gravity {g.tolist()} m/s² in {{BH}} (palm down)",
        "peak-to-peak link torque at the MCP [N·m]      hand_ocp   thesis",
    ]
    for f, ref in THESIS_LINK_PTP_MCP.items():
        lines.append(f"  {f:<44} {report['link_ptp_mcp'][f]:8.4f}   {ref:.3f}")
    lines.append("peak-to-peak link torque, middle finger [N·m]")
    for d, ref in THESIS_LINK_PTP_MIDDLE.items():
        lines.append(f"  {d:<44} {report['link_ptp_middle'][d]:8.4f}   {ref:.3f}")
    lines.append("max |tau_d| index finger [N·m]")
    for d, ref in THESIS_DAMPING_MAX_INDEX.items():
        lines.append(f"  {d:<44} {report['damping_max_index'][d]:8.4f}   {ref:.2f}")
    lines.append(
        f"tau_s index MCP at 90 deg [N·m]                {report['stiffness_index_mcp_90deg']:8.4f}   -{THESIS_STIFFNESS_MCP_90:.3f}"
    )
    return "\n".join(lines)


def write_csv(path, t, columns):
    """Write ``time`` + named columns atomically."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time", *columns])
        data = np.column_stack([t, *columns.values()])
        writer.writerows(np.round(data, 12).tolist())
    os.replace(tmp, path)
    return path


def run(hand, out_dir, log=print):
    """Write the demo outputs into ``out_dir`` and return the report dict."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from hand_ocp import symbolic, urdf

    log(f"model: {hand.description} ({hand.nq} DoF), symbolic backend: {symbolic.backend_name()}")
    log(format_dof_table(hand))
    urdf.write_urdf(hand.urdf_text, out / "hand26_right.urdf" if hand.side == "right" else out / "hand26_left.urdf")
    report = skeletal_dynamics_report(hand)
    log(format_report(report, hand))
    names = hand.joint_names
    fe = [f"{f}_{d}" for f in motions.FINGERS for d in motions.EQ_2_34]
    cols = {}
    for key, unit in (("q", "rad"), ("tau_link", "Nm"), ("tau_d", "Nm"), ("tau_s", "Nm"), ("tau_joint", "Nm")):
        for n in fe:
            cols[f"{key}_{n}_{unit}"] = report[key][:, names.index(n)]
    write_csv(out / "eq_2_34_torques.csv", report["t"], cols)
    t = report["t"]
    files = [
        plots.save(plots.link_torque_grid(t, report["tau_link"], names), out / "fig2_18_link_torque.png"),
        plots.save(plots.damping_torque(t, report["q"], report["tau_d"], names), out / "fig2_19_damping_torque.png"),
    ]
    angles, tau_s = {}, {}
    for dof, label in (("mcp_flex", "MCP"), ("pip_flex", "PIP"), ("dip_flex", "DIP")):
        j = names.index(f"index_{dof}")
        lo, hi = hand.pinocchio_model.lowerPositionLimit[j], hand.pinocchio_model.upperPositionLimit[j]
        qq = np.zeros((200, hand.nq))
        qq[:, j] = np.linspace(lo, hi, 200)
        angles[label], tau_s[label] = qq[:, j], hand.stiffness_torque(qq)[:, j]
    files.append(plots.save(plots.stiffness_torque(angles, tau_s, list(angles)), out / "fig2_20_stiffness_torque.png"))
    j = names.index("index_mcp_flex")
    components = {"τ_Link": report["tau_link"][:, j], "τ_d = K q̇": report["tau_d"][:, j], "τ_s (applied by tissues)": report["tau_s"][:, j]}
    totals = {
        "muscles must supply: τ_Link + K q̇ − τ_s": report["tau_joint"][:, j],
        "thesis Eq 2.29b as printed: τ_Link + K q̇ + τ_s": report["tau_joint_thesis"][:, j],
    }
    files.append(plots.save(plots.torque_components(t, report["q"][:, j], components, totals), out / "fig2_21_index_mcp_components.png"))
    files += kinematic_models(hand, out, log)
    if hand.muscle_paths:
        from hand_ocp import validation

        log(f"musculotendon kinematics: {hand.n_paths} paths, exact moment arms by AD")
        rows = [r for r in validation.reference_comparison(hand) if r[0].startswith("Ketchum")]
        ratios = np.array([r[5] for r in rows])
        log(f"  FDP/FDS moment arms near neutral vs Ketchum et al. (1978): ratio {ratios.min():.2f}-{ratios.max():.2f} over {len(rows)} values")
        files += validation.plot_figures(hand, validation.sweep(hand), out)
        files.append(plots.save(plots.hill_curves(), out / "fig3_26_hill_curves.png"))
        scenario = thesis_activation_scenario(hand)
        for label, res in scenario["results"].items():
            idx = [res.muscle_names.index(n) for n in res.paths]
            peaks = ", ".join(f"{res.muscle_names[i]} {res.u[:, i].max():.2f}" for i in idx)
            log(f"  Eq 3.17 index MCP F/E, {label}: peak u {peaks}; {int(res.success.sum())}/{len(res.t)} frames converged")
        fig = plots.activations(scenario["t"], np.degrees(scenario["q"]), scenario["results"], "Index MCP F/E of Eq 3.17: activations (cf. thesis Fig 3.30)")
        files.append(plots.save(fig, out / "fig3_30_index_mcp_activations.png"))
        t3 = scenario["t"]
        q3 = np.zeros((t3.size, hand.nq))
        q3[:, names.index("index_mcp_flex")] = scenario["q"]
        groups = {"extrinsic": ["FDS2", "FDP2", "EDC2", "EIP"], "intrinsic": ["DI1-I", "DI1-T", "PI1", "LU1"]}
        fig = plots.normalised_lengths(t3, np.degrees(scenario["q"]), hand.normalised_muscle_length(q3), hand.muscle_names, groups,
                                       "Normalised muscle lengths over the Eq 3.17 index MCP motion (cf. thesis Fig 3.28)")  # fmt: skip
        files.append(plots.save(fig, out / "fig3_28_normalised_lengths.png"))
        files += full_pipeline(hand, out / "pipeline", log)
    log("wrote: " + ", ".join(str(f) for f in [out / "eq_2_34_torques.csv", *files]))
    return report
