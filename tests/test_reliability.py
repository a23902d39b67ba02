"""Nothing silent: bad inputs refused in one line, failures visible in the results and the exit
code (reliability issue: items 2, 3, 5, 8, 9 and 10; each test fails on the code before it)."""

import json
import math

import numpy as np
import pytest

from hand_ocp import Hand, io
from hand_ocp.cli import main
from hand_ocp.kinematics import MarkerData
from hand_ocp.model import muscle_file
from hand_ocp.reports import motions
from conftest import hinge_urdf


@pytest.fixture(scope="module")
def markers(hand):
    q, _, _ = motions.grasp_release(hand.joint_names, hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit, np.linspace(0, 1, 12))
    return hand.synthesize_markers(q, rate=100.0)


def _mcp_motion(tmp_path, frames=12):
    t = np.linspace(0, 0.5, frames)
    return io.write_storage(tmp_path / "mcp.mot", t, {"index_mcp_flex": 40 * np.sin(4 * t) + 40}, in_degrees=True)


# -- item 2: marker IK must not invent angles ----------------------------------------------
def test_markers_missing_in_every_frame_are_refused_by_the_optimal_method(hand, markers):
    X = markers.positions.copy()
    finger = [i for i, n in enumerate(markers.names) if n[-1] in "2345" and not n.startswith("BH")]
    X[:, finger] = np.nan
    with pytest.raises(ValueError, match=r"missing in every frame: the optimal method would invent"):
        hand.markers_to_angles(MarkerData(markers.names, X, markers.rate))
    thesis = hand.markers_to_angles(MarkerData(markers.names, X, markers.rate), method="thesis")
    assert np.isnan(thesis.q[:, hand.joint_names.index("index_pip_flex")]).all()


# -- item 3: a failed solve is NaN everywhere and a non-zero exit ---------------------------
def test_failed_frames_are_nan_in_the_result(hand):
    t = np.linspace(0, 0.5, 24)
    q = np.zeros((24, hand.nq))
    q[:, hand.joint_names.index("index_mcp_flex")] = 0.6 + 0.3 * np.sin(4 * t)
    with pytest.warns(RuntimeWarning, match="IPOPT did not converge"):
        res = hand.estimate_activations(t, q, dofs=["index_mcp_flex"], max_iter=1)
    assert not res.success.any()
    for arr in (res.u, res.F_mt, res.reserve, res.tau_mt):
        assert np.isnan(arr).all()


@pytest.mark.parametrize("command", ["activations", "pipeline"])
def test_commands_exit_non_zero_when_ipopt_fails(tmp_path, capsys, command):
    motion = _mcp_motion(tmp_path)
    out = tmp_path / ("so" if command == "activations" else "run")
    args = [command, "--motion", str(motion), "--out", str(out), "--dofs", "index_mcp_flex", "--max-iter", "1"]
    assert main(args) == 2
    assert "IPOPT failed in 12 of 12 frame(s)" in capsys.readouterr().err
    sto = tmp_path / "so_activation.sto" if command == "activations" else out / "activations_activation.sto"
    labels, data, _ = io.read_storage(sto)
    assert np.isnan(data[:, 1:]).all()  # every activation of every failed frame
    manifest = json.loads((tmp_path / "so_manifest.json" if command == "activations" else out / "manifest.json").read_text())
    status = {stage["name"]: stage["status"] for stage in manifest["stages"]}  # per-stage status
    assert status["activations" if command == "activations" else "activations, forces (Eq 3.31)"] == "12 of 12 frames failed"
    if command == "pipeline":
        assert status["torques (Eq 2.29)"] == "ok" and len(status) == 5


# -- item 5: truncated marker files -------------------------------------------------------
def test_truncated_trc_is_refused(tmp_path, markers):
    path = io.write_trc(tmp_path / "m.trc", markers.names, markers.positions, markers.rate)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[: int(0.8 * len(lines))]) + "\n")
    with pytest.raises(io.MotionFileError, match=r"NumFrames=12 but the file has \d+ data rows"):
        io.read_markers(path)


def test_truncated_c3d_is_refused(tmp_path, markers):
    path = io.write_c3d(tmp_path / "m.c3d", markers.names, markers.positions, markers.rate)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 9 * len(markers.names) * 16])
    with pytest.raises(io.MotionFileError, match=r"announces 12 frames but \d+ could be read"):
        io.read_markers(path)


# -- item 8: inconsistent inputs ------------------------------------------------------------
def test_duplicate_labels_are_refused(tmp_path, markers):
    names = list(markers.names)
    names[3] = names[2]
    path = io.write_trc(tmp_path / "dup.trc", names, markers.positions, markers.rate)
    with pytest.raises(io.MotionFileError, match=rf"duplicate marker label\(s\) \['{names[2]}'\]"):
        io.read_markers(path)
    with pytest.raises(ValueError, match="duplicate marker label"):
        MarkerData(names, markers.positions, markers.rate)
    motion = tmp_path / "dup.mot"
    motion.write_text("x\ninDegrees=yes\nendheader\ntime\tindex_mcp_flex\tindex_mcp_flex\n0\t1\t2\n0.1\t1\t2\n")
    with pytest.raises(io.MotionFileError, match=r"duplicate column label\(s\) \['index_mcp_flex'\]"):
        io.read_motion(motion, Hand.default().joint_names)


def test_the_marker_csv_time_column_is_honoured(tmp_path, hand, markers):
    t = 5.0 + np.arange(markers.positions.shape[0]) / markers.rate
    columns = {f"{n}_{c}": markers.positions[:, i, j] for i, n in enumerate(markers.names) for j, c in enumerate("xyz")}
    path = io.write_csv(tmp_path / "m.csv", t, columns, comment="units: m")
    names, X, rate, start = io.read_markers(path)
    assert start == pytest.approx(5.0) and rate == pytest.approx(100.0)
    res = hand.markers_to_angles(MarkerData(names, X, rate, start), method="thesis")
    assert res.t[0] == pytest.approx(5.0) and res.t[-1] == pytest.approx(t[-1])
    io.write_csv(path, t[::-1], columns, comment="units: m")
    with pytest.raises(io.MotionFileError, match="strictly increasing"):
        io.read_markers(path)


def test_in_degrees_true_and_a_zero_rate(tmp_path, hand, markers):
    motion = tmp_path / "deg.mot"
    motion.write_text("x\ninDegrees=true\nendheader\ntime\tindex_mcp_flex\n0\t45\n0.1\t45\n")
    _, q, _ = io.read_motion(motion, hand.joint_names)
    assert q[0, hand.joint_names.index("index_mcp_flex")] == pytest.approx(math.pi / 4)
    motion.write_text("x\ninDegrees=maybe\nendheader\ntime\tindex_mcp_flex\n0\t45\n")
    with pytest.raises(io.MotionFileError, match="neither yes/no nor true/false"):
        io.read_motion(motion, hand.joint_names)
    path = io.write_trc(tmp_path / "m.trc", markers.names, markers.positions, markers.rate)
    lines = path.read_text().splitlines()
    lines[2] = "0" + lines[2][lines[2].index("\t"):]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(io.MotionFileError, match="sampling rate must be a positive number"):
        io.read_markers(path)
    for rate in (0.0, -10.0, float("nan")):
        with pytest.raises(ValueError, match="sampling rate must be a positive number"):
            MarkerData(markers.names, markers.positions, rate)


def test_muscles_without_urdf_is_refused(tmp_path, capsys):
    assert main(["moment-arms", "--motion", str(_mcp_motion(tmp_path)), "--muscles", "nowhere.toml", "--out", str(tmp_path / "x")]) == 2
    assert "--muscles goes with --urdf" in capsys.readouterr().err


def test_impossible_model_values_are_refused(tmp_path):
    urdf = hinge_urdf(tmp_path)
    text = urdf.read_text()
    for bad, message in (
        (text.replace("mass value='0.1'", "mass value='-0.1'"), "link 'arm' has mass -0.1"),
        (text.replace("lower='-2' upper='2'", "lower='2' upper='-2'"), "joint 'hinge_flex': lower limit 2 is not below upper limit -2"),
        (text.replace("type='revolute'", "type='spherical'"), "joint 'hinge_flex' is of type 'spherical'"),
        (text.replace("<limit lower='-2' upper='2' effort='1' velocity='1'/>", ""), "joint 'hinge_flex' has no <limit"),
        (text.replace("</robot>", ""), "not well-formed XML"),
        # item 10: the parser's bare "not a valid URDF model" (and urdfdom's stderr) before
        (text.replace("<child link='arm'/>", "<child link='nope'/>"), "joint 'hinge_flex': its child link 'nope' is not a <link> of the file"),
        (text.replace("</robot>", "<link name='arm'/></robot>"), r"link name\(s\) \['arm'\] appear more than once"),
        (text.replace("</robot>", "<link name='loose'/></robot>"), r"URDF has 2 root links \['base', 'loose'\]"),
        (text.replace("<axis xyz='0 0 1'/>", "<axis xyz='0 0 0'/>"), "joint 'hinge_flex': its axis is the zero vector"),  # loaded silently before
        (text.replace("<axis xyz='0 0 1'/>", "<axis xyz='0 0 z'/>"), "joint 'hinge_flex': <axis xyz='0 0 z'> must be 3 finite number"),
        (text.replace("lower='-2'", "lower='nan'"), "joint 'hinge_flex': <limit lower='nan'> must be 1 finite number"),
    ):
        urdf.write_text(bad)
        with pytest.raises(ValueError, match=message):
            Hand.from_urdf(urdf)
    urdf.write_text(text)
    muscles = tmp_path / "far.toml"
    muscles.write_text('format = "hand_ocp.muscles"\nversion = 1\n[[paths]]\nname = "F"\nmuscle = "F"\nrole = "flexor"\n'
                       'points = [{ body = "base", position = [10.0, 0.0, 0.0] }, { body = "arm", position = [0.03, 0.0, 0.0] }]\n')  # fmt: skip
    with pytest.raises(muscle_file.MuscleFileError, match=r"points\[0\]: the point is 10 m from the origin of 'base'"):
        Hand.from_files(urdf, muscles)


# -- item 9: API edges ----------------------------------------------------------------------
@pytest.mark.parametrize("options, message", [
    ({"weights": -np.ones(47)}, "weights must be 47 finite non-negative"),
    ({"weights": np.ones(3)}, "weights must be 47"),
    ({"exponent": 0}, "exponent must be a positive number"),
    ({"tau_act": 0.0}, "tau_act must be a positive number"),
    ({"smoothness": -1.0}, "smoothness must be >= 0"),
    ({"dofs": "index_mcp_flex"}, "dofs must be a list of DoF names"),
    ({"tol": -1.0}, "tol must be a positive number"),
    ({"max_iter": 0}, "max_iter must be a positive integer"),
    ({"model": "thelen"}, "model must be 'hill' or 'ideal'"),
])  # fmt: skip
def test_meaningless_estimation_options_are_refused(hand, options, message):
    t = np.linspace(0, 0.5, 6)
    q = np.zeros((6, hand.nq))
    with pytest.raises(ValueError, match=message):
        hand.estimate_activations(t, q, q, q, **options)


def test_empty_and_misnamed_inputs(hand, markers):
    with pytest.raises(ValueError, match=r"no rows"):
        hand.joint_torque(np.zeros((0, hand.nq)), np.zeros((0, hand.nq)), np.zeros((0, hand.nq)))
    with pytest.raises(ValueError, match="mode must be 'trajectory' or 'frame'"):
        hand.markers_to_angles(markers, mode="frames")


# -- item 10: messages with context ---------------------------------------------------------
def test_binary_files_are_named(tmp_path, hand):
    for suffix in (".mot", ".csv"):
        path = tmp_path / f"binary{suffix}"
        path.write_bytes(bytes(range(128, 256)) * 4)
        with pytest.raises(io.MotionFileError, match=rf"binary{suffix}: not a text file"):
            io.read_motion(path, hand.joint_names)
    trc = tmp_path / "binary.trc"
    trc.write_bytes(b"PathFileType\t4\n" + bytes(range(128, 256)))
    with pytest.raises(io.MotionFileError, match="binary.trc: not a text file"):
        io.read_markers(trc)


# -- item 1: derivatives that do not depend on the sampling rate ----------------------------
@pytest.mark.parametrize("rate, frames", [(100.0, 20), (100.0, 200), (1000.0, 200), (1000.0, 2000), (10000.0, 200)])
def test_spline_derivatives_hold_at_high_rates(rate, frames):
    """A 1 Hz sinusoid (0.5 rad): v and a within 5 % of their amplitudes at the interior frames,
    all but the first and last max(3, 10 %) (the natural end conditions reach about 3 frames
    in); the 1 kHz x 0.2 s case lost 100 % of its acceleration before."""
    from hand_ocp.activation_estimation import derivatives_from_spline

    w = 2 * math.pi
    t = np.arange(frames) / rate
    q = (0.5 * np.sin(w * t) + 0.3)[:, None]
    v, a = derivatives_from_spline(t, q)
    edge = max(3, frames // 10)
    inner = slice(edge, -edge)
    assert np.abs(v[inner, 0] - 0.5 * w * np.cos(w * t[inner])).max() < 0.05 * 0.5 * w
    assert np.abs(a[inner, 0] + 0.5 * w * w * np.sin(w * t[inner])).max() < 0.05 * 0.5 * w * w


def test_the_pipeline_keeps_the_acceleration_of_a_1_khz_clip(tmp_path, capsys):
    """The issue's case: 1 Hz MCP motion sampled at 1 kHz over 0.2 s (`pipeline --motion
    clip1k.mot`) had a peak acceleration of 6.4e-4 rad/s^2 for a true 19.6; now within 5 % at the
    interior frames of the written joint_accelerations.sto."""
    t = np.arange(200) / 1000.0
    amplitude = math.radians(30)
    motion = io.write_storage(tmp_path / "clip1k.mot", t, {"index_mcp_flex": np.degrees(amplitude * np.sin(2 * math.pi * t) + 0.6)}, in_degrees=True)
    assert main(["pipeline", "--motion", str(motion), "--out", str(tmp_path / "run"), "--dofs", "index_mcp_flex"]) == 0
    labels, data, _ = io.read_storage(tmp_path / "run" / "joint_accelerations.sto")
    a = data[2:-2, labels.index("index_mcp_flex")]
    truth = -amplitude * (2 * math.pi) ** 2 * np.sin(2 * math.pi * t[2:-2])
    assert np.abs(a - truth).max() < 0.05 * amplitude * (2 * math.pi) ** 2


def test_derivative_warnings_reach_the_manifest(tmp_path, capsys):
    """A 5-frame clip is interpolated, not smoothed: the command says so and its manifest too."""
    motion = _mcp_motion(tmp_path, frames=5)
    assert main(["activations", "--motion", str(motion), "--out", str(tmp_path / "so"), "--dofs", "index_mcp_flex"]) == 0
    assert "v and a: 5 frames are too few to choose the smoothing" in capsys.readouterr().out
    manifest = json.loads((tmp_path / "so_manifest.json").read_text())
    assert any("5 frames are too few to choose the smoothing" in w for w in manifest["warnings"])


def test_short_clips_and_tiny_steps_are_reported():
    from hand_ocp.activation_estimation import derivatives_from_spline

    t = np.arange(5) / 100.0
    with pytest.warns(RuntimeWarning, match="v and a: 5 frames are too few to choose the smoothing"):
        derivatives_from_spline(t, np.sin(t)[:, None])
    with pytest.raises(ValueError, match="below 1 µs"):
        derivatives_from_spline(np.arange(30) * 1e-9, np.zeros((30, 1)))


def test_a_failed_marker_ik_frame_is_nan(hand, markers):
    """One IPOPT iteration cannot fit the markers: those frames have no angles, no plausible ones."""
    res = hand.markers_to_angles(markers, mode="frame", max_iter=1)
    failed = ~res.converged
    assert failed.any()
    assert np.isnan(res.q[failed]).all() and np.isnan(res.marker_error[failed]).all()
    assert np.isfinite(res.q[~failed]).all()


def test_progress_and_stages_without_a_terminal(tmp_path):
    """Piped stderr: one line per stage and a progress line every 10 % of the frames."""
    import subprocess
    import sys
    from pathlib import Path

    motion = _mcp_motion(tmp_path, frames=40)
    result = subprocess.run([str(Path(sys.executable).with_name("hand-ocp")), "activations", "--motion", str(motion), "--dofs", "index_mcp_flex",
                             "--out", str(tmp_path / "so")], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "-> static optimisation (frame mode) over 40 frames" in result.stderr
    assert [line for line in result.stderr.splitlines() if line.startswith("static optimisation:")][-1] == "static optimisation: 40/40 frames"


def test_progress_inside_trajectory_nlps_and_marker_ik(tmp_path, markers):
    """One NLP over every frame reports its IPOPT iterations (a line every 10 off a terminal);
    marker IK frame by frame reports its frames. Before: no line between the stage lines."""
    import subprocess
    import sys
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("hand-ocp"))
    motion = _mcp_motion(tmp_path, frames=40)
    result = subprocess.run([exe, "activations", "--motion", str(motion), "--mode", "trajectory", "--out", str(tmp_path / "so")],
                            capture_output=True, text=True, timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.startswith("static optimisation: IPOPT iteration")]
    assert lines and lines[0] == "static optimisation: IPOPT iteration 0"
    trc = io.write_trc(tmp_path / "m.trc", markers.names, markers.positions, markers.rate)
    result = subprocess.run([exe, "kinematics", "--markers", str(trc), "--mode", "frame", "--out", str(tmp_path / "ik")], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert [line for line in result.stderr.splitlines() if line.startswith("marker IK:")][-1] == "marker IK: 12/12 frames"
