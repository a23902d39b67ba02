"""Moving path points (OpenSim's MovingPathPoint): a point whose position in its link is a
polynomial of one joint angle, and the moving joint pulleys of the default flexors built on it."""

import numpy as np
import pytest

from conftest import central_difference_bound, hinge_urdf
from hand_ocp import Hand
from hand_ocp.model import muscle_design, muscle_file

#: base point, a moving point on the base, an arm point (hinge about z at the origin)
MOVING_FILE = """format = "hand_ocp.muscles"
version = 1
[[paths]]
name = "M"
muscle = "M"
role = "flexor"
points = [
  { body = "base", position = [-0.03, -0.01, 0.0] },
  { body = "base", position = [0.0, -0.012, 0.001], moving = { joint = "hinge_flex", position = [[-0.004, 0.002, 0.0], [0.0, -0.003, 0.0005]] } },
  { body = "arm", position = [0.03, -0.01, 0.0] },
]
"""


def _hinge_hand(tmp_path, text=MOVING_FILE):
    muscles = tmp_path / "m.toml"
    muscles.write_text(text)
    return Hand.from_files(hinge_urdf(tmp_path), muscles)


def _closed_form_length(theta):
    """The same path in numpy: the moving point at p0 + c1 theta + c2 theta^2 in the base, the
    arm point rotated by theta about z."""
    A = np.array([-0.03, -0.01, 0.0])
    P = np.array([0.0, -0.012, 0.001]) + theta * np.array([-0.004, 0.002, 0.0]) + theta**2 * np.array([0.0, -0.003, 0.0005])
    c, s = np.cos(theta), np.sin(theta)
    B = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array([0.03, -0.01, 0.0])
    return np.linalg.norm(P - A) + np.linalg.norm(B - P)


def test_a_moving_point_follows_its_polynomial(tmp_path):
    """Lengths equal the closed form to 1e-15 m; J = -dl/dq by AD equals a central difference
    within the Richardson bound of its step (the point's motion is in J)."""
    hand = _hinge_hand(tmp_path)
    theta = np.linspace(-1.5, 1.5, 13)
    lengths = hand.musculotendon_length(theta[:, None])[:, 0]
    assert np.abs(lengths - np.array([_closed_form_length(t) for t in theta])).max() < 1e-15
    h = 1e-5
    d_h = np.array([-(_closed_form_length(t + h) - _closed_form_length(t - h)) / (2 * h) for t in theta])
    d_2h = np.array([-(_closed_form_length(t + 2 * h) - _closed_form_length(t - 2 * h)) / (4 * h) for t in theta])
    J = hand.moment_arms(theta[:, None])[:, 0, 0]
    assert np.all(np.abs(J - d_h) <= central_difference_bound(d_h, d_2h, 0.07, h))
    # the same path with the point fixed at p0 has another moment arm: the motion is counted
    fixed = _hinge_hand(tmp_path, MOVING_FILE.replace(', moving = { joint = "hinge_flex", position = [[-0.004, 0.002, 0.0], [0.0, -0.003, 0.0005]] }', ""))
    assert np.abs(fixed.moment_arms(theta[:, None])[:, 0, 0] - J).max() > 1e-3


@pytest.mark.parametrize("bad, message", [
    ('joint = "hinge_flex", position', None),
    ('joint = "elbow", position', "moves with 'elbow', which is not a joint of this model"),
    ('joint = 3, position', "field 'joint': must be a joint name"),
    ('joint = "hinge_flex", scaled', "reference length"),
])  # fmt: skip
def test_malformed_moving_points_are_refused(tmp_path, bad, message):
    text = MOVING_FILE.replace('joint = "hinge_flex", position', bad)
    if message is None:
        assert _hinge_hand(tmp_path, text).n_paths == 1
        return
    with pytest.raises(ValueError, match=message):
        _hinge_hand(tmp_path, text)


def test_a_polynomial_of_too_high_degree_is_refused(tmp_path):
    rows = ", ".join(["[0.0, 0.0, 0.0]"] * 7)
    text = MOVING_FILE.replace("[[-0.004, 0.002, 0.0], [0.0, -0.003, 0.0005]]", f"[{rows}]")
    with pytest.raises(muscle_file.MuscleFileError, match="must be 1 to 6 rows"):
        _hinge_hand(tmp_path, text)


@pytest.mark.parametrize("c_over_m", [1.2, 1.5, 1.6])
def test_the_joint_pulley_depth_holds_the_moment_arm_exactly(c_over_m):
    """Closed form: with the pulley on the bisector at joint_pulley_depth, each half of the
    path from a fixed pulley (c along the bone, m deep) is c - m phi long, so l = 2c - m theta
    and the moment arm is m at every angle, extension included (to 1e-12 m)."""
    m, c = 0.0098, c_over_m * 0.0098
    for theta in np.radians(np.linspace(-40.0, 110.0, 31)):
        phi = theta / 2
        rho = muscle_design.joint_pulley_depth(phi, c, m)
        P = rho * np.array([-np.sin(phi), -np.cos(phi)])  # on the bisector, palmar
        assert abs(np.linalg.norm(P - np.array([-c, -m])) - (c - m * phi)) < 1e-12


def test_default_flexor_moment_arms_stay_constant_over_the_range(hand):
    """The moving joint pulleys hold every finger flexor's moment arm within 2.5 % of its
    near-neutral (Ketchum-fitted) value over each joint's range of motion (its polynomial
    fit's error); with two fixed pulleys FDP2's grew to 1.9 times at the PIP."""
    model = hand.pinocchio_model
    for name in ("FDP2", "FDS2", "FDP3", "FDS4", "FDP5"):
        i = hand.path_names.index(name)
        digit = {"2": "index", "3": "middle", "4": "ring", "5": "little"}[name[-1]]
        for level in ("mcp", "pip", "dip"):
            j = hand.joint_names.index(f"{digit}_{level}_flex")
            q = np.zeros((25, hand.nq))
            q[:, j] = np.linspace(model.lowerPositionLimit[j], model.upperPositionLimit[j], 25)
            J = hand.moment_arms(q)[:, i, j]
            neutral = hand.moment_arms(np.zeros(hand.nq))[i, j]
            if neutral == 0.0:  # FDS does not cross the DIP
                continue
            assert np.abs(J / neutral - 1).max() < 0.025, (name, level, J / neutral)


def test_moving_points_survive_a_left_hand_and_a_scaled_hand(hand):
    """Mirrored (left) and scaled hands carry the moving pulleys too: the left FDP2's PIP
    moment arm equals the right's at every angle, and a 0.22 m hand's is scaled by its bones."""
    left = Hand.default(side="left")
    j, i = hand.joint_names.index("index_pip_flex"), hand.path_names.index("FDP2")
    q = np.zeros((9, hand.nq))
    q[:, j] = np.linspace(0.0, 1.9, 9)
    assert np.abs(left.moment_arms(q)[:, i, j] - hand.moment_arms(q)[:, i, j]).max() < 1e-12
    big = Hand.from_hand_length(0.22)
    J = big.moment_arms(q)[:, i, j]
    assert np.abs(J / J[0] - 1).max() < 0.025 and J[0] > hand.moment_arms(q)[0, i, j]
