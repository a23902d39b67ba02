"""Pinch strength: two fingertips squeezing a free gauge (hand_ocp.pinch).

The LP is checked against two independent computations: each finger alone along the line of
action (the fingers share no muscle, so the pinch is the weaker of the two) and static
optimisation with the pinch forces given as external loads (IPOPT, another solver and another
assembly of the same balance).
"""

from __future__ import annotations

import numpy as np
import pytest

from hand_ocp import Hand, pinch
from hand_ocp.model import tables
from hand_ocp.names import LBF
from hand_ocp.reports import feasibility, postures

GAP = 0.020  # m
MAX_ANGLE = np.radians(60.0)
TOL_N = 1e-8  # N: LP duality gap and primal residual


@pytest.fixture(scope="module")
def hand():
    return Hand.default()


@pytest.fixture(scope="module")
def pose(hand):
    q0 = postures.posture_angles(hand)["tip pinch"]
    return q0, pinch.pinch_posture(hand, q0, gap=GAP, max_angle=MAX_ANGLE, dofs=list(feasibility.PINCH_DOFS))


@pytest.fixture(scope="module")
def strength(hand, pose):
    return pinch.pinch_strength(hand, pose[1].q)


def test_the_pad_normal_is_palmar_on_the_extended_index_and_the_tip_is_the_frame_origin(hand):
    q = np.zeros(hand.nq)
    p, n = pinch.pad_fun(hand, "index")(q)
    np.testing.assert_allclose(np.asarray(n).ravel(), [0.0, 0.0, -1.0], atol=1e-12)  # {BH} z is dorsal
    np.testing.assert_allclose(np.asarray(p).ravel(), hand.body_placements(q)["index_tip"][:3, 3], atol=1e-15)


def test_the_posture_puts_the_tips_gap_apart_facing_within_the_angle(hand, pose):
    q0, P = pose
    placements = hand.body_placements(P.q)
    distance = np.linalg.norm(placements["thumb_tip"][:3, 3] - placements["index_tip"][:3, 3])
    assert abs(distance - GAP) <= 1e-9, f"tip distance {distance * 1e3:.6f} mm, wanted {GAP * 1e3} mm (to 1e-6 mm)"
    assert P.pad_angles[0] <= MAX_ANGLE + 1e-6 and P.pad_angles[1] <= 1e-6, np.degrees(P.pad_angles)
    moved = [hand.joint_names.index(d) for d in feasibility.PINCH_DOFS]
    still = np.setdiff1d(np.arange(hand.nq), moved)
    np.testing.assert_array_equal(P.q[still], q0[still])
    assert hand.out_of_range(P.q) == [], "the posture must stay inside the ranges of motion"
    # one cached solver per (fingers, DoFs): the gap is its parameter, not baked into the graph
    wider = pinch.pinch_posture(hand, q0, gap=1.5 * GAP, max_angle=MAX_ANGLE, dofs=list(feasibility.PINCH_DOFS))
    placements = hand.body_placements(wider.q)
    assert abs(np.linalg.norm(placements["thumb_tip"][:3, 3] - placements["index_tip"][:3, 3]) - 1.5 * GAP) <= 1e-9


def test_pinch_strength_is_certified_and_is_the_weaker_finger_alone(hand, pose, strength):
    q = pose[1].q
    assert strength.status == "Optimal" and strength.force > 0
    assert abs(strength.gap) <= TOL_N and strength.residual <= TOL_N, (strength.gap, strength.residual)
    thumb = hand.fingertip_force_capacity(q, "thumb", [strength.direction]).force[0]
    index = hand.fingertip_force_capacity(q, "index", [-strength.direction]).force[0]
    # two LPs of HiGHS at 1e-9 relative accuracy on forces of about 10 N: 1e-6 N
    assert abs(strength.force - min(thumb, index)) <= 1e-6, (strength.force, thumb, index)


def _hold(hand, q, strength, scale):
    f = scale * strength.force * strength.direction
    t, Q, Z = np.array([0.0]), q[None], np.zeros((1, hand.nq))
    return hand.estimate_activations(t, Q, Z, Z, dofs=strength.dof_names, external_forces={"thumb_tip": -f, "index_tip": f})


def test_static_optimisation_holds_the_pinch_below_its_strength_and_not_above(hand, pose, strength):
    q = pose[1].q
    below = _hold(hand, q, strength, 0.99)
    with pytest.warns(RuntimeWarning, match="reserve actuators above"):
        above = _hold(hand, q, strength, 1.05)
    # W_r = 1e6 (N·m)^-2 trades a reserve against the marginal effort, which grows as muscles near
    # u = 1 at 99 % of the strength, so the reserve there is not zero (1.5e-5 N·m measured) but a
    # small part of what 1 % more force would leave unbalanced, 0.01 s |J_thumb^T d - J_index^T d|
    # (6.8e-4 N·m measured at 1.01 x): at most a tenth of it
    idx = [hand.joint_names.index(d) for d in strength.dof_names]
    d = strength.direction
    lever = hand.frame_jacobian(q, "thumb_tip")[:3, idx].T @ d - hand.frame_jacobian(q, "index_tip")[:3, idx].T @ d
    one_percent = 0.01 * strength.force * np.max(np.abs(lever))  # N·m
    assert below.success.all() and np.max(np.abs(below.reserve)) <= 0.1 * one_percent, (below.reserve, one_percent)
    assert np.max(np.abs(above.reserve)) >= 1e-3, f"5 % above the strength must need reserves (held criterion 1e-3 N·m): {above.reserve}"
    need = hand.joint_torque(q, np.zeros(hand.nq), np.zeros(hand.nq))[idx] - below.tau_external[0]
    assert np.max(np.abs(below.tau_mt[0] + below.reserve[0] - need)) <= 1e-8


def test_bad_pinch_input_is_refused(hand, pose):
    q = pose[1].q
    with pytest.raises(ValueError, match="two different fingers"):
        pinch.pinch_strength(hand, q, fingers=("index", "index"))
    with pytest.raises(ValueError, match="finite joint angles"):
        pinch.pinch_strength(hand, np.full(hand.nq, np.nan))
    with pytest.raises(ValueError, match="cannot face each other"):
        pinch.pinch_posture(hand, pose[0], gap=0.5)
    with pytest.raises(ValueError, match="no flexing finger"):
        pinch.pad_fun(hand, "wrist")


def test_mathiowetz_1985_tip_pinch_is_converted_once_from_pounds():
    assert len(tables.MATHIOWETZ_1985_TIP_PINCH) == 46  # 23 rows of the reprint, men and women
    assert tables.MATHIOWETZ_1985_TIP_PINCH[("men", "20-24", "dominant")] == (18.0 * LBF, 3.0 * LBF)
    assert abs(tables.MATHIOWETZ_1985_TIP_PINCH[("women", "75+", "dominant")][0] - 42.703) <= 1e-3  # 9.6 lbf in N


def test_the_default_tip_pinch_is_one_corner_of_the_ranges(hand, pose):
    """docs/capacity.md: with the thumb CMC palmar of the MCPs, the postures whose pads face within
    60° are nearly one corner of the ranges, so the solve ends there from any start (12 starts
    measured; two here) with the thumb CMC F/E at its upper limit. IPOPT's tolerance (1e-8) bounds
    the spread of the two ends: 1e-5 rad."""
    J = hand.joint_names
    start = np.zeros(hand.nq)
    for name, degrees in (("thumb_cmc_abd", 10.0), ("thumb_mcp_flex", 10.0), ("thumb_ip_flex", 10.0), ("index_mcp_flex", 30.0), ("index_pip_flex", 40.0), ("index_dip_flex", 20.0)):
        start[J.index(name)] = np.radians(degrees)
    other = pinch.pinch_posture(hand, start, gap=GAP, max_angle=MAX_ANGLE, dofs=list(feasibility.PINCH_DOFS))
    solved = [J.index(d) for d in feasibility.PINCH_DOFS]  # the others stay where each start put them
    assert np.max(np.abs(other.q[solved] - pose[1].q[solved])) <= 1e-5, np.degrees(other.q[solved] - pose[1].q[solved])
    j = J.index("thumb_cmc_flex")
    assert abs(pose[1].q[j] - hand.limits[1][j]) <= 1e-8
