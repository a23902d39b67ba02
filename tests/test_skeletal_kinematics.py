"""Model 1 (partial): marker set, synthetic markers, optimal marker IK, marker file I/O."""

import numpy as np
import pytest

from hand_ocp import Hand, io, motions
from hand_ocp.skeletal_kinematics import MarkerData


@pytest.fixture(scope="module")
def grasp(hand):
    model = hand.pinocchio_model
    t = np.arange(60) / 100.0
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    return t, q


def _moving_base(t):
    B = np.tile(np.eye(4), (len(t), 1, 1))
    angle = 0.3 * np.sin(2 * t)
    B[:, 0, 0], B[:, 0, 1], B[:, 1, 0], B[:, 1, 1] = np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)
    B[:, :3, 3] = np.array([0.3, 0.1, 0.8]) + 0.02 * np.sin(t)[:, None]
    return B


def test_marker_set_of_fig_2_7(hand):
    names = [m.name for m in hand.marker_set]
    assert len(names) == 26
    for n in (2, 3, 4, 5):
        assert {f"MCP{n}", f"PIP{n}", f"DIP{n}", f"Tip{n}"} <= set(names)
    assert {"CMC1", "MCP1", "IP1", "Tip1", "BH0", "BHx", "BHy", "BT0", "BTx", "BTy"} <= set(names)
    X = np.asarray(hand.marker_positions_fun()(np.zeros(hand.nq)))
    pip = X[:, names.index("PIP2")]
    joint = hand.body_placements(np.zeros(hand.nq))["index_medial"][:3, 3]
    assert pip - joint == pytest.approx([0, 0, 0.0099], abs=1e-12)  # Table 2.5 radius, dorsal (+z of {BH})


@pytest.mark.parametrize("mode", ["trajectory", "frame"])
def test_noise_free_grasp_is_recovered(hand, grasp, mode):
    t, q = grasp
    markers = hand.synthesize_markers(q, rate=100.0, base_pose=_moving_base(t))
    res = hand.markers_to_angles(markers, mode=mode)
    assert set(res.status) == {"Solve_Succeeded"}
    assert np.abs(res.q - q).max() < 1e-5  # rad
    assert np.nanmax(res.marker_error) < 1e-4  # m: E_i <= 0.1 mm (Eq 2.28)
    np.testing.assert_allclose(res.base_pose, _moving_base(t), atol=1e-12)  # Algorithm 2.1


def test_noisy_markers(hand, grasp):
    t, q = grasp
    markers = hand.synthesize_markers(q, noise=0.0005, seed=3)
    frame = hand.markers_to_angles(markers, mode="frame")
    smooth = hand.markers_to_angles(markers, mode="trajectory", smoothness=1e-5)
    rms = lambda r: np.degrees(np.sqrt(np.mean((r.q - q) ** 2)))  # noqa: E731
    # 0.5 mm noise on the 30 mm BH cluster tilts {BH} by ~1°, which dominates the error
    assert rms(frame) < 4.0 and rms(smooth) <= rms(frame)


def test_an_occluded_marker_is_bridged(hand, grasp):
    t, q = grasp
    markers = hand.synthesize_markers(q, occlusions={"DIP2": (20, 40)})
    res = hand.markers_to_angles(markers)
    i = markers.names.index("DIP2")
    truth = hand.synthesize_markers(q).positions[:, i]
    assert np.isnan(res.marker_error[20:40, i]).all() and np.isfinite(res.marker_error[:20, i]).all()
    assert np.linalg.norm(res.reconstructed[20:40, i] - truth[20:40], axis=1).max() < 1e-4  # m
    assert np.abs(res.q - q).max() < 1e-4  # rad: the default smoothness term biases by ~1e-5


@pytest.mark.parametrize("suffix", [".c3d", ".trc", ".csv"])
def test_marker_file_round_trips(hand, grasp, tmp_path, suffix):
    t, q = grasp
    markers = hand.synthesize_markers(q[:10], occlusions={"Tip3": (2, 4)})
    writer = {".c3d": io.write_c3d, ".trc": io.write_trc, ".csv": io.write_markers_csv}[suffix]
    path = writer(tmp_path / f"m{suffix}", markers.names, markers.positions, markers.rate)
    names, X, rate = io.read_markers(path)
    assert names == markers.names and rate == pytest.approx(100.0)
    assert np.array_equal(np.isnan(X), np.isnan(markers.positions))
    assert np.nanmax(np.abs(X - markers.positions)) < 1e-7  # m (mm files keep 6 decimals)


def test_bad_marker_input(hand, grasp, tmp_path):
    t, q = grasp
    markers = hand.synthesize_markers(q[:5])
    with pytest.raises(ValueError, match="unknown marker name"):
        hand.markers_to_angles(MarkerData(["MCP2x"] + markers.names[1:], markers.positions, 100.0))
    X = markers.positions.copy()
    X[2, markers.names.index("BHx")] = np.nan
    with pytest.raises(ValueError, match=r"BHx is missing \(NaN\) in frame\(s\) \[2\]"):
        hand.markers_to_angles(MarkerData(markers.names, X, 100.0))
    # a TRC that says metres but holds millimetres
    path = io.write_trc(tmp_path / "m.trc", markers.names, markers.positions, 100.0, units="mm")
    path.write_text(path.read_text().replace("\tmm\t", "\tm\t"))
    with pytest.raises(io.MotionFileError, match="units look wrong"):
        io.read_markers(path)
    # a CSV without units whose scale fits neither m nor mm
    bad = tmp_path / "bad.csv"
    io.write_csv(bad, np.arange(5) / 100.0, {"MCP2_x": np.zeros(5), "MCP2_y": np.zeros(5), "MCP2_z": np.zeros(5),
                                            "PIP2_x": np.full(5, 8.0), "PIP2_y": np.zeros(5), "PIP2_z": np.zeros(5)})  # fmt: skip
    with pytest.raises(io.MotionFileError, match="cannot tell whether the markers are in m or mm"):
        io.read_markers(bad)
    with pytest.raises(ValueError, match="method 'thesis' is not available"):
        hand.markers_to_angles(markers, method="thesis")


def test_kinematics_command(hand, grasp, tmp_path, capsys):
    from hand_ocp.cli import main

    t, q = grasp
    markers = hand.synthesize_markers(q[:20])
    path = io.write_c3d(tmp_path / "trial.c3d", markers.names, markers.positions, markers.rate)
    assert main(["kinematics", "--markers", str(path), "--out", str(tmp_path / "q.mot")]) == 0
    labels, data, in_degrees = io._read_storage(tmp_path / "q.mot")
    assert in_degrees and np.abs(np.radians(data[:, 1:]) - q[:20]).max() < 1e-4
    assert "RMS E_i [mm]" in capsys.readouterr().out
