"""``make demo``: the default hand through the thesis' scenarios and the whole pipeline.

:func:`run` writes the URDF, the Eq 2.34 torque table and plots like Figs 2.18-2.21, the
kinematic model comparisons of §2.3.1, the moment-arm figures, the activation scenario of
Fig 3.30, and synthetic markers of a grasp through every stage.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from hand_ocp import io, kinematics, symbolic, viewer
from hand_ocp.kinematics import MarkerData
from hand_ocp.model import urdf
from hand_ocp.names import FINGERS
from hand_ocp.reports import figures as plots
from hand_ocp.reports import feasibility, markdown, motions, pipeline, postures, scenarios, validation

def full_pipeline(hand, out_dir, log=print, duration=2.0, rate=50.0, noise=0.0005, failures=None):
    """Synthetic markers of a whole-hand grasp -> optimal IK -> the whole pipeline.

    The markers (Fig 2.7 set, 0.5 mm noise, a moving hand base) are written to
    ``out_dir/grasp_markers.c3d`` first, then read back as a user's file would be. Frames a
    solver failed in are appended to ``failures`` (one sentence per stage).
    """
    failures = [] if failures is None else failures
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = hand.pinocchio_model
    t = np.arange(int(duration * rate) + 1) / rate
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    base = np.tile(np.eye(4), (t.size, 1, 1))
    base[:, :3, 3] = np.array([0.35, 0.10, 0.80]) + 0.01 * np.sin(np.pi * t)[:, None]  # the forearm drifts 1 cm
    synthetic = hand.synthesize_markers(q, rate=rate, noise=noise, seed=0, base_pose=base)
    c3d = io.write_c3d(out / "grasp_markers.c3d", synthetic.names, synthetic.positions, rate)
    names, X, rate, start = io.read_markers(c3d)
    thesis = hand.markers_to_angles(MarkerData(names, X, rate, start), method="thesis")
    kin = hand.markers_to_angles(MarkerData(names, X, rate, start), smoothness=1e-4)
    for label, res in (("thesis method (Algorithm 2.2)", thesis), ("optimal IK, whole trajectory", kin)):
        rms = np.degrees(np.sqrt(np.mean((res.q - q) ** 2)))
        log(f"full pipeline: {len(names)} synthetic markers ({noise * 1e3:.1f} mm noise) of a {duration:.0f} s grasp -> "
            f"{label}: RMS E_i {np.sqrt(np.nanmean(res.marker_error ** 2)) * 1e3:.2f} mm, joint-angle RMS error {rms:.2f}° vs the truth, "
            f"{res.timing['solve'] * 1e3:.0f} ms")  # fmt: skip
    thesis_files = io.write_kinematics(out / "grasp_q_thesis.mot", thesis, hand.joint_names)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # reserves are in the summary
        rows, res = pipeline.run(hand, kin.t, kin.q, out)
    for stage, ok in (("marker IK", kin.converged), ("static optimisation", res.success)):
        if not ok.all():
            failures.append(f"{stage} of the grasp failed in {int((~ok).sum())} of {ok.size} frames")
    for line in pipeline.format_summary(rows).splitlines():
        log("  " + line)
    return [c3d, *thesis_files] + [Path(p) for r in rows for p in r["outputs"]]


def kinematic_models(hand, out_dir, log=print):
    """Thesis §2.3.1 B-C on synthetic tasks: surface vs skeletal angles (Figs 2.15-2.16), the
    palm arc against a rigid palm and 4-/5-/6-DoF thumbs (Figs 2.11-2.13)."""
    out = Path(out_dir)
    model = hand.pinocchio_model
    t = np.linspace(0.0, 1.0, 41)
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t, closure=0.8)
    res = hand.markers_to_angles(hand.synthesize_markers(q, rate=40.0), method="thesis")
    files = [plots.save(plots.surface_vs_skeletal(res, hand.joint_names), out / "fig2_15_surface_vs_skeletal.png")]
    markers = hand.synthesize_markers(motions.opposition(hand.joint_names, t), rate=40.0)
    palm = kinematics.compare_models(hand, markers, kinematics.PALM_MODELS)
    thumb = kinematics.compare_models(hand, markers, kinematics.THUMB_MODELS)
    little, first = ["MCP4", "Tip4", "MCP5", "PIP5", "DIP5", "Tip5"], ["CMC1", "MCP1", "IP1", "Tip1"]
    log("thumb-little finger opposition (synthetic Task S2), max E_i [mm] of the best fit of each model:")
    for line in (kinematics.comparison_table(palm, little) + "\n" + kinematics.comparison_table(thumb, first)).splitlines():
        log("  " + line)
    files.append(plots.save(plots.model_comparison(palm, little, "Palm arc against a rigid palm, opposition (cf. thesis Figs 2.11-2.12)"), out / "fig2_12_palm_arc.png"))
    files.append(plots.save(plots.model_comparison(thumb, first, "Thumb models, opposition (cf. thesis Fig 2.13)"), out / "fig2_13_thumb_models.png"))
    return files


def _skeletal_dynamics_outputs(hand, out, log):
    """Eq 2.34 torques (CSV) and Figs 2.18-2.21; returns the report and the written files."""
    report = scenarios.skeletal_dynamics_report(hand)
    log(markdown.format_report(report, hand))
    names = hand.joint_names
    fe = [f"{f}_{d}" for f in FINGERS for d in motions.EQ_2_34]
    cols = {}
    for key, unit in (("q", "rad"), ("tau_link", "Nm"), ("tau_d", "Nm"), ("tau_s", "Nm"), ("tau_joint", "Nm")):
        for n in fe:
            cols[f"{key}_{n}_{unit}"] = report[key][:, names.index(n)]
    t = report["t"]
    files = [
        io.write_csv(out / "eq_2_34_torques.csv", t, cols),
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
    return report, files


def _muscle_outputs(hand, out, log, failures):
    """Models 3-5: moment-arm figures, Hill curves, the Fig 3.30 scenario and Fig 3.28."""
    names = hand.joint_names
    log(f"musculotendon kinematics: {hand.n_paths} paths, exact moment arms by AD")
    rows = validation.reference_comparison(hand)
    summary = validation.comparison_summary(rows)
    ratios = np.array([r["ratio"] for r in rows if r["role"] == "check"])
    log(f"  moment arms near neutral vs {summary['n']} independent reference values (Ketchum et al. 1978, An et al. 1979): "
        f"sign right {100 * summary['sign_ok']:.0f} %, within ±30 % {100 * summary['magnitude_ok']:.0f} %, ratio {ratios.min():+.2f} to {ratios.max():+.2f}")
    files = plots.moment_arm_figures(hand, scenarios.sweep(hand), out)
    files.append(plots.save(plots.hill_curves(), out / "fig3_26_hill_curves.png"))
    scenario = scenarios.thesis_activation_scenario(hand)
    for label, res in scenario["results"].items():
        idx = [res.path_names.index(n) for n in res.paths]
        peaks = ", ".join(f"{res.path_names[i]} {res.u[:, i].max():.2f}" for i in idx)
        log(f"  Eq 2.34 index MCP F/E (Fig 3.30), {label}: peak u {peaks}; required torque {res.tau.min():+.3f} to {res.tau.max():+.3f} N·m; {int(res.success.sum())}/{len(res.t)} frames converged")
        if not res.success.all():
            failures.append(f"the Fig 3.30 scenario ({label}) failed in {int((~res.success).sum())} of {res.success.size} frames")
    fig = plots.activations(scenario["t"], np.degrees(scenario["q"]), scenario["results"], "Index MCP F/E through the MCP motion of Eq 2.34: activations (cf. thesis Fig 3.30)")
    files.append(plots.save(fig, out / "fig3_30_index_mcp_activations.png"))
    t3 = scenario["t"]
    q3 = np.zeros((t3.size, hand.nq))
    q3[:, names.index("index_mcp_flex")] = scenario["q"]
    groups = {"extrinsic": ["FDS2", "FDP2", "EDC2", "EIP"], "intrinsic": ["DI1-I", "DI1-T", "PI1", "LU1"]}
    fig = plots.normalised_lengths(t3, np.degrees(scenario["q"]), hand.normalised_muscle_length(q3), hand.path_names, groups,
                                   "Normalised muscle lengths over the Eq 2.34 index MCP motion (cf. thesis Fig 3.28)")  # fmt: skip
    files.append(plots.save(fig, out / "fig3_28_normalised_lengths.png"))
    rows, q_tip = feasibility.fingertip_comparison(hand)
    log("  index fingertip maximal force at Valero-Cuevas et al.'s (1998) posture, model / measured: "
        + ", ".join(f"{r['direction']} {r['model_distal']:.1f}/{r['measured']:.1f} N" for r in rows) + " (distal-phalanx axes)")
    tip = hand.fingertip_force_capacity(q_tip, "index")
    files.append(plots.save(plots.feasible_force_set(hand.feasible_force_set(q_tip, "index"), (tip.vectors, tip.force)), out / "index_feasible_force_set.png"))
    files += views(hand, out, log)
    return files + full_pipeline(hand, out / "pipeline", log, failures=failures)


def views(hand, out, log=print):
    """3-D pictures of the hand and its paths at rest and in a fist (PNG), and the rest-to-fist
    motion as one self-contained HTML view (open it in any browser)."""
    fist = postures.posture_angles(hand)["fist"]
    files = [viewer.picture(hand, q, Path(out) / f"hand_3d_{name}.png", title=f"{hand.n_paths} musculotendon paths, {name}: colour l_m / l_m,o")
             for name, q in (("rest", np.zeros(hand.nq)), ("fist", fist))]  # fmt: skip
    s = np.sin(np.linspace(0.0, np.pi / 2, 50))[:, None] ** 2
    files.append(viewer.export_html(hand, Path(out) / "hand_view.html", q=s * fist, t=np.arange(50) / 50.0, title="rest to fist"))
    log(f"  3-D view: {files[0].name}, {files[1].name}; {files[2].name} (rest to fist; drag to turn, click a path)")
    return files


def docs_screenshots(hand, folder="docs"):
    """Screenshots of the browser view (headless Chromium, :mod:`hand_ocp.viewer.browser`) at rest
    and in a fist: ``viewer_rest.png`` and ``viewer_fist.png`` in ``folder``; returns the paths."""
    import tempfile

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, q, view in (("rest", np.zeros(hand.nq), None), ("fist", postures.posture_angles(hand)["fist"], (1.25, -0.2))):
            page = viewer.export_html(hand, Path(tmp) / f"{name}.html", q=q, title=f"{hand.description}: {name}")
            out.append(viewer.browser.screenshot(page.resolve().as_uri(), Path(folder) / f"viewer_{name}.png", view=view))
    return out


def run(hand, out_dir, log=print):
    """Write the demo outputs into ``out_dir`` and return the §2.3.2 report dict.

    Raises ValueError after writing everything if a solver failed in any frame (their rows are
    NaN in the outputs), so that ``hand-ocp demo`` exits non-zero.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log(f"model: {hand.description} ({hand.nq} DoF), symbolic backend: {symbolic.backend_name()}")
    log(markdown.format_dof_table(hand))
    files = [urdf.write_urdf(hand.urdf_text, out / f"hand26_{hand.side}.urdf")]
    report, more = _skeletal_dynamics_outputs(hand, out, log)
    files += more + kinematic_models(hand, out, log)
    failures = []
    if hand.muscle_paths:
        files += _muscle_outputs(hand, out, log, failures)
    log("wrote: " + ", ".join(str(f) for f in files))
    if failures:
        raise ValueError("demo: " + "; ".join(failures) + " (those rows are NaN in the outputs)")
    return report
