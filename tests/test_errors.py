"""Bad input gets a clear error."""

import numpy as np
import pytest

from hand_ocp import Hand
from hand_ocp.model import urdf
from hand_ocp.cli import main


def test_wrong_length_state(hand):
    z = np.zeros(hand.nq)
    with pytest.raises(ValueError, match=r"q must have shape \(26,\)"):
        hand.inverse_dynamics(np.zeros(25), z, z)
    with pytest.raises(ValueError, match=r"a must have shape"):
        hand.inverse_dynamics(z, z, np.zeros((3, 27)))
    with pytest.raises(ValueError, match="same number of rows"):
        hand.joint_torque(np.zeros((3, 26)), np.zeros((4, 26)), np.zeros((3, 26)))


def test_non_finite_state(hand):
    z = np.zeros(hand.nq)
    bad = z.copy()
    bad[7] = np.nan
    with pytest.raises(ValueError, match="non-finite.*index_mcp_flex"):
        hand.inverse_dynamics(bad, z, z)
    bad[7] = np.inf
    with pytest.raises(ValueError, match="v has non-finite"):
        hand.passive_torque(z, bad)


def test_unknown_side():
    with pytest.raises(ValueError, match="side must be 'right' or 'left'"):
        Hand.default(side="up")


def test_hand_length_in_millimetres_is_refused():
    with pytest.raises(ValueError, match="looks like millimetres"):
        Hand.from_hand_length(190)


def test_unreadable_urdf(tmp_path):
    with pytest.raises(ValueError, match="cannot read URDF"):
        Hand.from_urdf(tmp_path / "missing.urdf")


def test_malformed_urdf(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'><parent link='a'/></robot>")
    with pytest.raises(ValueError, match="URDF"):
        Hand.from_urdf(path)
    with pytest.raises(ValueError):
        urdf.validate_urdf("this is not xml")


def test_out_of_range_reports_joint_names(hand):
    q = np.zeros(hand.nq)
    q[hand.joint_names.index("index_mcp_flex")] = np.radians(100)
    assert hand.out_of_range(q) == ["index_mcp_flex"]


def test_cli_user_error_is_one_line(capsys, tmp_path):
    assert main(["model", "--hand-length", "5000", "--out", str(tmp_path / "x.urdf")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hand-ocp: error: hand length")


def test_missing_compiler_says_what_to_install(monkeypatch, tmp_path):
    from hand_ocp.symbolic import bridge

    monkeypatch.delenv("CXX", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty directory: no compiler on PATH
    with pytest.raises(bridge.BackendError, match="apt-get install g\\+\\+"):
        bridge.toolchain()
    monkeypatch.setenv("CXX", "/nonexistent/g++")
    with pytest.raises(bridge.BackendError, match="not an executable C\\+\\+ compiler"):
        bridge.toolchain()


def test_unknown_convention(hand):
    with pytest.raises(ValueError, match="convention must be"):
        hand.joint_torque_fun(convention="opensim")


@pytest.mark.parametrize(
    "argv",
    [
        ["model", "--side", "up", "--out", "x.urdf"],
        ["nonsense"],
        ["moment-arms", "--out", "x"],
        ["kinematics", "--markers", "missing.c3d", "--out", "q.mot"],
        ["activations", "--motion", "missing.mot", "--out", "so"],
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "error" in err[0] and "Traceback" not in err[0], err
