"""Every subcommand runs on small inputs and writes what it says."""

import numpy as np
import pinocchio as pin
import pytest

from conftest import hinge_urdf

from hand_ocp.cli import main


def test_model_writes_loadable_urdf(tmp_path):
    out = tmp_path / "left.urdf"
    assert main(["model", "--hand-length", "190", "--side", "left", "--out", str(out)]) == 0
    model = pin.buildModelFromUrdf(str(out))
    assert model.nq == 26
    out = tmp_path / "arm.urdf"
    assert main(["model", "--upper-limb", "--out", str(out)]) == 0
    assert pin.buildModelFromUrdf(str(out)).nq == 33


def test_info_prints_backend(capsys):
    assert main(["info"]) == 0
    text = capsys.readouterr().out
    assert "symbolic backend:" in text and "index_mcp_flex" in text


def test_demo_writes_outputs(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    for name in ("hand26_right.urdf", "eq_2_34_torques.csv", "fig2_18_link_torque.png", "fig2_19_damping_torque.png",
                 "fig2_20_stiffness_torque.png", "fig2_21_index_mcp_components.png", "fig3_23_index_mcp.png",
                 "fig3_26_hill_curves.png", "fig3_28_normalised_lengths.png", "fig3_30_index_mcp_activations.png",
                 "pipeline/grasp_markers.c3d", "pipeline/joint_angles.mot", "pipeline/activations_activation.sto",
                 "pipeline/pipeline_summary.png"):  # fmt: skip
        assert (tmp_path / name).stat().st_size > 0, name
    data = np.genfromtxt(tmp_path / "eq_2_34_torques.csv", delimiter=",", names=True)
    assert len(data) == 1001
    assert abs(data["tau_d_index_mcp_flex_Nm"]).max() > 0.1
    assert "peak-to-peak link torque" in capsys.readouterr().out


def test_the_demo_exits_non_zero_when_a_solver_fails(tmp_path, capsys, monkeypatch):
    """Every static optimisation of the demo gets one IPOPT iteration (real failures): the demo
    still writes its outputs, then exits 2 naming the stages. Before: exit 0."""
    from hand_ocp import Hand

    estimate = Hand.estimate_activations
    monkeypatch.setattr(Hand, "estimate_activations", lambda self, *a, **k: estimate(self, *a, **{**k, "max_iter": 1}))
    with pytest.warns(RuntimeWarning, match="IPOPT did not converge"):
        assert main(["demo", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "demo: the Fig 3.30 scenario" in err and "static optimisation of the grasp failed in" in err
    assert (tmp_path / "pipeline" / "activations_activation.sto").stat().st_size > 0


def _motion_files(tmp_path):
    from hand_ocp import io

    t = np.linspace(0, 1, 11)
    cols = {"index_mcp_flex": np.linspace(0, 60, 11), "index_pip_flex": np.linspace(0, 30, 11)}
    mot = io.write_storage(tmp_path / "motion.mot", t, cols, in_degrees=True)
    csv = tmp_path / "motion.csv"
    io.write_csv(csv, t, {k: np.radians(v) for k, v in cols.items()})
    return mot, csv, t, cols


def test_moment_arms_command(tmp_path):
    from hand_ocp import Hand

    mot, csv, t, cols = _motion_files(tmp_path)
    assert main(["moment-arms", "--motion", str(mot), "--out", str(tmp_path / "ma")]) == 0
    data = np.load(tmp_path / "ma.npz")
    assert data["J"].shape == (11, 47, 26) and data["l_mt"].shape == (11, 47)
    hand = Hand.default()
    q = np.zeros(26)
    q[7], q[8] = np.radians(60), np.radians(30)
    assert np.abs(data["J"][-1] - hand.moment_arms(q)).max() < 1e-12  # inDegrees=yes honoured
    import csv as csv_module

    with open(tmp_path / "ma.csv") as handle:
        rows = list(csv_module.DictReader(line for line in handle if not line.startswith("#")))
    assert len(rows) == 11
    assert abs(float(rows[-1]["J_FDP2__index_mcp_flex"]) - data["J"][-1, 4, 7]) < 1e-10
    # CSV in radians and the thesis' forward differences give the same moment arms within FD error
    assert main(["moment-arms", "--motion", str(csv), "--method", "fd", "--out", str(tmp_path / "fd")]) == 0
    fd = np.load(tmp_path / "fd.npz")
    assert np.abs(fd["J"] - data["J"]).max() < 1e-5  # m


def test_moment_arms_refuses_bad_motions(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,index_mcp_flex\n0,0\n0.1,nan\n")
    assert main(["moment-arms", "--motion", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "non-finite value in column 'index_mcp_flex' at row 2" in capsys.readouterr().err
    bad.write_text("time,index_mcp_flx\n0,0\n")
    assert main(["moment-arms", "--motion", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "unknown joint column" in capsys.readouterr().err
    bad.write_text("time,index_mcp_flex\n0,0\n0.1,120\n")
    assert main(["moment-arms", "--motion", str(bad), "--degrees", "--out", str(tmp_path / "x")]) == 2
    assert "outside the range of motion for index_mcp_flex" in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_export_functions_command(tmp_path):
    import ctypes
    import json

    import casadi as ca

    from hand_ocp import Hand

    out = tmp_path / "export"
    assert main(["export-functions", "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["functions"]["moment_arms"]["outputs"]["J"] == [47, 26]
    f = ca.Function.load(str(out / "moment_arms.casadi"))
    q = np.full(26, 0.1)
    assert np.abs(np.asarray(f(q)) - Hand.default().moment_arms(q)).max() < 1e-15
    ext = ca.external("moment_arms", str(out / "libhand_ocp_muscles.so"))
    assert np.abs(np.asarray(ext(q)) - np.asarray(f(q))).max() < 1e-12
    ctypes.CDLL(str(out / "libhand_ocp_muscles.so"))  # a plain shared library
    assert (out / "hand_ocp_muscles.c").stat().st_size > 0


def test_validate_command(tmp_path, capsys):
    assert main(["validate", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "moment_arm_validation.md").read_text()
    assert "Ketchum et al. 1978" in text and "| FDP2 |" in text
    for name in ("fig3_23_index_mcp.png", "fig3_24_thumb_cmc.png", "fig3_25_thumb_mcp_ip.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "similarity s (Eq 3.18): n.a." in capsys.readouterr().out


def test_commands_work_on_a_user_model(tmp_path):
    urdf = hinge_urdf(tmp_path)
    muscles = tmp_path / "m.toml"
    muscles.write_text(
        'format = "hand_ocp.muscles"\nversion = 1\n[reference_lengths]\narm = 0.05\n[[paths]]\nname = "M"\nmuscle = "M"\nrole = "flexor"\n'
        'points = [ { body = "base", position = [-0.03, 0.01, 0.0] }, { body = "arm", scaled = [0.4, 0.2, 0.0] } ]\n'
    )
    motion = tmp_path / "m.csv"
    motion.write_text("time,hinge_flex\n0,0\n0.1,0.5\n")
    args = ["--urdf", str(urdf), "--muscles", str(muscles)]
    assert main(["moment-arms", "--motion", str(motion), "--out", str(tmp_path / "ma"), *args]) == 0
    data = np.load(tmp_path / "ma.npz")
    assert data["J"].shape == (2, 1, 1)
    assert data["J"][0, 0, 0] == pytest.approx(0.01, abs=1e-12)  # flexor 10 mm below the hinge at q = 0
    assert main(["export-functions", "--out", str(tmp_path / "ex"), *args]) == 0
    assert main(["validate", "--out", str(tmp_path / "val"), *args]) == 0
    assert (tmp_path / "val" / "moment_arm_validation.md").exists()


def test_activations_command(tmp_path, capsys):
    from hand_ocp import io

    t = np.linspace(0, np.pi, 40)
    motion = io.write_storage(tmp_path / "mcp.mot", t, {"index_mcp_flex": 45 * np.sin(2 * t) + 45}, in_degrees=True)
    assert main(["activations", "--motion", str(motion), "--dofs", "index_mcp_flex", "--out", str(tmp_path / "so")]) == 0
    out = capsys.readouterr().out
    assert "40/40 frames converged" in out and "largest reserves" in out
    labels, data, in_degrees = io.read_storage(tmp_path / "so_activation.sto")
    assert labels[0] == "time" and len(labels) == 48 and data.shape == (40, 48) and in_degrees is False
    assert data[:, labels.index("EDC2")].max() > 0.05
    assert data[:, labels.index("FDS3")].max() == 0  # does not cross the index MCP
    assert (tmp_path / "so_force.sto").exists() and (tmp_path / "so_reserve.sto").exists()
    assert main(["activations", "--motion", str(motion), "--dofs", "index_mcp_flex", "--mode", "trajectory", "--out", str(tmp_path / "tr")]) == 0
    assert main(["activations", "--motion", str(motion), "--dofs", "index_mcp_flexx", "--out", str(tmp_path / "x")]) == 2
    assert "unknown DoF" in capsys.readouterr().err
    # the same frames by IPOPT: its default tol leaves u within 7.1e-5 of the optimum (test_activation_estimation)
    assert main(["activations", "--motion", str(motion), "--dofs", "index_mcp_flex", "--solver", "ipopt", "--out", str(tmp_path / "ip")]) == 0
    assert np.abs(io.read_storage(tmp_path / "ip_activation.sto")[1] - data).max() < 1.5e-4
    assert main(["activations", "--motion", str(motion), "--mode", "trajectory", "--solver", "active-set", "--out", str(tmp_path / "y")]) == 2
    assert "solver must be" in capsys.readouterr().err


def test_help_lists_every_subcommand(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for command in ("demo", "model", "info", "kinematics", "moment-arms", "export-functions", "activations", "pipeline", "validate"):
        assert command in text


def test_pipeline_command(tmp_path, capsys):
    from hand_ocp import Hand, io
    from hand_ocp.reports import motions

    hand = Hand.default()
    model = hand.pinocchio_model
    t = np.linspace(0, 1, 21)
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    motion = io.write_storage(tmp_path / "grasp.mot", t, {n: np.degrees(q[:, j]) for j, n in enumerate(hand.joint_names)}, in_degrees=True)
    out = tmp_path / "run"
    assert main(["pipeline", "--motion", str(motion), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "21/21 frames converged" in text
    for name in ("joint_angles.mot", "joint_velocities.sto", "joint_torques.sto", "musculotendon.csv", "musculotendon.npz",
                 "activations_activation.sto", "activations_force.sto", "activations_reserve.sto", "pipeline_summary.png"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    labels, data, in_degrees = io.read_storage(out / "joint_angles.mot")
    assert in_degrees and np.allclose(np.radians(data[:, 1:]), q, atol=1e-9)
    labels, data, _ = io.read_storage(out / "joint_torques.sto")
    col = {name: labels.index(f"index_mcp_flex_{name}") for name in ("link", "passive", "required")}
    # Eq 2.29 with hand_ocp's sign: required = link - passive (N·m, 10 significant digits written)
    assert np.abs(data[:, col["required"]] - (data[:, col["link"]] - data[:, col["passive"]])).max() < 1e-9
    npz = np.load(out / "musculotendon.npz")
    assert np.abs(npz["J"][5] - hand.moment_arms(q[5])).max() < 1e-12


def test_pipeline_from_markers(tmp_path, capsys):
    from hand_ocp import Hand, io
    from hand_ocp.reports import motions

    hand = Hand.default()
    model = hand.pinocchio_model
    t = np.arange(15) / 50.0
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    markers = hand.synthesize_markers(q, rate=50.0)
    path = io.write_trc(tmp_path / "grasp.trc", markers.names, markers.positions, 50.0)
    assert main(["pipeline", "--markers", str(path), "--out", str(tmp_path / "run")]) == 0
    assert "markers -> joint angles (optimal): RMS E_i 0.00 mm" in capsys.readouterr().out
    labels, data, _ = io.read_storage(tmp_path / "run" / "joint_angles.mot")
    assert np.abs(np.radians(data[:, 1:]) - q).max() < 1e-4
    assert (tmp_path / "run" / "marker_kinematics_marker_error.sto").is_file()
    assert main(["pipeline", "--markers", str(path), "--ik-method", "thesis", "--out", str(tmp_path / "thesis")]) == 0
    labels, data, _ = io.read_storage(tmp_path / "thesis" / "joint_angles.mot")
    assert np.abs(np.radians(data[:, 1:]) - q).max() < 1e-6  # the .mot keeps 10 digits in degrees
    assert (tmp_path / "thesis" / "marker_kinematics_centres.csv").is_file()
    gap = hand.synthesize_markers(q, rate=50.0, occlusions={"Tip4": (3, 6)})
    gapped = io.write_trc(tmp_path / "gap.trc", gap.names, gap.positions, 50.0)
    capsys.readouterr()
    assert main(["pipeline", "--markers", str(gapped), "--ik-method", "thesis", "--out", str(tmp_path / "g")]) == 2
    assert "the thesis method has no angles in 3 frame(s) (first [3, 4, 5]; missing markers ['Tip4'])" in capsys.readouterr().err
    assert main(["pipeline", "--markers", str(path), "--motion", str(path), "--out", str(tmp_path / "x")]) == 2
