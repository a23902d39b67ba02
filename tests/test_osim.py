"""OpenSim models in: ``hand_ocp.osim`` and ``Hand.from_osim`` against OpenSim 4.6's own numbers.

The reference (``tests/data/osim/arm26_reference.json``) was made with OpenSim's Python API in
another process: lengths, ``computeMomentArm``, ``-dl/dq`` by central differences (h = 1e-6
rad) and inverse dynamics of ``arm26.osim``. Nothing here fits anything to it.
"""

import json
import math
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from hand_ocp import Hand, opensim_sphere, opensim_wrapping, osim
from hand_ocp.data import osim_model
from hand_ocp.osim import OsimError

DATA = Path(__file__).parent / "data" / "osim" / "arm26_reference.json"
ARM26 = osim_model("arm26")
#: Paths over a cylinder or over no obstacle (OpenSim's rules are reproduced exactly there).
EXACT = ("TRIlat", "TRImed", "BICshort", "BRA")
#: m: lengths are sums of a few terms of ~0.1 m; 1e-9 m leaves six orders above round-off.
LENGTH_TOL = 1e-9


@pytest.fixture(scope="module")
def ref():
    return json.loads(DATA.read_text())


@pytest.fixture(scope="module")
def arm():
    return Hand.from_osim(ARM26)


def torus_model(tmp_path):
    """arm26 with its elbow cylinder TRI turned into a WrapTorus, which hand_ocp refuses."""
    text = ARM26.read_text()
    at = text.index('<WrapCylinder name="TRI">')
    end = text.index("</WrapCylinder>", at)
    path = tmp_path / "torus.osim"
    path.write_text(text[:at] + '<WrapTorus name="TRI">' + text[at + len('<WrapCylinder name="TRI">') : end] + "</WrapTorus>" + text[end + len("</WrapCylinder>") :])
    return path


@pytest.fixture(scope="module")
def evaluated(arm, ref):
    q = np.array(ref["postures"]["q_rad"])
    return q, arm.musculotendon_length(q), arm.moment_arms(q)


def engaged(ref, muscle, obstacle):
    names = [m["name"] for m in ref["muscles"]]
    return np.array([obstacle in e[names.index(muscle)] for e in ref["postures"]["wraps_engaged"]])


def test_coordinates_bodies_and_gravity_come_from_the_file(arm, ref):
    assert arm.joint_names == [c["name"] for c in ref["coordinates"]]
    lo, hi = arm.pinocchio_model.lowerPositionLimit, arm.pinocchio_model.upperPositionLimit
    np.testing.assert_allclose(np.column_stack([lo, hi]), [c["range"] for c in ref["coordinates"]], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(arm.gravity_vector, ref["gravity_m_s2"])  # wall 3: gravity in the file
    np.testing.assert_array_equal(arm.passive_torque(np.ones(2), np.ones(2)), 0.0)  # wall 4: never by name
    assert arm.path_names == [m["name"] for m in ref["muscles"]]
    assert all(p.role is None for p in arm.muscle_paths)  # wall 5: role optional


def test_inverse_dynamics_equals_opensim(arm, ref):
    ID = ref["inverse_dynamics"]
    tau = arm.inverse_dynamics(np.array(ID["q_rad"]), np.array(ID["u_rad_s"]), np.array(ID["udot_rad_s2"]))
    expected = np.array(ID["tau"])
    # 1e-6 relative to the largest torque (10 N m): the acceptance bound of the issue
    assert np.abs(tau - expected).max() <= 1e-6 * np.abs(expected).max()
    with_other_gravity = Hand.from_osim(ARM26, gravity=(0, 0, 0))
    assert np.abs(with_other_gravity.inverse_dynamics(np.zeros(2), np.zeros(2), np.zeros(2))).max() == 0.0


def test_lengths_equal_opensim_over_cylinders_and_no_obstacle(ref, evaluated):
    _, l, _ = evaluated
    L = np.array(ref["postures"]["lengths_m"])
    names = [m["name"] for m in ref["muscles"]]
    for name in EXACT:
        i = names.index(name)
        assert np.abs(l[:, i] - L[:, i]).max() <= LENGTH_TOL, name
    # the cylinder is engaged at many postures and clear at many: both branches are checked
    tri = engaged(ref, "TRIlat", "TRI")
    assert 50 < tri.sum() < len(tri) - 50


def test_moment_arms_over_several_wrap_objects_and_ellipsoids_against_opensims_differences(ref, evaluated):
    """Where TRIlong wraps over its cylinders only (OpenSim's rounds, its restarts and cached
    tangent points included) the AD moment arms are OpenSim's -dl/dq to rounding. Over an
    ellipsoid hand_ocp takes OpenSim's own iterations pass for pass (its tangent search, its
    closest points' Newton steps and where they stop; hand_ocp.opensim_ellipsoid), so its
    -dl/dq is the derivative of OpenSim's length: within the issue's 1e-6 m at every posture."""
    _, _, J = evaluated
    P = ref["postures"]
    FD, step = np.array(P["fd_minus_dl_dq_m"]), np.array(P["fd_step_check_m"])
    names = [m["name"] for m in ref["muscles"]]
    i = names.index("TRIlong")
    hh = engaged(ref, "TRIlong", "TRIlonghh")
    cylinders = np.array([len(e[i]) > 0 for e in P["wraps_engaged"]]) & ~hh
    assert cylinders.sum() > 100
    err = np.abs(J[:, i, :] - FD[:, i, :]).max(axis=1)
    assert np.all(err[~hh] <= 1e-9 + step[~hh, i])
    for name, obstacle in (("TRIlong", "TRIlonghh"), ("BIClong", "BIClonghh")):
        k = names.index(name)
        on = engaged(ref, name, obstacle)
        err = np.abs(J[on, k, :] - FD[on, k, :]).max(axis=1)
        # measured: TRIlong median 1.3e-10, 95 % 8.7e-10, max 8.9e-9 m; BIClong 4.1e-11, 1.2e-10, 2.0e-10 m
        assert np.median(err) <= 1e-9 and np.quantile(err, 0.95) <= 1e-8 and err.max() <= 1e-6, name


def test_moment_arms_are_minus_dl_dq_of_opensims_lengths(ref, evaluated):
    _, _, J = evaluated
    P = ref["postures"]
    FD, MA, step = np.array(P["fd_minus_dl_dq_m"]), np.array(P["moment_arms_m"]), np.array(P["fd_step_check_m"])
    names = [m["name"] for m in ref["muscles"]]
    for name in EXACT:
        i = names.index(name)
        # central differences with h = 1e-6 rad: rounding eps * 0.3 m / 1e-6 ~ 6e-11 m; the
        # JSON's |FD(h) - FD(10 h)| bounds the truncation and any kink the step straddles
        tol = 1e-9 + step[:, i][:, None]
        assert np.all(np.abs(J[:, i, :] - FD[:, i, :]) <= tol), name
    # the bound, on every muscle at every posture (measured 8.9e-9 m, TRIlong)
    assert np.abs(J - FD).max() <= 1e-6
    # OpenSim's own computeMomentArm is not -dl/dq where TRIlat wraps: AD is, and is closer
    i = names.index("TRIlat")
    tri = engaged(ref, "TRIlat", "TRI")
    assert np.abs(MA[tri, i] - FD[tri, i]).max() > 1e-5 > 1e3 * np.abs(J[tri, i] - FD[tri, i]).max()


#: m: hand_ocp follows OpenSim's ellipsoid iterations pass for pass (its tangent search to a
#: squared residual of 1e-8 in its scaled units, its closest points' Newton steps to
#: |f| < 1e-9): measured at most 3.4e-15 m. The bound leaves room for a stopping test that
#: rounding decides the other way on another machine (a closest point's last step, ~1e-10 m).
ELLIPSOID_TOL = 5e-8


def test_the_ellipsoid_path_equals_opensims(ref, evaluated):
    _, l, _ = evaluated
    i = [m["name"] for m in ref["muscles"]].index("BIClong")
    on = engaged(ref, "BIClong", "BIClonghh")
    L = np.array(ref["postures"]["lengths_m"])[:, i]
    assert on.sum() > 100 and (~on).sum() > 20
    assert np.abs(l[~on, i] - L[~on]).max() <= LENGTH_TOL  # straight where OpenSim does not wrap
    assert np.abs(l[on, i] - L[on]).max() <= ELLIPSOID_TOL  # the bound is 1e-4 m


def test_three_wrap_objects_on_one_path_equal_opensims_rounds(ref, evaluated):
    """TRIlong wraps over TRI (cylinder), TRIlonghh (ellipsoid) and TRIlongglen (constrained
    cylinder): OpenSim's rounds, its multi-wrap cylinder refinement and its cached tangent-point
    locations (hand_ocp.opensim_multiwrap)."""
    _, l, _ = evaluated
    names = [m["name"] for m in ref["muscles"]]
    i = names.index("TRIlong")
    E = ref["postures"]["wraps_engaged"]
    counts = np.array([len(e[i]) for e in E])
    assert (counts == 3).sum() > 30 and (counts == 2).sum() > 60 and (counts == 0).sum() > 30  # all cases occur
    L = np.array(ref["postures"]["lengths_m"])[:, i]
    assert np.abs(l[counts == 0, i] - L[counts == 0]).max() <= LENGTH_TOL
    assert np.abs(l[:, i] - L).max() <= ELLIPSOID_TOL  # the path includes an ellipsoid


def test_a_sphere_gives_the_great_circle_path():
    R = 0.02
    P, S = np.array([-0.05, 0.004, 0.001]), np.array([0.045, 0.006, -0.002])
    wraps, length = opensim_sphere.sphere_segment(ca.DM(P), ca.DM(S), R)[:2]
    rp, rs = np.linalg.norm(P), np.linalg.norm(S)
    angle = math.acos(P @ S / (rp * rs)) - math.acos(R / rp) - math.acos(R / rs)
    expected = math.sqrt(rp**2 - R**2) + math.sqrt(rs**2 - R**2) + R * angle
    assert float(wraps) == 1  # OpenSim's unconstrained sphere says "wrapped", not "mandatoryWrap"
    assert abs(float(length) - expected) <= 1e-12


def test_a_constrained_quadrant_sends_the_path_round_the_other_side():
    """The line passes +y of a sphere's centre: unconstrained, the path takes the short way (+y);
    with quadrant -y, the flip sends it round the -y side: the long great-circle way."""
    R = 0.02
    P, S = np.array([-0.05, 0.006, 0.0]), np.array([0.05, 0.004, 0.0])
    rp, rs = np.linalg.norm(P), np.linalg.norm(S)
    between, tangents = math.acos(P @ S / (rp * rs)), math.acos(R / rp) + math.acos(R / rs)
    straight = math.sqrt(rp**2 - R**2) + math.sqrt(rs**2 - R**2)
    short = float(opensim_sphere.sphere_segment(ca.DM(P), ca.DM(S), R)[1])
    long_ = float(opensim_sphere.sphere_segment(ca.DM(P), ca.DM(S), R, quadrant=(1, -1))[1])
    assert abs(short - (straight + R * (between - tangents))) <= 1e-12
    assert abs(long_ - (straight + R * (2 * math.pi - between - tangents))) <= 1e-9


def test_an_ellipsoid_wrap_in_a_principal_plane_is_opensims_polyline_by_construction():
    """P and S in the z = 0 principal plane: by symmetry OpenSim's plane is z = 0, its tangent
    points approach the ellipse's (the polar line of each end meets the ellipse there) and its
    surface path is the chords between rays from the centre at N = floor(|r1 - r2| / 1 mm)
    equal angles. The tangent points are OpenSim's search's, which stops at a squared residual
    of 1e-8 in units of sum(a) / 3: each residual within 1e-4 of those units (2.2e-6 m)."""
    from hand_ocp.opensim_ellipsoid import ellipsoid_segment_fun

    a, b, c = 0.03, 0.015, 0.02
    P, S = np.array([-0.05, 0.002, 0.0]), np.array([0.06, 0.004, 0.0])
    code, length, r1, r2 = (np.array(x).ravel() for x in ellipsoid_segment_fun((a, b, c))(P, S)[:4])

    def tangent(X):  # the polar line X.x/a^2 + X.y/b^2 = 1 meets the ellipse twice: the +y one
        u, v = X[0] / a**2, X[1] / b**2
        # points (a cos t, b sin t) with u a cos t + v b sin t = 1
        rho, base = math.hypot(u * a, v * b), math.atan2(v * b, u * a)
        ts = [base + math.acos(1 / rho), base - math.acos(1 / rho)]
        t = max(ts, key=lambda t: math.sin(t))
        return np.array([a * math.cos(t), b * math.sin(t), 0.0])

    unit = (a + b + c) / 3  # m per scaled unit
    for X, r, T in ((P, r1, tangent(P)), (S, r2, tangent(S))):
        y, x = r / unit, X / unit
        n = 2 * y / (np.array([a, b, c]) / unit) ** 2
        residuals = [y[2], np.sum((r / [a, b, c]) ** 2) - 1, n @ (x - y)]  # in the plane, on the surface, tangent through X
        assert np.sum(np.square(residuals)) <= 2e-8  # (e3 - e2)^2 <= 2 (e2^2 + e3^2)
        assert 1e-9 < np.linalg.norm(r - T) <= 1e-4 * unit  # OpenSim's stopping point (6.4e-8 m here), not the exact one
    n = int(np.linalg.norm(r1 - r2) // 0.001)
    ang1, ang2 = math.atan2(r1[1], r1[0]), math.atan2(r2[1], r2[0])
    phis = ang1 + (ang2 - ang1) * np.arange(n + 1) / n
    rays = 1 / np.sqrt(np.cos(phis) ** 2 / a**2 + np.sin(phis) ** 2 / b**2)
    pts = np.column_stack([rays * np.cos(phis), rays * np.sin(phis)])
    pts[0], pts[-1] = r1[:2], r2[:2]
    expected = np.linalg.norm(P - r1) + np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() + np.linalg.norm(S - r2)
    assert int(code[0]) == 2 and n > 20
    assert abs(float(length[0]) - expected) <= 1e-14  # the same sums in another order


def test_a_planar_cylinder_wrap_is_tangents_plus_arc():
    r = 0.01
    P, S = np.array([-0.04, 0.005, 0.002]), np.array([0.03, 0.006, 0.002])
    wraps, length, Q, T = opensim_wrapping.cylinder_segment(ca.DM(P), ca.DM(S), r, 0.05)
    rp, rs = np.linalg.norm(P[:2]), np.linalg.norm(S[:2])
    between = math.acos(P[:2] @ S[:2] / (rp * rs))
    expected = math.sqrt(rp**2 - r**2) + math.sqrt(rs**2 - r**2) + r * (between - math.acos(r / rp) - math.acos(r / rs))
    assert float(wraps) == 2 and abs(float(length) - expected) <= 1e-12
    assert abs(float(Q[2]) - 0.002) <= 1e-15 and abs(float(T[2]) - 0.002) <= 1e-15
    clear = opensim_wrapping.cylinder_segment(ca.DM(P + [0, 0.03, 0]), ca.DM(S + [0, 0.03, 0]), r, 0.05)[0]
    assert float(clear) == 0  # an unconstrained cylinder wraps only a segment that would cut it
    # the line cuts the cylinder, the segment stops short of it (either direction): no wrap
    A, B = np.array([-0.04, 0.005, 0.0]), np.array([-0.015, 0.005, 0.0])
    for X, Y in ((A, B), (B, A)):
        assert float(opensim_wrapping.cylinder_segment(ca.DM(X), ca.DM(Y), r, 0.05)[0]) == 0


def test_imported_muscles_keep_the_files_parameters(arm, ref):
    hp = arm.hill_parameters
    for k, m in enumerate(ref["muscles"]):
        assert hp.max_isometric_force[k] == m["max_isometric_force"]  # wall 6
        assert hp.tendon_slack_length[k] == m["tendon_slack_length"]  # wall 8: slack as data
        assert hp.optimal_fiber_length[k] == m["optimal_fiber_length"]
        assert arm.muscle_paths[k].hill["pennation_angle"] == m["pennation_angle_at_optimal"]
    report = {(kind, name): status for kind, name, status, _ in arm.import_report}
    assert report[("Thelen2003Muscle", "TRIlong")] == "approximated"
    assert report[("PathWrap", "TRIlong/TRIlongglen")] == "mapped"
    assert report[("PathWrapSet", "TRIlong")] == "mapped"  # three wrap objects: OpenSim's rounds
    assert report[("PathWrap", "BIClong/BIClonghh")] == "mapped"
    assert report[("PathWrap", "BRA/TRI")] == "mapped"
    assert arm.with_gravity((0, 0, -9.81)).import_report == arm.import_report


def test_the_arm_holds_a_posture_against_gravity_with_its_muscles(arm):
    q = np.array([0.3, math.pi / 2])
    t = np.linspace(0, 0.1, 6)
    res = arm.estimate_activations(t, np.tile(q, (6, 1)), np.zeros((6, 2)), np.zeros((6, 2)))
    assert res.success.all()
    tau = arm.joint_torque(q, np.zeros(2), np.zeros(2))
    F = arm.muscle_force(res.u[0], q, np.zeros(2))
    # the torque balance J^T F = tau without reserves, to IPOPT's tolerance on N m
    assert np.abs(arm.moment_arms(q).T @ F - tau).max() <= 1e-6
    # arm26 has no deltoid: only BIClong flexes the shoulder, so the triceps must balance it at
    # the elbow (u about 0.7-0.8 at this posture); still without reserves
    assert np.abs(res.reserve).max() <= 1e-6 and 0 < res.u.max() <= 0.95


def _edited(tmp_path, old, new):
    """arm26 with ``old`` replaced by ``new``; an element renamed (``<A name=...>`` to ``<B ...``)
    gets its closing tag renamed too."""
    text = ARM26.read_text()
    assert old in text
    at = text.index(old)
    head, tail = text[:at], text[at + len(old) :]
    old_tag, new_tag = old[1:].split()[0], new[1:].split()[0]
    if old_tag != new_tag and old_tag.isalpha():
        tail = tail.replace(f"</{old_tag}>", f"</{new_tag}>", 1)
    path = tmp_path / "edited.osim"
    path.write_text(head + new + tail)
    return path


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("<WeldJoint name=\"offset\">", "<BallJoint name=\"offset\">", "BallJoint offset: BallJoint not supported yet"),
        ("<LinearFunction name=\"function\">", "<NaturalCubicSpline name=\"function\">", "r_shoulder rotation1: function NaturalCubicSpline not supported yet"),
        ("<PathPoint name=\"TRIlat-P2\">", "<MovingPathPoint name=\"TRIlat-P2\">", "TRIlat MovingPathPoint TRIlat-P2: its location must move with exactly one coordinate"),
        ("<PathPoint name=\"TRIlat-P2\">", "<ConditionalPathPoint name=\"TRIlat-P2\">", "TRIlat ConditionalPathPoint TRIlat-P2: its coordinate '' is not a coordinate"),
        ("<quadrant>all</quadrant>", "<quadrant>q</quadrant>", "WrapCylinder TRI: quadrant 'q'"),
        ("<radius>0.016</radius>", "<radius>-0.016</radius>", "WrapCylinder TRI: radius and length must be > 0"),
        ("<tendon_slack_length>0.098000000000000004</tendon_slack_length>", "<tendon_slack_length>nan</tendon_slack_length>", "TRIlat: <tendon_slack_length> needs 1 finite"),
        ("<ConstraintSet name=\"constraintset\">", "<ConstraintSet name=\"constraintset\"><objects><CoordinateCouplerConstraint name=\"c\"/></objects>", "CoordinateCouplerConstraint c: one independent coordinate, a dependent one"),
        ("<ConstraintSet name=\"constraintset\">", "<ConstraintSet name=\"constraintset\"><objects><PointConstraint name=\"p\"/></objects>", "PointConstraint p: constraints other than CoordinateCouplerConstraint are not supported yet"),
        ("<Marker name=\"r_acromion\">", "<Marker name=\"r_radius_styloid\">", "Marker r_radius_styloid: two markers have this name"),
        ("<socket_parent_frame>/bodyset/base</socket_parent_frame>\n\t\t\t\t\t<!--The fixed location", "<socket_parent_frame>/bodyset/base/offset</socket_parent_frame>\n\t\t\t\t\t<!--The fixed location", "Marker r_acromion: it is on 'offset'"),
    ],
)
def test_what_cannot_be_imported_is_refused_by_name(tmp_path, old, new, message):
    path = _edited(tmp_path, old, new)
    with pytest.raises(OsimError, match=message.replace("(", r"\(")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            osim.read(path, unsupported_wraps="drop")



@pytest.fixture(scope="module")
def ik_ref():
    return json.loads((SINGLE / "arm26_ik_reference.json").read_text())


def test_the_marker_set_is_imported_where_opensim_places_its_markers(arm, ik_ref):
    """arm26's MarkerSet (one marker on the base, one on each arm segment) at 100 postures of a
    shoulder-elbow motion, against OpenSim 4.6's ``Marker.getLocationInGround``
    (``tests/data/osim/make_ik_reference.py``)."""
    assert [(m.name, m.body) for m in arm.marker_set] == [("r_acromion", "base"), ("r_humerus_epicondyle", "r_humerus"), ("r_radius_styloid", "r_ulna_radius_hand")]
    assert [m.name for m in arm.marker_set] == ik_ref["markers"]
    X = arm.marker_positions(np.array(ik_ref["q_true_rad"]))
    assert np.abs(X - np.array(ik_ref["markers_true_m"])).max() <= 1e-12  # m: rounding of 0.3 m chains
    rows = [r for r in arm.import_report if r[0] == "Marker"]
    assert [r[1] for r in rows] == ik_ref["markers"] and all(r[2] == "mapped" for r in rows)


def test_marker_ik_in_the_ground_frame_equals_opensims_inverse_kinematics(arm, ik_ref):
    """The markers with a seeded 2 mm error, written as a TRC by OpenSim's TRCFileAdapter and
    solved by its InverseKinematicsTool (weights 1, accuracy 1e-10): both minimise the same
    sum of squared marker errors, so they must find the same angles. 1e-7 rad moves a marker
    0.3 m from its joint by 30 nm (measured: frame mode 3.3e-9 rad, trajectory mode with its
    default smoothness 1e-10, 3.7e-8 rad)."""
    from hand_ocp import io
    from hand_ocp.kinematics import MarkerData

    names, X, rate, start = io.read_markers(SINGLE / "arm26_ik_markers.trc")
    assert names == ik_ref["markers"] and rate == ik_ref["rate_hz"] and X.shape == (100, 3, 3)
    q_ik, q_true = np.array(ik_ref["q_opensim_ik_rad"]), np.array(ik_ref["q_true_rad"])
    assert np.abs(q_ik - q_true).max() > 1e-2  # the noise moved OpenSim's answer: the comparison is not the trivial one
    for mode in ("frame", "trajectory"):
        res = arm.markers_to_angles(MarkerData(names, X, rate, start), mode=mode)
        assert np.abs(res.q - q_ik).max() <= 1e-7, mode
    cost = lambda q: ((arm.marker_positions(q) - X) ** 2).sum(axis=(1, 2))  # noqa: E731  m^2
    res = arm.markers_to_angles(MarkerData(names, X, rate, start), mode="frame")
    assert np.all(cost(res.q) <= cost(q_ik) + 1e-15)  # no worse than OpenSim's optimum anywhere
    assert np.array_equal(res.base_pose, np.tile(np.eye(4), (100, 1, 1)))  # the model's ground is the laboratory frame
    with pytest.raises(ValueError, match="no BH cluster: use method='optimal'"):
        arm.markers_to_angles(MarkerData(names, X, rate, start), method="thesis")
    with pytest.raises(ValueError, match="estimate_base=True"):
        arm.markers_to_angles(MarkerData(names, X, rate, start), estimate_base=True)


def test_the_kinematics_command_takes_an_osim_model_and_its_markers(tmp_path, ik_ref):
    from hand_ocp import io
    from hand_ocp.cli import main

    out = tmp_path / "ik"
    assert main(["kinematics", "--osim", str(ARM26), "--markers", str(SINGLE / "arm26_ik_markers.trc"), "--mode", "frame", "--out", str(out)]) == 0
    _, q, missing = io.read_motion(out.with_suffix(".mot"), ik_ref["coordinates"])
    assert not missing
    # the .mot holds degrees with 8 decimals (5e-9 deg, 1e-10 rad), beside the solvers' 3.3e-9 rad
    assert np.abs(q - np.array(ik_ref["q_opensim_ik_rad"])).max() <= 1e-7
    assert main(["kinematics", "--osim", str(ARM26), "--markers", str(SINGLE / "arm26_ik_markers.trc"), "--method", "thesis", "--out", str(tmp_path / "t")]) == 2


def test_the_view_draws_an_imported_models_markers_against_the_measured_ones(tmp_path, arm):
    """``hand-ocp view --osim --markers`` fits the file by marker IK in the model's ground and
    draws the model's MarkerSet (where the fit puts it) beside the measured markers."""
    from hand_ocp import io
    from hand_ocp.cli import main
    from hand_ocp.kinematics import MarkerData
    from hand_ocp.viewer import files, scene

    trc = SINGLE / "arm26_ik_markers.trc"
    assert main(["view", "--osim", str(ARM26), "--markers", str(trc), "--html", str(tmp_path / "view.html")]) == 0
    names, X, rate, start = io.read_markers(trc)
    kin = arm.markers_to_angles(MarkerData(names, X, rate, start), mode="trajectory")
    built = files.scene(arm, kinematics=(kin, names, X))
    assert built["markers"]["names"] == [m.name for m in arm.marker_set] and len(arm.marker_set) == 3
    half = 0.5 * built["scale"] + 1e-12  # the int16 quantisation of positions, m
    assert np.abs(scene.unpack(built["markers"]["model"]) - arm.marker_positions(kin.q)).max() <= half
    measured = np.stack([X[:, names.index(m.name)] for m in arm.marker_set], axis=1)  # ground is the base frame
    assert np.abs(scene.unpack(built["markers"]["experimental"]) - measured).max() <= half


def test_an_unsupported_wrap_is_an_error_unless_dropped_and_bad_files_are_one_line_errors(tmp_path):
    torus = torus_model(tmp_path)
    with pytest.raises(OsimError, match="TRIlong: wrap object TRI: WrapTorus not supported yet"):
        Hand.from_osim(torus)
    with pytest.warns(UserWarning, match="wrap objects left out"):
        dropped = Hand.from_osim(torus, unsupported_wraps="drop")
    assert [len(p.wraps) for p in dropped.muscle_paths] == [2, 0, 0, 1, 0, 0]  # TRI gone from TRIlong, TRIlat, TRImed, BRA
    with pytest.raises(OsimError, match="cannot read"):
        osim.read(tmp_path / "missing.osim")
    (tmp_path / "bad.osim").write_text("<OpenSimDocument><Model>")
    with pytest.raises(OsimError, match="not well-formed XML"):
        osim.read(tmp_path / "bad.osim")
    (tmp_path / "urdf.osim").write_text("<robot name='r'/>")
    with pytest.raises(OsimError, match="not an OpenSim model"):
        osim.read(tmp_path / "urdf.osim")
    with pytest.raises(ValueError, match="unsupported_wraps"):
        osim.read(ARM26, unsupported_wraps="ignore")


def _reexpressed(tmp_path, body, R, p):
    """arm26 with ``body``'s frame moved to B' (B' = B G, G = (R, p)): everything fixed in the
    body re-expressed in B', which changes nothing physical (an independent invariance)."""
    import xml.etree.ElementTree as ET

    from scipy.spatial.transform import Rotation

    def vec(el, tag, value):
        el.find(tag).text = " ".join(repr(float(x)) for x in value)

    def num(el, tag):
        return np.array([float(x) for x in el.find(tag).text.split()])

    tree = ET.parse(ARM26)
    model = tree.getroot().find("Model")
    b = next(x for x in model.find("BodySet/objects") if x.get("name") == body)
    vec(b, "mass_center", R.T @ (num(b, "mass_center") - p))
    Ixx, Iyy, Izz, Ixy, Ixz, Iyz = num(b, "inertia")
    I = R.T @ np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]]) @ R
    vec(b, "inertia", [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    for w in b.find("WrapObjectSet/objects"):
        Rw = Rotation.from_euler("XYZ", num(w, "xyz_body_rotation")).as_matrix()
        vec(w, "xyz_body_rotation", Rotation.from_matrix(R.T @ Rw).as_euler("XYZ"))
        vec(w, "translation", R.T @ (num(w, "translation") - p))
    for f in model.iter("PhysicalOffsetFrame"):
        if f.find("socket_parent").text.endswith(body):
            Rf = Rotation.from_euler("XYZ", num(f, "orientation")).as_matrix()
            vec(f, "orientation", Rotation.from_matrix(R.T @ Rf).as_euler("XYZ"))
            vec(f, "translation", R.T @ (num(f, "translation") - p))
    for pp in model.iter("PathPoint"):
        if pp.find("socket_parent_frame").text.endswith(body):
            vec(pp, "location", R.T @ (num(pp, "location") - p))
    out = tmp_path / f"{body}_moved.osim"
    tree.write(out)
    return out


@pytest.mark.parametrize("body", ["r_humerus", "r_ulna_radius_hand"])
def test_moving_a_bodys_frame_changes_nothing(tmp_path, arm, ref, body):
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("XYZ", [0.4, -0.7, 1.1]).as_matrix()
    moved = _reexpressed(tmp_path, body, R, np.array([0.01, -0.05, 0.02]))
    other = Hand.from_osim(moved)
    q = np.array(ref["postures"]["q_rad"])[:40]
    assert np.abs(other.musculotendon_length(q) - arm.musculotendon_length(q)).max() <= LENGTH_TOL
    ID = ref["inverse_dynamics"]
    args = [np.array(ID[k]) for k in ("q_rad", "u_rad_s", "udot_rad_s2")]
    assert np.abs(other.inverse_dynamics(*args) - arm.inverse_dynamics(*args)).max() <= 1e-12 * np.abs(ID["tau"]).max()


def test_the_docs_example_runs_as_written(tmp_path, monkeypatch):
    import re

    doc = Path(__file__).resolve().parents[1] / "docs" / "osim.md"
    blocks = re.findall(r"```python\n(.*?)```", doc.read_text(), flags=re.S)
    assert blocks
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, str(doc), "exec"), {})


def test_every_muscle_command_takes_an_osim_model(tmp_path, arm, capsys):
    from hand_ocp import io
    from hand_ocp.cli import main

    t = np.linspace(0, 1, 21)
    q = np.column_stack([0.2 + 0.8 * t, 0.3 + 1.5 * t])
    motion = io.write_storage(tmp_path / "reach.mot", t, {"r_shoulder_elev": np.degrees(q[:, 0]), "r_elbow_flex": np.degrees(q[:, 1])}, in_degrees=True)
    out = tmp_path / "arms"
    assert main(["moment-arms", "--osim", str(ARM26), "--motion", str(motion), "--out", str(out)]) == 0
    saved = np.load(f"{out}.npz")
    _, q_file, _ = io.read_motion(motion, arm.joint_names)  # the angles as the file stores them
    np.testing.assert_allclose(saved["J"], arm.moment_arms(q_file), rtol=0, atol=1e-12)
    capsys.readouterr()
    torus = torus_model(tmp_path)
    assert main(["moment-arms", "--osim", str(torus), "--motion", str(motion), "--out", str(tmp_path / "refused")]) == 2
    assert "TRIlong: wrap object TRI: WrapTorus" in capsys.readouterr().err
    with pytest.warns(UserWarning, match="wrap objects left out"):
        assert main(["moment-arms", "--osim", str(torus), "--drop-unsupported-wraps", "--motion", str(motion), "--out", str(tmp_path / "dropped")]) == 0
    assert main(["moment-arms", "--osim", str(ARM26), "--urdf", "x.urdf", "--motion", str(motion), "--out", str(out)]) == 2


SINGLE = Path(__file__).parent / "data" / "osim"


@pytest.fixture(scope="module")
def single_wraps():
    """arm26 with each wrap object alone on a path, and OpenSim 4.6's lengths for it
    (``tests/data/osim/make_single_wraps_reference.py``, run with OpenSim in its own process)."""
    ref = json.loads((SINGLE / "arm26_single_wraps_reference.json").read_text())
    model = Hand.from_osim(SINGLE / "arm26_single_wraps.osim")
    q = np.array(ref["q_rad"])
    assert model.path_names == ref["muscles"]
    return ref, q, model.musculotendon_length(q), model.moment_arms(q)


def test_a_constrained_cylinder_alone_equals_opensim(single_wraps):
    ref, q, l, J = single_wraps
    i = ref["muscles"].index("TRIlong")  # only TRIlongglen, quadrant x
    L, FD = np.array(ref["lengths_m"])[:, i], np.array(ref["fd_minus_dl_dq_m"])[:, i]
    straight = Hand.from_osim(SINGLE / "arm26_single_wraps.osim").musculotendon_length(q)[:, ref["muscles"].index("TRIlong_hh")]
    assert np.abs(l[:, i] - L).max() <= LENGTH_TOL
    assert np.abs(J[:, i] - FD).max() <= 1e-9  # h = 1e-6 rad: rounding ~6e-11 m
    assert (np.abs(L - straight) > 1e-4).sum() > 30  # it does wrap at many postures


def test_a_constrained_ellipsoid_alone_equals_opensim(single_wraps):
    ref, q, l, J = single_wraps
    i = ref["muscles"].index("TRIlong_hh")  # only TRIlonghh, quadrant z
    diff = l[:, i] - np.array(ref["lengths_m"])[:, i]
    assert np.abs(diff).max() <= ELLIPSOID_TOL  # hand_ocp's shortest planar path was 2.3 mm off here
    # -dl/dq: central differences with h = 1e-6 rad round to ~6e-11 m; measured 2.0e-10 m
    assert np.abs(J[:, i] - np.array(ref["fd_minus_dl_dq_m"])[:, i]).max() <= 1e-8


def test_a_tangent_search_cut_short_gives_nan_not_a_length(monkeypatch, single_wraps):
    """Where OpenSim's tangent-point search would still be going after the passes hand_ocp
    folds, the length is NaN, never a plausible number: with one pass allowed, the paths over
    an ellipsoid are NaN at the postures whose search needs more and OpenSim's length elsewhere;
    the other paths do not change."""
    from hand_ocp import opensim_ellipsoid, opensim_multiwrap

    ref, q, l_full, _ = single_wraps
    monkeypatch.setattr(opensim_ellipsoid, "GN_OUTER", 1)
    monkeypatch.setattr(opensim_multiwrap, "_PATHS", {})
    opensim_ellipsoid.ellipsoid_segment_fun.cache_clear()
    try:
        l_cut = Hand.from_osim(SINGLE / "arm26_single_wraps.osim").musculotendon_length(q[::5])
    finally:
        opensim_ellipsoid.ellipsoid_segment_fun.cache_clear()
    over = [ref["muscles"].index(m) for m in ("TRIlong_hh", "BIClong")]
    rest = [k for k in range(len(ref["muscles"])) if k not in over]
    cut = np.isnan(l_cut[:, over])
    assert cut.sum() > 10 and (~cut).sum() > 10
    assert np.abs(l_cut[:, over][~cut] - l_full[::5][:, over][~cut]).max() <= 1e-12
    assert np.abs(l_cut[:, rest] - l_full[::5][:, rest]).max() <= 1e-12


@pytest.fixture(scope="module")
def sweep():
    """A full turn of one pin joint past six cylinders, a sphere and two ellipsoids, with OpenSim 4.6's
    lengths (``tests/data/osim/make_wrap_sweep.py``, run with OpenSim in its own process)."""
    ref = json.loads((SINGLE / "wrap_sweep_reference.json").read_text())
    model = Hand.from_osim(SINGLE / "wrap_sweep.osim")
    q = np.array(ref["theta_rad"])[:, None]
    assert model.path_names == ref["muscles"]
    placements = model.body_placements(q)
    straight = []
    for p in model.muscle_paths:
        X = [np.einsum("tij,j->ti", placements[pt.body][:, :3, :3], pt.position) + placements[pt.body][:, :3, 3] for pt in p.points]
        straight.append(np.linalg.norm(X[1] - X[0], axis=1))
    return ref, np.array(ref["lengths_m"], dtype=float), model.musculotendon_length(q), model.moment_arms(q)[:, :, 0], np.array(straight).T


def test_every_cylinder_and_sphere_case_of_a_full_turn_equals_opensim(sweep):
    ref, L, l, J, straight = sweep
    FD = np.array(ref["fd_minus_dl_dq_m"])
    for name in ("cyl_all", "cyl_py", "cyl_mx", "cyl_my_short", "cyl_px", "cyl_py_below", "sph_all"):
        i = ref["muscles"].index(name)
        assert np.abs(l[:, i] - L[:, i]).max() <= LENGTH_TOL, name
        # h = 1e-6 rad: rounding ~4e-11 m; a difference straddling a wrap onset (where the
        # length is only C1) errs by ~h x the jump in curvature, ~1e-9 m
        assert np.abs(J[:, i] - FD[:, i]).max() <= 1e-8, name
        wraps = L[:, i] - straight[:, i] > 1e-9
        assert wraps.sum() > 50, name
        if name in ("cyl_all", "cyl_py", "cyl_mx"):
            assert (~wraps).sum() > 50, name  # clear too (cyl_px, its origin on the inactive side, always wraps)


def test_constrained_spheres_equal_opensim_the_far_side_negative_length_included():
    """Four constrained quadrants over a full turn, and a case whose ends are near the sphere with
    one on the inactive side: "wrapped" and far-side wraps, where OpenSim 4.6 takes the surface
    length R (phi - 2 pi), a negative number, so the path is shorter than the straight line.
    Made, with OpenSim's lengths, by ``tests/data/osim/make_wrap_sweep.py --spheres``."""
    ref = json.loads((SINGLE / "sphere_quadrants_reference.json").read_text())
    model = Hand.from_osim(SINGLE / "sphere_quadrants.osim")
    q = np.array(ref["theta_rad"])[:, None]
    assert model.path_names == ref["muscles"]
    L, FD = np.array(ref["lengths_m"]), np.array(ref["fd_minus_dl_dq_m"])
    l, J = model.musculotendon_length(q), model.moment_arms(q)[:, :, 0]
    placements = model.body_placements(q)
    for i, p in enumerate(model.muscle_paths):
        X = [np.einsum("tij,j->ti", placements[pt.body][:, :3, :3], pt.position) + placements[pt.body][:, :3, 3] for pt in p.points]
        straight = np.linalg.norm(X[1] - X[0], axis=1)
        assert np.abs(l[:, i] - L[:, i]).max() <= LENGTH_TOL, p.name
        assert np.abs(J[:, i] - FD[:, i]).max() <= 1e-7, p.name  # h = 1e-6 rad, steps straddling a wrap's onset
        assert (L[:, i] - straight > 1e-9).sum() > 90, p.name
    far = ref["muscles"].index("sph_py_far")
    X = [np.einsum("tij,j->ti", placements[pt.body][:, :3, :3], pt.position) + placements[pt.body][:, :3, 3] for pt in model.muscle_paths[far].points]
    assert (L[:, far] < np.linalg.norm(X[1] - X[0], axis=1) - 1e-9).sum() > 100  # OpenSim's far side: shorter than straight


def test_the_order_swap_after_the_first_round_equals_opensim():
    """Two wrap objects on origin -> via -> insertion: B wraps origin -> via and, near theta =
    90 deg, holds the insertion inside it; A, listed first, misses both straight segments. So
    OpenSim swaps them after its first round (``GeometryPath::applyWrapObjects``), then A is cut
    by a segment from B's tangent point; in the ``ab_rem`` cases A had wrapped origin -> via and
    the swap removes its tangent points; ``ba_cut`` lists the objects the other way (no swap).
    Without the swap, or without the removal, hand_ocp's lengths move by 0.2-3.5 mm here.
    Made, with OpenSim 4.6's lengths, by ``tests/data/osim/make_wrap_sweep.py --order``."""
    ref = json.loads((SINGLE / "wrap_order_reference.json").read_text())
    model = Hand.from_osim(SINGLE / "wrap_order.osim")
    theta = np.array(ref["theta_rad"])
    assert model.path_names == ref["muscles"]
    L, FD = np.array(ref["lengths_m"]), np.array(ref["fd_minus_dl_dq_m"])
    l, J = model.musculotendon_length(theta[:, None]), model.moment_arms(theta[:, None])[:, :, 0]
    # the insertion (0.1, 0, 0.015) on the arm inside B (centre (0, 0.1, 0.01), radius 0.02;
    # the cylinder's axis is z): the postures where the swap's condition can hold
    insertion = np.stack([0.1 * np.cos(theta), 0.1 * np.sin(theta), np.full_like(theta, 0.015)], axis=1)
    inside = np.linalg.norm(insertion[:, :2] - [0.0, 0.1], axis=1) < 0.02
    assert inside.sum() > 30
    for i, name in enumerate(ref["muscles"]):
        assert np.abs(l[:, i] - L[:, i]).max() <= LENGTH_TOL, name
        assert np.abs(J[:, i] - FD[:, i]).max() <= 1e-7, name  # h = 1e-6 rad, as for the spheres above


def test_ellipsoids_wrap_where_opensim_does_and_stay_finite_where_opensim_fails(sweep):
    ref, L, l, J, straight = sweep
    model, q, FD = Hand.from_osim(SINGLE / "wrap_sweep.osim"), np.array(ref["theta_rad"])[:, None], np.array(ref["fd_minus_dl_dq_m"])
    for name in ("ell_all", "ell_py"):
        i = ref["muscles"].index(name)
        ok = np.isfinite(L[:, i])
        assert np.isfinite(l[:, i]).all()
        np.testing.assert_array_equal(L[ok, i] - straight[ok, i] > 1e-9, l[ok, i] - straight[ok, i] > 1e-9)
        assert np.abs(l[ok, i] - L[ok, i]).max() <= ELLIPSOID_TOL, name
        # -dl/dq where the length is smooth within 10 h (hand_ocp's own FD(h) and FD(10 h) agree
        # to 1e-7 m): OpenSim's differences within 1e-6 m (measured 2.9e-10 m). 14 of ell_all's
        # angles between -0.37 and -0.15 rad are not smooth: OpenSim's stopping rules make its
        # length rough there, and hand_ocp's, equal to it, too
        own = [-(model.musculotendon_length(q + H)[:, i] - model.musculotendon_length(q - H)[:, i]) / (2 * H) for H in (1e-6, 1e-5)]
        smooth = ok & np.isfinite(FD[:, i]) & (np.abs(own[0] - own[1]) <= 1e-7)
        assert smooth.sum() > 590 and np.abs(J[smooth, i] - FD[smooth, i]).max() <= 1e-6, name
    # OpenSim 4.6 returns NaN where the constrained ellipsoid's plane point is pulled onto its
    # dividing plane and its tangent search fails; beside them (-0.74 to -0.64 rad) both agree
    assert (~np.isfinite(L[:, ref["muscles"].index("ell_py")])).sum() == 3


def _on_polyline(points, X):
    """For each of ``points`` (k, 3): its distance to the polyline ``X`` (n, 3) and the arc
    length along ``X`` of its nearest point, m."""
    a, d = X[:-1], np.diff(X, axis=0)
    L2 = np.einsum("ij,ij->i", d, d)
    start = np.r_[0.0, np.cumsum(np.sqrt(L2))[:-1]]
    out = []
    for p in points:
        t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
        dist = np.linalg.norm(a + t[:, None] * d - p, axis=1)
        k = int(np.argmin(dist))
        out.append((dist[k], start[k] + t[k] * math.sqrt(L2[k])))
    return np.array(out).T


def test_the_view_draws_paths_over_several_wrap_objects_as_opensim_does(arm):
    """OpenSim 4.6 draws a path (GeometryPath::generateDecorations) through its fixed points
    and, for each wrap object on it, the surface points of its second tangent point
    (drawn_reference.json, make_drawn_reference.py): arm26's TRIlong over two or three of its
    wrap objects, and the six paths of wrap_order.osim. The view's polyline passes through all
    of them in order: the fixed points exactly; the surface points within the chord error of
    its arcs plus, where an ellipsoid is on the path, its tangent search's ELLIPSOID_TOL.

    Not compared: the interior points OpenSim draws on a sphere, which its WrapSphere turns by
    angle (i + 1) / (N - 1) taken as degrees, so they bunch at the first tangent point (a
    drawing fault of OpenSim's; its length is the great circle's, as hand_ocp's).
    """
    from hand_ocp.viewer import scene

    ref = json.loads((SINGLE / "drawn_reference.json").read_text())
    samples = 96
    models = {"arm26": arm, "wrap_order": Hand.from_osim(SINGLE / "wrap_order.osim")}
    for key, model in models.items():
        for entry in ref[key]:
            q, i = np.array(entry["q_rad"]), model.path_names.index(entry["muscle"])
            path = model.muscle_paths[i]
            X = scene.path_polylines(model, q, samples)[i]
            assert X.shape == (scene.path_point_counts(model, samples)[i], 3)
            kinds, P = entry["kinds"], np.array(entry["points_m"])
            by_object = {w.obstacle.name: w.obstacle for w in path.wraps}
            compared = []
            for k, kind in enumerate(kinds):
                ob = by_object.get(kind.removeprefix("surface "))
                ends = k == 0 or kinds[k - 1] != kind or k + 1 == len(kinds) or kinds[k + 1] != kind
                if not isinstance(ob, opensim_sphere.Sphere) or ends:
                    compared.append(k)
            dist, along = _on_polyline(P[compared], X)
            # the chord error of arcs of `samples` points over at most half a turn, on the
            # largest object of the path: a (pi / (samples - 1))^2 / 8
            a = max(float(np.max(getattr(w.obstacle, "radii", [getattr(w.obstacle, "radius", 0.0)]))) for w in path.wraps)
            bound = a * (math.pi / (samples - 1)) ** 2 / 8
            if any(type(w.obstacle).__name__ == "Ellipsoid" for w in path.wraps):
                bound += ELLIPSOID_TOL
            fixed = [n for n, k in enumerate(compared) if kinds[k] == "fixed"]
            assert dist[fixed].max() <= 1e-12, (key, entry["muscle"], q)
            assert dist.max() <= bound, (key, entry["muscle"], q, dist.max(), bound)
            assert np.all(np.diff(along) >= -bound), (key, entry["muscle"], q)  # in OpenSim's order


def test_opensim_derivatives_are_interpolating_quintics_of_q_then_of_v(arm):
    """OpenSim's Static Optimization takes u from an interpolating quintic GCV spline of q and
    udot from another of u; SciPy's natural quintic interpolant is the independent check."""
    from scipy.interpolate import make_interp_spline

    from hand_ocp import smoothing_spline

    t = np.linspace(0, 1, 101)
    rng = np.random.default_rng(5)
    q = np.column_stack([0.4 + 0.3 * np.sin(2 * np.pi * 1.3 * t), 1.0 + 0.3 * np.cos(5 * t) + 0.01 * rng.normal(size=t.size)])
    v, a = smoothing_spline.opensim_derivatives(t, q)
    natural = ([(3, 0.0), (4, 0.0)], [(3, 0.0), (4, 0.0)])  # GCVSPL's natural ends for m = 3
    v_ref = make_interp_spline(t, q, k=5, bc_type=natural).derivative(1)(t)
    a_ref = make_interp_spline(t, v_ref, k=5, bc_type=natural).derivative(1)(t)
    # lambda = 1e-12 (sample units) departs from interpolation by ~5e-10 of the peak (linear in lambda)
    assert np.abs(v - v_ref).max() <= 1e-8 * np.abs(v_ref).max()
    assert np.abs(a - a_ref).max() <= 1e-8 * np.abs(a_ref).max()
    quiet = dict(diagnose=False, reserve_warning=1e3)  # this test is about v and a, not reserves
    res = arm.estimate_activations(t, q, derivatives="opensim", **quiet)
    np.testing.assert_allclose(res.tau, arm.joint_torque(q, v, a), rtol=0, atol=1e-12)
    gcv = arm.estimate_activations(t, q, **quiet)
    assert np.abs(gcv.tau - res.tau).max() > 1e-3  # the noise: GCV smooths it, OpenSim's splines pass it on
    with pytest.raises(ValueError, match="derivatives must be 'gcv'"):
        arm.estimate_activations(t, q, derivatives="quintic")


def test_reserves_take_opensims_optimal_force_and_bounds_per_dof(arm):
    """One DoF, ideal actuators, cost sum u^2 + (r / f)^2: by Lagrange, r = tau f^2 / (S + f^2)
    with S = sum over the flexors of (J_i F_max,i)^2 (the extensors rest at u = 0)."""
    q = np.array([[0.3, math.pi / 2]] * 3)
    t, zero = np.array([0.0, 0.01, 0.02]), np.zeros((3, 2))
    f = 30.0  # N m, the elbow reserve's optimal force
    opts = dict(dofs=["r_elbow_flex"], model="ideal", diagnose=False, reserve_warning=1e3)
    res = arm.estimate_activations(t, q, zero, zero, reserve_optimal_force={"r_elbow_flex": f}, **opts)
    J = arm.moment_arms(q[0])[:, 1]
    Fmax = arm.hill_parameters.max_isometric_force
    S = np.sum(np.where(J > 0, J * Fmax, 0.0) ** 2)
    tau = arm.joint_torque(q[0], zero[0], zero[0])[1]
    expected = tau * f**2 / (S + f**2)
    assert 0.5 < expected < tau  # the reserve carries a real share here
    assert np.abs(res.reserve[:, 0] - expected).max() <= 1e-7  # N m; IPOPT tol 1e-10 on a unit-scaled problem
    same = arm.estimate_activations(t, q, zero, zero, reserve_weight={"r_elbow_flex": 1 / f**2}, mode="trajectory", **opts)
    assert np.abs(same.reserve - res.reserve).max() <= 1e-7
    bounded = arm.estimate_activations(t, q, zero, zero, reserve_optimal_force=f, reserve_bounds={"r_elbow_flex": (-0.1, 0.1)}, **opts)
    assert np.abs(bounded.reserve - 0.1).max() <= 1e-8 and np.abs(bounded.tau_mt + bounded.reserve - bounded.tau).max() <= 1e-8
    with pytest.raises(ValueError, match="not balanced here: r_shoulder_elev"):
        arm.estimate_activations(t, q, zero, zero, reserve_optimal_force={"r_shoulder_elev": 1.0}, **opts)
    with pytest.raises(ValueError, match="reserve_optimal_force\\['r_elbow_flex'\\] must be a positive number"):
        arm.estimate_activations(t, q, zero, zero, reserve_optimal_force={"r_elbow_flex": -1.0}, **opts)
    with pytest.raises(ValueError, match="lo <= hi"):
        arm.estimate_activations(t, q, zero, zero, reserve_bounds={"r_elbow_flex": (1.0, -1.0)}, **opts)


def test_a_multi_axis_custom_joint_written_by_opensim_equals_opensim():
    """custom_joints.osim, written by OpenSim's printToXML (tests/data/osim/make_custom_joints.py):
    a CustomJoint with two rotations (one with an intercept), a constant twist and constant
    translations, offset frames, a PinJoint, a locked PinJoint, default muscle values omitted,
    a marker on every body."""
    ref = json.loads((SINGLE / "custom_joints_reference.json").read_text())
    model = Hand.from_osim(SINGLE / "custom_joints.osim")
    assert model.joint_names == ref["coordinates"] == ["mcp_flex", "mcp_abd", "pip_coord_0"]  # dip is locked
    q = np.array(ref["q_rad"])
    assert np.abs(model.musculotendon_length(q) - np.array(ref["lengths_m"])).max() <= LENGTH_TOL
    assert np.abs(model.moment_arms(q) - np.array(ref["fd_minus_dl_dq_m"])).max() <= 1e-9  # h = 1e-6 rad
    ID = ref["inverse_dynamics"]
    tau = model.inverse_dynamics(np.array(ID["q_rad"]), np.array(ID["u_rad_s"]), np.array(ID["udot_rad_s2"]))
    assert np.abs(tau - np.array(ID["tau"])).max() <= 1e-6 * np.abs(ID["tau"]).max()
    assert model.hill_parameters.max_isometric_force.tolist() == [80.0] * 3
    assert all(p.hill["max_contraction_velocity"] == 10.0 for p in model.muscle_paths)  # OpenSim's default, omitted by the file
    # the flexor's ConditionalPathPoint (PIP in [0.8, 1.8] rad) is on at many postures, off at many
    assert 50 < (q[:, 2] > 0.8).sum() < 150
    # the extensor's MovingPathPoint moves with the PIP angle (a spline in x, a line in y):
    # the lengths and -dl/dq above include its motion
    moving = next(p for p in model.muscle_paths[1].points if p.functions)
    assert moving.coordinate == "pip_coord_0" and np.linalg.norm(moving.local(1.2) - moving.local(0.0)) > 2e-3
    # a marker on ground and one on each body, whose link frames are offset child frames
    assert [m.name for m in model.marker_set] == ref["markers"]
    assert np.abs(model.marker_positions(q) - np.array(ref["markers_m"])).max() <= 1e-12  # m: rounding of 0.1 m chains


@pytest.mark.parametrize("name, coordinates", [("universal", ["shoulder_coord_0", "shoulder_coord_1", "elbow_coord_0"]),
                                               ("joints", ["root_coord_0", "root_coord_1", "root_coord_2", "slide_coord_0", "tip_coord_0"]),
                                               ("planar", ["planar_coord_0", "planar_coord_1", "planar_coord_2", "hinge_coord_0"])])  # fmt: skip
def test_universal_gimbal_slider_and_planar_joints_written_by_opensim_equal_opensim(name, coordinates):
    """universal.osim, joints.osim and planar.osim, written by OpenSim's printToXML
    (tests/data/osim/make_joints.py): a UniversalJoint (x, then the new y), a GimbalJoint
    (x, y, z body-fixed), a SliderJoint (along x) and a PlanarJoint (x and y along the parent
    frame, then z; its coordinates rz, tx, ty reach the tree through the coordinate map), all
    with rotated offset frames, and PinJoints. Lengths to LENGTH_TOL, moment arms to OpenSim's
    central differences within 1e-9 m (h = 1e-6: truncation ~1e-12, round-off ~1e-10), inverse
    dynamics to 1e-9 relative (measured at most 2.2e-16 m, 5.2e-10 m, 3.3e-16)."""
    ref = json.loads((SINGLE / f"{name}_reference.json").read_text())
    model = Hand.from_osim(SINGLE / f"{name}.osim")
    assert model.joint_names == ref["coordinates"] == coordinates
    q = np.array(ref["q_rad"])
    assert np.abs(model.musculotendon_length(q) - np.array(ref["lengths_m"])).max() <= LENGTH_TOL
    assert np.abs(model.moment_arms(q) - np.array(ref["fd_minus_dl_dq_m"])).max() <= 1e-9
    ID = ref["inverse_dynamics"]
    tau = model.inverse_dynamics(np.array(ID["q_rad"]), np.array(ID["u_rad_s"]), np.array(ID["udot_rad_s2"]))
    assert np.abs(tau - np.array(ID["tau"])).max() <= 1e-9 * np.abs(ID["tau"]).max()


def test_a_conditional_path_point_switches_in_at_its_angle_by_the_detour_it_makes():
    """At OpenSim's switch (0.8 rad - 1e-5), the flexor's length jumps by exactly the detour
    |A P| + |P B| - |A B| through the pulley P, A and B its neighbours on the path."""
    model = Hand.from_osim(SINGLE / "custom_joints.osim")
    flexor = model.muscle_paths[0]
    k = next(i for i, p in enumerate(flexor.points) if p.active is not None)
    assert flexor.points[k].active == ("pip_coord_0", 0.8, 1.8)
    switch = 0.8 - 1e-5
    q_off, q_on = np.array([0.3, 0.1, switch - 1e-9]), np.array([0.3, 0.1, switch + 1e-9])
    T = model.body_placements(q_on)
    A, P, B = (T[p.body][:3, :3] @ p.position + T[p.body][:3, 3] for p in flexor.points[k - 1 : k + 2])
    detour = np.linalg.norm(P - A) + np.linalg.norm(B - P) - np.linalg.norm(B - A)
    jump = model.musculotendon_length(q_on)[0] - model.musculotendon_length(q_off)[0]
    assert detour > 1e-4
    assert abs(jump - detour) <= 1e-10  # m: 2e-9 rad of motion moves the rest by ~2e-11 m


def test_one_coordinate_may_drive_two_axes_through_the_coordinate_map(tmp_path):
    """mcp_flex also drives translation1 (1 m/rad): the tree then has one joint angle more than
    coordinates, and the coordinate map carries both; the translation's length change is
    checked against its closed form (a point on the moved body shifts by 1 m/rad x dq)."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(SINGLE / "custom_joints.osim")
    axis = next(a for a in tree.getroot().iter("TransformAxis") if a.get("name") == "translation1")
    axis.find("coordinates").text = "mcp_flex"
    for child in [c for c in axis if c.tag not in ("coordinates", "axis")]:
        axis.remove(child)
    axis.append(ET.fromstring('<LinearFunction name="function"><coefficients>0.01 0.003</coefficients></LinearFunction>'))
    tree.write(tmp_path / "slide.osim")
    model, plain = Hand.from_osim(tmp_path / "slide.osim"), Hand.from_osim(SINGLE / "custom_joints.osim")
    assert model.joint_names == plain.joint_names and model.coordinate_map is not None and plain.coordinate_map is None
    assert model.pinocchio_model.nq == plain.pinocchio_model.nq + 1
    q = np.array([0.4, 0.1, 0.9])
    # at q the offset is 0.003 + 0.01 x 0.4 m along F's x: the proximal body moves by 0.004 m
    Tm, Tp = model.body_placements(q)["proximal"], plain.body_placements(q)["proximal"]
    np.testing.assert_allclose(Tm[:3, :3], Tp[:3, :3], rtol=0, atol=1e-15)
    shift = Tm[:3, 3] - Tp[:3, 3]
    assert abs(np.linalg.norm(shift) - 0.004) <= 1e-15


@pytest.fixture(scope="module")
def dependent():
    """dependent.osim: joint angles that are SimmSplines, a scaled LinearFunction, a
    PolynomialFunction and a MultiplierFunction of the coordinates, and a DIP coupled to the
    PIP by a CoordinateCouplerConstraint (tests/data/osim/make_dependent.py, OpenSim 4.6)."""
    return json.loads((SINGLE / "dependent_reference.json").read_text()), Hand.from_osim(SINGLE / "dependent.osim")


def test_dependent_joint_angles_and_a_coupler_give_opensims_lengths_and_total_derivatives(dependent):
    ref, model = dependent
    assert model.joint_names == ref["coordinates"] == ["mcp_flex", "mcp_abd", "pip_flex"]  # dip_flex is coupled
    assert model.pinocchio_model.nq == 6  # four mcp axes move with two coordinates, pip, dip
    q = np.array(ref["q_rad"])
    assert np.abs(model.musculotendon_length(q) - np.array(ref["lengths_m"])).max() <= LENGTH_TOL
    # -dl/dq is the total derivative: the coupled DIP moves with the PIP, in both
    assert np.abs(model.moment_arms(q) - np.array(ref["fd_minus_dl_dq_m"])).max() <= 1e-9


def test_the_coupler_spline_equals_opensims_simmspline_value_and_slope(dependent):
    ref, model = dependent
    ID = ref["inverse_dynamics"]
    theta = model.coordinate_map.theta
    names = list(model.pinocchio_model.names)[1:]
    k = names.index(next(n for n in names if n.startswith("dip_")))
    for q, (value, slope) in zip(ID["q_rad"], ID["dependent"]):
        assert abs(float(theta(q)[k]) - value) <= 1e-14  # rad: OpenSim's SimmSpline.calcValue
        jac = ca.Function("j", [x := ca.SX.sym("x", 3)], [ca.jacobian(theta(x)[k], x)])(q)
        assert abs(float(jac[2]) - slope) <= 1e-13  # its calcDerivative


def test_inverse_dynamics_with_dependent_angles_is_opensims_at_rest_and_lagranges_in_motion(dependent):
    ref, model = dependent
    ID = ref["inverse_dynamics"]
    q, v, a = (np.array(ID[k]) for k in ("q_rad", "u_rad_s", "udot_rad_s2"))
    tau_all, dep = np.array(ID["tau_all"]), np.array(ID["dependent"])
    expected = tau_all[:, :3] + np.column_stack([np.zeros((5, 2)), dep[:, 1] * tau_all[:, 3]])  # virtual work of the coupled DIP
    tau = model.inverse_dynamics(q, v, a)
    rest = np.abs(v).sum(axis=1) == 0
    assert rest.sum() == 3
    assert np.abs(tau[rest] - expected[rest]).max() <= 1e-6 * np.abs(expected).max()
    # moving: Lagrange's equations of T = v^T M(q) v / 2 with hand_ocp's own M (central
    # differences, h = 1e-6; M ~ 1e-5 kg m^2, so rounding ~1e-15 N m)
    h = 1e-6
    for qk, vk, ak, tk in zip(q[~rest], v[~rest], a[~rest], tau[~rest]):
        dM = sum(vi * (model.mass_matrix(qk + h * e) - model.mass_matrix(qk - h * e)) / (2 * h) for e, vi in zip(np.eye(3), vk))
        grad = np.array([(vk @ model.mass_matrix(qk + h * e) @ vk - vk @ model.mass_matrix(qk - h * e) @ vk) / (2 * h) for e in np.eye(3)])
        assert np.abs(tk - (model.mass_matrix(qk) @ ak + dM @ vk - grad / 2 + model.gravity(qk))).max() <= 1e-10


def test_the_view_draws_opensim_paths_as_computed(sweep):
    """The 3-D view's polylines of imported paths (cylinders of every quadrant, a sphere,
    ellipsoids, a ConditionalPathPoint): their length is l_mt up to the chords of the arcs."""
    from hand_ocp.viewer import scene

    model = Hand.from_osim(SINGLE / "wrap_sweep.osim")
    ellipsoid = np.array([name.startswith("ell") for name in model.path_names])
    for theta in np.linspace(-3.0, 3.0, 13):
        q = np.array([theta])
        drawn = np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in scene.path_polylines(model, q, 401)])
        deficit = model.musculotendon_length(q) - drawn
        # chords of 400 pieces fall short of an arc by r phi^3 / (24 n^2); OpenSim's long wraps
        # turn by 2 pi - theta with theta signed, up to 9.3 rad here: <= 0.035 x 10^3 / 3.84e6 = 9.1e-6 m
        assert np.all(deficit[~ellipsoid] >= -1e-12) and np.all(deficit <= 9.1e-6), (theta, deficit)
        # OpenSim's own ellipsoid length is a polyline of 1 mm chords, shorter than the drawn one
        # of 400: by s^2 kappa^2 / 24 per m of arc, kappa <= a / b^2 = 56 /m, arc <= pi a: 1.4e-5 m
        assert np.all(deficit[ellipsoid] >= -1.4e-5), (theta, deficit)
    fingers = Hand.from_osim(SINGLE / "custom_joints.osim")
    for pip in (0.5, 1.2):  # the pulley off, then on: no arcs, the polyline is the path
        q = np.array([0.3, 0.1, pip])
        drawn = [np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in scene.path_polylines(fingers, q)]
        assert np.abs(np.array(drawn) - fingers.musculotendon_length(q)).max() <= 1e-12
    built = scene.build(fingers, np.array([0.0, 0.1]), np.array([[0.3, 0.1, 0.5], [0.3, 0.1, 1.2]]))
    assert built["markers"]["names"] == [m.name for m in fingers.marker_set] and len(fingers.marker_set) == 4 and len(built["paths"]) == 3


def test_a_user_urdf_needs_no_actuator_limits(tmp_path):
    """URDF demands effort and velocity on every <limit>; hand_ocp adds zeros in its own copy
    (nothing uses them) and leaves the file as it was."""
    from conftest import HINGE_URDF

    text = HINGE_URDF.replace(" effort='1' velocity='1'", "")
    assert "effort" not in text
    path = tmp_path / "bare.urdf"
    path.write_text(text)
    model = Hand.from_urdf(path, passive="none")
    assert model.joint_names == ["hinge_flex"] and path.read_text() == text
    np.testing.assert_allclose(model.limits, ([-2.0], [2.0]), rtol=0, atol=0)


def test_an_imported_pennation_angle_keeps_the_muscle_thickness(arm):
    """TRIlong has 0.209 rad at l_m,o: the fibre is the hypotenuse of (l_mt - l_t,o) and the
    constant thickness l_m,o sin alpha_o, and only F_m cos alpha reaches the tendon."""
    from hand_ocp import musculotendon_dynamics as md

    i, q, u = arm.path_names.index("TRIlong"), np.array([0.4, 1.2]), np.full(arm.n_paths, 0.6)
    hp = arm.hill_parameters
    alpha0, l_mo, l_ts, F_max = hp.pennation_angle[i], hp.optimal_fiber_length[i], hp.tendon_slack_length[i], hp.max_isometric_force[i]
    assert abs(alpha0 - 0.20943951) <= 1e-12
    along = arm.musculotendon_length(q)[i] - l_ts
    l_m = math.hypot(along, l_mo * math.sin(alpha0))
    cos_alpha = along / l_m
    assert abs(arm.normalised_muscle_length(q)[i] - l_m / l_mo) <= 1e-15
    f_l, f_v, f_pe = (float(x) for x in (md.active_force_length(l_m / l_mo), md.force_velocity(0.6, 0.0, l_mo), md.passive_force_length(l_m / l_mo)))
    expected = cos_alpha * F_max * (0.6 * f_l * f_v + f_pe)
    assert abs(arm.muscle_force(u, q, np.zeros(2))[i] - expected) <= 1e-9 * F_max
    assert 0.95 < cos_alpha < 0.99  # a real effect: 1-5 % of the force


def test_check_loads_a_model_and_says_what_it_holds_or_why_not(tmp_path, capsys):
    from hand_ocp.cli import main

    assert main(["check", "--osim", str(SINGLE / "dependent.osim")]) == 0
    out = capsys.readouterr().out
    assert "3 coordinates" in out and "mcp_flex" in out and "3 musculotendon paths" in out and "approximated: Thelen2003Muscle flexor" in out
    assert main(["check", "--osim", str(ARM26)]) == 0
    assert "TRIlong" in capsys.readouterr().out
    assert main(["check", "--osim", str(torus_model(tmp_path))]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "TRIlong: wrap object TRI: WrapTorus" in err
    (tmp_path / "bad.toml").write_text('format = "hand_ocp.muscles"\nversion = 2\n[[paths]]\nname = "m"\nmuscle = "m"\npoints = []\n')
    from conftest import HINGE_URDF

    (tmp_path / "hinge.urdf").write_text(HINGE_URDF)
    assert main(["check", "--urdf", str(tmp_path / "hinge.urdf"), "--muscles", str(tmp_path / "bad.toml")]) == 2
    assert "needs at least 2 points" in capsys.readouterr().err


@pytest.mark.parametrize("model", [ARM26, SINGLE / "custom_joints.osim", SINGLE / "wrap_sweep.osim", SINGLE / "sphere_quadrants.osim", SINGLE / "wrap_order.osim"])
def test_import_osim_writes_files_that_load_as_the_same_model(tmp_path, capsys, model):
    """import-osim's URDF + version-2 muscle file rebuild the imported model: lengths, moment
    arms and inverse dynamics equal Hand.from_osim's; gravity and passive torques come along
    (arm26's TRIlong carries three wrap objects through the file)."""
    from hand_ocp.cli import main

    out = tmp_path / "imported"
    assert main(["import-osim", str(model), "--out", str(out)]) == 0
    direct = Hand.from_osim(model)
    assert sorted(p.name for p in out.iterdir()) == ["import_report.md", "manifest.json", "model.urdf", "muscles.toml"]
    files = Hand.from_files(out / "model.urdf", out / "muscles.toml")
    assert files.joint_names == direct.joint_names and files.path_names == direct.path_names
    np.testing.assert_array_equal(files.gravity_vector, direct.gravity_vector)
    rng = np.random.default_rng(7)
    lo, hi = direct.limits
    q, v, a = rng.uniform(lo, hi, (20, direct.nq)), rng.normal(0, 1, (20, direct.nq)), rng.normal(0, 5, (20, direct.nq))
    assert np.abs(files.musculotendon_length(q) - direct.musculotendon_length(q)).max() <= 1e-12
    assert np.abs(files.moment_arms(q) - direct.moment_arms(q)).max() <= 1e-12
    assert np.abs(files.joint_torque(q, v, a) - direct.joint_torque(q, v, a)).max() <= 1e-12
    np.testing.assert_array_equal(files.hill_parameters.tendon_slack_length, direct.hill_parameters.tendon_slack_length)
    markers = [line for line in (out / "import_report.md").read_text().splitlines() if line.startswith("| Marker |")]
    assert len(markers) == len(direct.marker_set) and all("| not written |" in line for line in markers)  # the files carry no markers, and say so


def test_import_osim_refuses_joint_angles_that_are_functions_of_the_coordinates(tmp_path, capsys):
    from hand_ocp.cli import main

    assert main(["import-osim", str(SINGLE / "dependent.osim"), "--out", str(tmp_path / "x")]) == 2
    assert "a URDF and a muscle file cannot carry that" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
