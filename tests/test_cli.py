"""Every subcommand runs on small inputs and writes what it says."""

import numpy as np
import pinocchio as pin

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
                 "fig2_20_stiffness_torque.png", "fig2_21_index_mcp_components.png"):  # fmt: skip
        assert (tmp_path / name).stat().st_size > 0, name
    data = np.genfromtxt(tmp_path / "eq_2_34_torques.csv", delimiter=",", names=True)
    assert len(data) == 1001
    assert abs(data["tau_d_index_mcp_flex_Nm"]).max() > 0.1
    assert "peak-to-peak link torque" in capsys.readouterr().out
