"""Passive torques (Eqs 2.31-2.33, Tables 2.6/2.8), Eq 2.29 signs, thesis §2.3.2 figures."""

import numpy as np
import pytest

from hand_ocp.model import tables
from hand_ocp.reports import motions, reference, scenarios
from conftest import random_states

DEG = np.pi / 180


def test_tables_converted_to_si_once():
    # Table 2.6: 1.27 N·mm·s/° = 1.27e-3 * 180/pi N·m·s/rad
    assert tables.TABLE_2_6[("index", "mcp_flex")] == pytest.approx(1.27e-3 * 180 / np.pi, rel=1e-15)
    A, B, C, D, E, F = tables.TABLE_2_8_FINGER["mcp_flex"]
    assert (A, C) == pytest.approx((1.01e-3, 3.39e-3))  # N·m
    assert (B, D) == pytest.approx((0.05 * 180 / np.pi,) * 2)  # 1/rad
    assert (E, F) == pytest.approx((70.96 * DEG, 13.68 * DEG))  # rad


def test_stiffness_at_index_mcp_90_degrees(hand):
    # Eq 2.32 with the Table 2.8 coefficients (row-shift fixed) in the printed units:
    ref_nmm = 1.01 * (np.exp(-0.05 * (90 - 70.96)) - 1) - 3.39 * (np.exp(0.05 * (90 - 13.68)) - 1)
    q = np.zeros(hand.nq)
    q[hand.joint_names.index("index_mcp_flex")] = 90 * DEG
    tau = hand.stiffness_torque(q)[hand.joint_names.index("index_mcp_flex")]
    assert tau == pytest.approx(ref_nmm * 1e-3, rel=1e-12)
    assert abs(tau) == pytest.approx(0.151, abs=0.0005), "thesis: |tau_s| reaches 0.151 N·m at 90°"


def test_thumb_linear_stiffness(hand):
    q = np.zeros(hand.nq)
    j = hand.joint_names.index("thumb_mcp_flex")
    q[j] = 30 * DEG
    # Eq 2.33: -h (q - q0), h = 1.745 N·mm/°, q0 = 10°: -1.745 * 20 N·mm
    assert hand.stiffness_torque(q)[j] == pytest.approx(-1.745 * 20 * 1e-3, rel=1e-12)


def _printed_damping(name, v_rad):
    """K q' of Eq 2.31 with the printed Table 2.6 (N·mm·s/°) and q' in °/s: N·mm."""
    digit, _, dof = name.partition("_")
    return tables.TABLE_2_6_PRINTED.get((digit, dof), 0.0) * np.degrees(v_rad)


def _printed_stiffness(name, q_rad):
    """tau_s of Eqs 2.32-2.33 with the printed Table 2.8 and q in degrees: N·mm."""
    digit, _, dof = name.partition("_")
    q_deg = np.degrees(q_rad)
    if digit == "thumb":
        h, q0 = tables.TABLE_2_8_THUMB_PRINTED[dof]
        return -h * (q_deg - q0)
    if dof in tables.TABLE_2_8_FINGER_PRINTED:
        A, B, C, D, E, F = tables.TABLE_2_8_FINGER_PRINTED[dof]
        return A * (np.exp(-B * (q_deg - E)) - 1) - C * (np.exp(D * (q_deg - F)) - 1)
    return 0.0


def test_passive_and_joint_torque_signs(hand):
    """Eq 2.29 against independent pieces: Pinocchio's numeric RNEA for the link torque and the
    passive torques from the printed tables in N·mm and degrees (converted here, once)."""
    import pinocchio as pin

    q, v, a = random_states(hand, 5, seed=7)
    data = hand.pinocchio_model.createData()
    names = hand.joint_names
    for k in range(5):
        link = pin.rnea(hand.pinocchio_model, data, q[k], v[k], a[k])
        tau_d = 1e-3 * np.array([_printed_damping(n, v[k, j]) for j, n in enumerate(names)])
        tau_s = 1e-3 * np.array([_printed_stiffness(n, q[k, j]) for j, n in enumerate(names)])
        # round-off: |tau| <~ 1 N·m with exp() terms of up to e^5: 1e-12 N·m is 1e4 eps
        assert np.abs(hand.damping_torque(v[k]) - tau_d).max() < 1e-12
        assert np.abs(hand.stiffness_torque(q[k]) - tau_s).max() < 1e-12
        assert np.abs(hand.passive_torque(q[k], v[k]) - (tau_s - tau_d)).max() < 1e-12
        assert np.abs(hand.joint_torque(q[k], v[k], a[k]) - (link + tau_d - tau_s)).max() < 1e-12
        assert np.abs(hand.joint_torque(q[k], v[k], a[k], convention="thesis") - (link + tau_d + tau_s)).max() < 1e-12
    # a flexed index MCP at rest: tissues extend it (tau_s < 0), muscles must flex (tau > 0)
    q0 = np.zeros(hand.nq)
    j = hand.joint_names.index("index_mcp_flex")
    q0[j] = 80 * DEG
    assert hand.passive_torque(q0, np.zeros(hand.nq))[j] < 0
    assert hand.joint_torque(q0, np.zeros(hand.nq), np.zeros(hand.nq))[j] > 0.05  # N·m
    # damping opposes motion: a flexing joint feels an extending passive torque
    v0 = np.zeros(hand.nq)
    v0[j] = 1.0
    assert hand.passive_torque(np.zeros(hand.nq), v0)[j] - hand.passive_torque(np.zeros(hand.nq), 0 * v0)[j] < 0


@pytest.fixture(scope="module")
def report(hand):
    return scenarios.skeletal_dynamics_report(hand)


def test_eq_2_34_damping_maxima(report):
    # max |K q'| = K_j A_j omega exactly; the thesis prints it rounded to 0.01 N·m
    for dof, printed in reference.THESIS_DAMPING_MAX_INDEX.items():
        exact = tables.TABLE_2_6[("index", dof)] * motions.EQ_2_34[dof][0] * DEG * motions.EQ_2_34_OMEGA
        assert report["damping_max_index"][dof] == pytest.approx(exact, rel=0.02)
        assert round(report["damping_max_index"][dof], 2) == printed, f"{dof}: thesis prints {printed} N·m"


def test_eq_2_34_link_torque_peak_to_peak(report):
    # thesis §2.3.2 prints peak-to-peak link torques to 0.001 N·m (gravity along -z of {BH})
    for finger, printed in reference.THESIS_LINK_PTP_MCP.items():
        assert report["link_ptp_mcp"][finger] == pytest.approx(printed, abs=0.001), finger
    for dof, printed in reference.THESIS_LINK_PTP_MIDDLE.items():
        assert report["link_ptp_middle"][dof] == pytest.approx(printed, abs=0.001), dof


def test_eq_2_34_stiffness_peak_to_peak(report, hand):
    # thesis Fig 2.21 discussion: tau_s peak-to-peak 0.3 N·m at the index MCP (Eq 2.34 reaches 100°)
    j = hand.joint_names.index("index_mcp_flex")
    assert np.ptp(report["tau_s"][:, j]) == pytest.approx(0.3, abs=0.015)
