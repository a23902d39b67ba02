"""Model 3: 47 paths, Garner-Pandy wrapping, lengths, exact moment arms (thesis §3.2.1)."""

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from hand_ocp import Hand
from hand_ocp.model import muscle_design, tables
from hand_ocp.names import DIGIT_NUMBER
from hand_ocp.musculotendon_paths import crossed_joints, similarity, tangent_points, wrap_length
from conftest import central_difference_bound, hinge_urdf, random_states


def _crossed_dofs(hand, path):
    return crossed_joints(hand.pinocchio_model, path)


def test_47_paths_named_as_table_3_2(hand):
    assert hand.path_names == list(muscle_design.TABLE_3_2_ORDER)
    assert len(hand.path_names) == 47
    assert len({p.muscle for p in hand.muscle_paths}) == 27


def test_default_file_is_current():
    assert muscle_design.DEFAULT_FILE.read_text() == muscle_design.default_file_text(), (
        "hand_ocp/data/muscles_default.toml is stale: run `make docs`"
    )


def _world_points(hand, data, path):
    out = []
    for pt in path.points:
        oMf = data.oMf[hand.pinocchio_model.getFrameId(pt.body)]
        out.append(oMf.rotation @ pt.position + oMf.translation)
    return out


def _planar_distance_to_axis(A, B):
    """Min distance from the origin of the planar segment A'B' (x-y components)."""
    a, b = A[:2], B[:2]
    d = b - a
    t = 0.0 if d @ d == 0 else np.clip(-(a @ d) / (d @ d), 0.0, 1.0)
    return float(np.linalg.norm(a + t * d))


def test_lengths_positive_and_no_path_enters_its_obstacles(hand):
    q, _, _ = random_states(hand, 500, seed=11)
    lengths = hand.musculotendon_length(q)
    assert lengths.shape == (500, 47) and lengths.min() > 0.005  # every path longer than 5 mm
    wrapping = np.asarray(hand.wrapping_fun().map(500)(q.T).full()).T
    names = hand.obstacle_names
    model = hand.pinocchio_model
    data = model.createData()
    worst = np.inf
    for k in range(500):
        pin.forwardKinematics(model, data, q[k])
        pin.updateFramePlacements(model, data)
        for path in hand.muscle_paths:
            X = _world_points(hand, data, path)
            for n, ob in path.obstacles.items():
                oMf = data.oMf[model.getFrameId(ob.body)]
                RO = ob.frame()
                to_O = lambda Y: RO.T @ (oMf.rotation.T @ (Y - oMf.translation) - ob.centre)  # noqa: E731
                for m in range(len(X) - 1):
                    if m == n and wrapping[k, names.index(f"{path.name}:{n}")]:
                        continue  # wrapped: tangent to the cylinder by construction
                    dist = _planar_distance_to_axis(to_O(X[m]), to_O(X[m + 1])) - abs(ob.radius)
                    worst = min(worst, dist)
                    assert dist >= -1e-9, f"{path.name} segment {m} enters the cylinder of segment {n} at posture {k} by {-dist * 1e3:.3f} mm"
    assert np.isfinite(worst)


def test_ad_moment_arms_match_central_differences(hand):
    q, _, _ = random_states(hand, 200, seed=12)
    h = 1e-6
    w = hand.wrapping_fun()
    used, worst = 0, 0.0
    for k in range(200):
        flags = np.asarray(w(q[k])).ravel()
        E = np.eye(hand.nq) * h
        near_onset = any(
            np.any(np.asarray(w(q[k] + s * E[j])).ravel() != flags) for j in range(hand.nq) for s in (1, -1)
        )
        if near_onset:
            continue
        used += 1
        d_h = hand.moment_arms_fd(q[k], delta=h, scheme="central")
        d_2h = hand.moment_arms_fd(q[k], delta=2 * h, scheme="central")
        bound = central_difference_bound(d_h, d_2h, hand.musculotendon_length(q[k]).max(), h)
        err = np.abs(hand.moment_arms(q[k]) - d_h)
        assert np.all(err <= bound), f"posture {k}: AD - FD {err.max():.2e} m beyond the step's bound"
        worst = max(worst, float((err / bound).max()))
    assert used >= 150, f"only {used} postures away from wrap onset"


def test_forward_differences_of_the_thesis_are_close_but_not_exact(hand):
    q, _, _ = random_states(hand, 1, seed=13)
    ad = hand.moment_arms(q[0])
    fd = hand.moment_arms_fd(q[0])  # Eq 3.15, delta = 1e-5 rad
    err = np.abs(ad - fd).max()
    assert 0 < err < 1e-5  # m: the O(delta l''/2) bias of forward differences, |l''| < 2 m/rad²


def test_compiled_moment_arms_equal_the_vm(hand):
    q, _, _ = random_states(hand, 3, seed=17)
    vm, c = hand.lengths_and_moment_arms_fun(), hand.lengths_and_moment_arms_fun(compiled=True)
    for k in range(3):
        l_vm, J_vm = (np.asarray(x) for x in vm(q[k]))
        l_c, J_c = (np.asarray(x) for x in c(q[k]))
        assert np.abs(l_c - l_vm).max() < 1e-15 and np.abs(J_c - J_vm).max() < 1e-14  # m


def test_velocity_is_minus_J_qdot(hand):
    q, v, _ = random_states(hand, 3, seed=14)
    for k in range(3):
        assert np.abs(hand.musculotendon_velocity(q[k], v[k]) + hand.moment_arms(q[k]) @ v[k]).max() < 1e-14


def test_moment_arm_derivative_matches_differences_of_J(hand):
    q, _, _ = random_states(hand, 1, seed=15)
    q = q[0]
    dJ = np.asarray(hand.moment_arm_derivative_fun()(q).full())
    assert dJ.shape == (47 * hand.nq, hand.nq)
    h = 1e-5
    j = hand.joint_names.index("index_pip_flex")
    e = np.zeros(hand.nq)
    e[j] = 1.0
    fd = {s: (hand.moment_arms(q + s * e) - hand.moment_arms(q - s * e)) / (2 * s) for s in (h, 2 * h)}
    bound = central_difference_bound(fd[h], fd[2 * h], np.abs(hand.moment_arms(q)).max(), h)
    assert np.all(np.abs(dJ[:, j].reshape(47, hand.nq) - fd[h]) <= bound)  # m/rad
    assert np.all(hand.moment_arm_derivative(q) == dJ.reshape(47, hand.nq, hand.nq))  # the numeric twin


def test_straight_segment_closed_form(tmp_path):
    # one hinge about z at the origin; A fixed on the base, B on the link: l = |R(q) B - A|
    urdf = hinge_urdf(tmp_path)
    muscles = tmp_path / "m.toml"
    muscles.write_text(
        'format = "hand_ocp.muscles"\nversion = 1\n[[paths]]\nname = "M"\nmuscle = "M"\nrole = "flexor"\n'
        'points = [ { body = "base", position = [-0.03, 0.01, 0.0] }, { body = "arm", position = [0.02, 0.01, 0.0] } ]\n'
    )
    hand = Hand.from_files(urdf, muscles)
    A, B = np.array([-0.03, 0.01]), np.array([0.02, 0.01])
    for theta in (-0.5, 0.0, 0.7, 1.5):
        c, s = math.cos(theta), math.sin(theta)
        Bq = np.array([c * B[0] - s * B[1], s * B[0] + c * B[1]])
        length = np.linalg.norm(Bq - A)
        # dl/dtheta = (Bq - A) . (dBq/dtheta) / l, with dBq/dtheta = (-Bq_y, Bq_x)
        moment_arm = -((Bq - A) @ np.array([-Bq[1], Bq[0]])) / length
        assert hand.musculotendon_length([theta])[0] == pytest.approx(length, abs=1e-15)
        assert hand.moment_arms([theta])[0, 0] == pytest.approx(moment_arm, abs=1e-15)


def test_cylinder_wrap_closed_form():
    r, a, dz = 0.01, 0.03, 0.02
    P, S = np.array([-a, 0.0, 0.0]), np.array([a, 0.0, dz])  # the line P'S' passes through the axis
    phi = math.pi - 2 * math.acos(r / a)
    planar = 2 * math.sqrt(a**2 - r**2) + r * phi
    for radius in (r, -r):  # both senses: the same length by symmetry
        length, wrapping = (float(x) for x in ca.evalf(ca.vertcat(*wrap_length(ca.DM(P), ca.DM(S), radius))).full().ravel())
        assert wrapping == 1.0
        assert length == pytest.approx(math.hypot(planar, dz), abs=1e-15)
    # tangent points agree with Eqs 3.4-3.5 as printed (r > 0)
    P2, S2 = np.array([-0.03, 0.005, 0.0]), np.array([0.03, 0.005, 0.01])
    Q, T, wraps = tangent_points(P2, S2, r)
    d_P, d_S = P2[0] ** 2 + P2[1] ** 2, S2[0] ** 2 + S2[1] ** 2
    sq_P, sq_S = math.sqrt(d_P - r**2), math.sqrt(d_S - r**2)
    assert wraps
    assert Q[:2] == pytest.approx([(P2[0] * r**2 + P2[1] * r * sq_P) / d_P, (P2[1] * r**2 - P2[0] * r * sq_P) / d_P], abs=1e-15)
    assert T[:2] == pytest.approx([(S2[0] * r**2 - S2[1] * r * sq_S) / d_S, (S2[1] * r**2 + S2[0] * r * sq_S) / d_S], abs=1e-15)
    assert np.hypot(*Q[:2]) == pytest.approx(r) and np.hypot(*T[:2]) == pytest.approx(r)
    # a bounding point inside the cylinder: guarded, straight length, no NaN, flagged -1
    inside = (float(x) for x in ca.evalf(ca.vertcat(*wrap_length(ca.DM([0.005, 0.0, 0.0]), ca.DM([a, 0.0, 0.0]), r))).full().ravel())
    length, wrapping = inside
    assert wrapping == -1.0 and length == pytest.approx(a - 0.005)
    # no wrap when the straight line clears the cylinder
    far = (float(x) for x in ca.evalf(ca.vertcat(*wrap_length(ca.DM([-a, 2 * r, 0]), ca.DM([a, 2 * r, 0]), r))).full().ravel())
    length, wrapping = far
    assert wrapping == 0.0 and length == pytest.approx(2 * a)


def test_length_is_continuous_and_c1_at_wrap_onset(hand):
    i = hand.path_names.index("EDC2")
    j = hand.joint_names.index("index_mcp_flex")
    k = [n for n in hand.obstacle_names if n.startswith("EDC2:")][0]  # the MCP cylinder
    k = hand.obstacle_names.index(k)
    w = hand.wrapping_fun()
    f = hand.musculotendon_length_fun()
    J = hand.moment_arms_fun()

    def q_at(theta):
        q = np.zeros(hand.nq)
        q[j] = theta
        return q

    lo, hi = -0.17, 1.5
    assert float(w(q_at(lo))[k]) == 0 and float(w(q_at(hi))[k]) == 1
    for _ in range(60):  # bisection on the wrapping flag
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if float(w(q_at(mid))[k]) == 0 else (lo, mid)
    onset, eps = hi, 1e-7
    l_minus, l_plus = float(f(q_at(onset - eps))[i]), float(f(q_at(onset + eps))[i])
    d_minus, d_plus = float(J(q_at(onset - eps))[i, j]), float(J(q_at(onset + eps))[i, j])
    assert abs(l_plus - l_minus) < 2e-9  # m over 2e-7 rad: continuous (slope ~1e-2 m/rad)
    assert abs(d_plus - d_minus) < 1e-7  # m: moment arm continuous, i.e. l is C1 at onset
    assert 0.05 < onset < 1.5


@pytest.mark.parametrize("posture", ["neutral", "mid-range"])
def test_flexors_positive_extensors_negative(hand, posture):
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    q = np.zeros(hand.nq) if posture == "neutral" else (lo + hi) / 2
    J = hand.moment_arms(q)
    checked = set()
    for i, path in enumerate(hand.muscle_paths):
        if path.role == "intrinsic":
            continue
        for dof in _crossed_dofs(hand, path):
            if dof.endswith("_flex"):
                value = J[i, hand.joint_names.index(dof)]
                assert (value > 0) if path.role == "flexor" else (value < 0), f"{path.name} about {dof}: {value * 1e3:.2f} mm"
                checked.add(dof.split("_")[0])
    assert checked == {"thumb", "index", "middle", "ring", "little"}


def test_signs_hold_over_each_range_of_motion(hand):
    # each F/E DoF swept over its range with the others at 0; interossei and lumbricals flex the MCP
    model = hand.pinocchio_model
    for i, path in enumerate(hand.muscle_paths):
        for dof in _crossed_dofs(hand, path):
            j = hand.joint_names.index(dof)
            intrinsic_mcp = path.name[:2] in ("LU", "DI", "PI") and dof.endswith("mcp_flex")
            if not dof.endswith("_flex") or (path.role == "intrinsic" and not intrinsic_mcp):
                continue
            q = np.zeros((40, hand.nq))
            q[:, j] = np.linspace(model.lowerPositionLimit[j], model.upperPositionLimit[j], 40)
            J = hand.moment_arms(q)[:, i, j]
            if path.role == "extensor":
                assert J.max() < 0, f"{path.name} about {dof}: {J.max() * 1e3:+.2f} mm"
            else:
                assert J.min() > 0, f"{path.name} about {dof}: {J.min() * 1e3:+.2f} mm"


# Ketchum 1978 as reprinted in Table 45.3 of "Fundamentals and Assessment Tools for Occupational Ergonomics",
# kept verbatim (with its source header) so the transcription in tables.py is checked on every clone
KETCHUM_CSV = Path(__file__).resolve().parent / "data" / "ketchum1978_flexor_moment_arms.csv"


def test_ketchum_table_is_transcribed_as_published():
    rows = [line.split(",") for line in KETCHUM_CSV.read_text().splitlines() if line and not line.startswith("#")]
    header, data = rows[0], {r[0]: r for r in rows[1:]}
    columns = ("MA_DIP_FDP_cm", "MA_PIP_FDP_cm", "MA_PIP_FDS_cm", "MA_MCP_FDP_cm", "MA_MCP_FDS_cm")
    for digit, printed in tables.KETCHUM_1978_PRINTED.items():
        assert printed == tuple(float(data[digit][header.index(c)]) for c in columns), digit


def test_flexor_moment_arms_near_neutral_match_ketchum_1978(hand):
    J = hand.moment_arms(np.zeros(hand.nq))
    for (muscle, digit, joint), ref in tables.KETCHUM_1978.items():
        name = f"{muscle}{DIGIT_NUMBER[digit]}"
        value = J[hand.path_names.index(name), hand.joint_names.index(f"{digit}_{joint}_flex")]
        assert value == pytest.approx(ref, rel=0.30), f"{name} at {joint}: {value * 1e3:.1f} mm vs {ref * 1e3:.1f} mm"


def test_left_hand_paths_mirror_the_right():
    right, left = Hand.default(), Hand.default(side="left")
    q, _, _ = random_states(right, 20, seed=16)
    assert np.abs(left.musculotendon_length(q) - right.musculotendon_length(q)).max() < 1e-12  # m


def test_upper_limb_extrinsics_cross_the_wrist(upper_limb):
    assert upper_limb.path_names == list(muscle_design.TABLE_3_2_ORDER)
    J = upper_limb.moment_arms(np.zeros(upper_limb.nq))
    w = upper_limb.joint_names.index("wrist_flex")
    for name in ("FDS3", "FDP3", "FPL"):
        assert J[upper_limb.path_names.index(name), w] > 0.005, name  # wrist flexors, m
    for name in ("EDC3", "EIP", "EPL"):
        assert J[upper_limb.path_names.index(name), w] < -0.005, name  # wrist extensors, m
    # the hand part of an extrinsic path is the same as in the 26-DoF hand
    hand = Hand.default()
    i = hand.path_names.index("FDP2")
    assert np.allclose(J[i, 7:], hand.moment_arms(np.zeros(26))[i], atol=1e-12)


def test_scaled_hand_has_scaled_paths():
    big, small = Hand.from_hand_length(0.21), Hand.from_hand_length(0.16)
    lb, ls = big.musculotendon_length(np.zeros(26)), small.musculotendon_length(np.zeros(26))
    assert np.all(lb > ls)
    ratio = lb / ls
    assert ratio.min() > 1.1 and ratio.max() < 1.45  # ~ 0.21 / 0.16 = 1.31


def test_similarity_coefficient():
    x = np.linspace(0, 1, 50)
    assert similarity(x, 2 * x + 1) == pytest.approx(1.0)
    assert similarity(np.full(10, 3.0), np.full(10, 5.0)) == pytest.approx(1.0)  # two constant curves
    s = similarity(x, 1 - x)  # anti-correlated, high variance: s = 1 - 2 c12 with c12 = 0.37
    assert -1 <= s < 0.3
