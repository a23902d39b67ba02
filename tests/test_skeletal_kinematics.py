"""Model 1: markers -> joint angles, by the thesis method (Algorithm 2.2) and by optimal IK.

Ground truth comes from the model: markers synthesised from known joint angles. The thesis
method is exact on such markers (they obey its assumptions: fixed |h_i| from the joint
centre, centres in the F/E plane through the Ab/Ad axis, the nail marker perpendicular to
the distal phalanx), so its noise-free error is floating-point round-off: every law-of-cosines
step has a condition number of about (l / |h|) / sin(gamma) for the bone length l, marker
distance |h| and circle-intersection angle gamma (90° - q at the PIP and MCP). Below 50 (sin
gamma > 0.3), with at most six steps chained and |q| < 2 rad, the error is below
6 x 50 x 2 x 2.2e-16 = 1.3e-13 rad; the tests allow 1e-10 rad. At the tangency (q = 90°) the
arccos near 1 keeps half the digits: sqrt(2 eps) |h| / l, about 1e-8 rad; allowed 1e-7 rad.
"""

import numpy as np
import pytest

from hand_ocp import Hand, io
from hand_ocp.reports import motions
from hand_ocp import kinematics as sk
from hand_ocp.kinematics import MarkerData

THESIS_BOUND = 1e-10  # rad, see the module docstring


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


def _rms_deg(res, q):
    return float(np.degrees(np.sqrt(np.nanmean((res.q - q) ** 2))))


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


def test_numpy_chain_kinematics_match_pinocchio(hand):
    """The batched D-H forward kinematics of the thesis method against Pinocchio's."""
    rng = np.random.default_rng(11)
    q = rng.uniform(hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit, (25, hand.nq))
    chains = sk.chains.Chains(hand)
    fk = chains.fk(q)
    X = np.stack([chains.point(fk, m.body, m.position) for m in hand.marker_set], axis=1)
    X_pin = np.asarray(hand.marker_positions_fun().map(25)(q.T).full()).reshape(3, 25, -1).transpose(1, 2, 0)
    assert np.abs(X - X_pin).max() < 1e-12  # m


@pytest.mark.parametrize("side", ["right", "left"])
def test_thesis_method_recovers_a_noise_free_grasp(grasp, side):
    hand = Hand.default(side=side)
    t, q = grasp
    markers = hand.synthesize_markers(q, rate=100.0, base_pose=_moving_base(t))
    res = hand.markers_to_angles(markers, method="thesis")
    assert res.method == "thesis" and res.converged.all() and not res.gaps and not res.out_of_range
    assert np.abs(res.q - q).max() < THESIS_BOUND  # rad
    assert np.nanmax(res.marker_error) < 1e-4  # m: E_i <= 0.1 mm (Eq 2.28)
    np.testing.assert_allclose(res.base_pose, _moving_base(t), atol=1e-12)  # Algorithm 2.1
    # the centres of rotation are the model's joint centres
    for k in range(0, len(t), 7):
        P = hand.body_placements(q[k])
        for marker, body in (("PIP2", "index_medial"), ("DIP3", "middle_distal"), ("MCP5", "little_proximal"), ("IP1", "thumb_distal")):
            assert np.abs(res.centres_of_rotation[marker][k] - P[body][:3, 3]).max() < 1e-12  # m
    # surface angles differ from skeletal ones (Figs 2.15-2.16) but Ab/Ad of the fingers agrees
    j = hand.joint_names.index("index_mcp_abd")
    assert np.abs(res.surface_q[:, j] - q[:, j]).max() < 1e-12
    assert np.abs(res.surface_q - q).max() > np.radians(2)


def test_thesis_method_is_exact_over_the_range_of_motion(hand):
    """Seeded postures over the whole range of motion, PIP flexion beyond 90° included, where
    the other law-of-cosines solution holds (and is reported)."""
    model = hand.pinocchio_model
    q = np.random.default_rng(5).uniform(model.lowerPositionLimit, model.upperPositionLimit, (200, hand.nq))
    res = hand.markers_to_angles(hand.synthesize_markers(q), method="thesis")
    assert np.abs(res.q - q).max() < THESIS_BOUND
    past = np.nonzero(q[:, hand.joint_names.index("index_pip_flex")] > np.pi / 2 + 1e-3)[0]
    key = "other_solution:PIP2"
    assert past.size > 10 and set(past) <= set(res.singular[key])
    assert not [k for k in res.singular if k.startswith("not_closed:")]


def test_thesis_method_at_the_tangency(hand):
    """PIP at 90° (+- 1e-9, 1e-6 rad): the two law-of-cosines solutions meet."""
    j = hand.joint_names.index("index_pip_flex")
    q = np.zeros((5, hand.nq))
    q[:, hand.joint_names.index("index_mcp_flex")] = 0.3
    q[:, j] = np.pi / 2 + np.array([-1e-6, -1e-9, 0.0, 1e-9, 1e-6])
    res = hand.markers_to_angles(hand.synthesize_markers(q), method="thesis")
    assert np.abs(res.q - q).max() < 1e-7  # rad: sqrt(2 eps) |h| / l ~ 1e-8


def test_thesis_method_on_a_scaled_hand_and_an_opposition():
    hand = Hand.from_hand_length(0.2)
    q = motions.opposition(hand.joint_names, np.linspace(0, 1, 21))
    res = hand.markers_to_angles(hand.synthesize_markers(q), method="thesis")
    assert np.abs(res.q - q).max() < THESIS_BOUND


def test_thesis_centres_satisfy_the_law_of_cosines_and_eq_2_19(hand, grasp):
    """|x_i - X_i| = |h_i| (Eq 2.17), |x_PIP - x_DIP| = l_MP, and e_h solves the 2x2 system of Eq 2.19."""
    t, q = grasp
    markers = hand.synthesize_markers(q)
    res = hand.markers_to_angles(markers, method="thesis")
    X = {n: markers.positions[:, i] for i, n in enumerate(markers.names)}
    c = res.centres_of_rotation
    model = sk.thesis_model(hand)
    for n in ("MCP2", "PIP2", "DIP2", "PIP4", "IP1"):
        assert np.abs(np.linalg.norm(X[n] - c[n], axis=1) - model.thickness[n]).max() < 1e-12
    assert np.abs(np.linalg.norm(c["PIP2"] - c["DIP2"], axis=1) - model.bone_length["index_dip_flex"]).max() < 1e-12
    # Eq 2.19 in the F/E plane: [u^T; w^T] e = [|u| cos(alpha), |w| cos(beta)], alpha + beta = angle(u, w)
    u, w = X["Tip2"] - X["DIP2"], X["PIP2"] - X["DIP2"]
    e = (c["DIP2"] - X["DIP2"]) / model.thickness["DIP2"]
    side = np.linalg.norm(X["Tip2"] - c["DIP2"], axis=1)
    nu, nw, h = np.linalg.norm(u, axis=1), np.linalg.norm(w, axis=1), model.thickness["DIP2"]
    alpha = np.arccos((nu**2 + h**2 - side**2) / (2 * nu * h))  # law of cosines (Eq 2.20)
    beta = np.arccos(np.sum(u * w, axis=1) / (nu * nw)) - alpha  # Eq 2.21
    e1 = u / nu[:, None]
    e2 = np.cross(np.cross(u, w), u)
    e2 /= np.linalg.norm(e2, axis=1)[:, None]
    for k in range(len(t)):
        A = np.array([[u[k] @ e1[k], u[k] @ e2[k]], [w[k] @ e1[k], w[k] @ e2[k]]])
        solved = np.linalg.solve(A, [nu[k] * np.cos(alpha[k]), nw[k] * np.cos(beta[k])])
        assert solved == pytest.approx([e[k] @ e1[k], e[k] @ e2[k]], abs=1e-9)


def test_thesis_singular_cases_are_reported(hand):
    """Collinear surface segments (Q_DIP = 0, Eq 2.19 singular) and a triangle that cannot close."""
    j = hand.joint_names.index("index_dip_flex")
    q = np.zeros((1, hand.nq))
    q[0, hand.joint_names.index("index_pip_flex")] = 0.3

    def surface_dip(qd):
        q[0, j] = qd
        return hand.markers_to_angles(hand.synthesize_markers(q), method="thesis").surface_q[0, j]

    lo, hi = -0.1, 0.0  # Q_DIP changes sign in a slight DIP hyperextension
    assert surface_dip(lo) < 0 < surface_dip(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if surface_dip(mid) < 0 else (lo, mid)
    q[0, j] = hi
    res = hand.markers_to_angles(hand.synthesize_markers(q), method="thesis")
    assert "eq_2_19_singular:index_dip_flex" in res.singular
    assert sk.singular_message("eq_2_19_singular:index_dip_flex").startswith("Eq 2.19 matrix singular at index_dip_flex")
    assert np.abs(res.q - q).max() < THESIS_BOUND  # the in-plane rotation needs no inverse
    assert "index_dip_flex" in res.out_of_range  # the estimate is reported outside the range of motion
    # a DIP marker slid 10 mm toward the nail: within 10.5 mm of the Tip marker, it cannot be
    # |h_DIP| = 9.1 mm from a centre that is sqrt(l_DP² + |h_Tip|²) = 22.1 mm from the Tip marker
    markers = hand.synthesize_markers(np.zeros((3, hand.nq)))
    markers.positions[1, markers.names.index("DIP2"), 0] += 0.010
    res = hand.markers_to_angles(markers, method="thesis")
    frames = [v for k, v in res.singular.items() if k.startswith("not_closed:")]
    assert frames and all(f.tolist() == [1] for f in frames)
    assert np.isfinite(res.q).all()


def test_thesis_error_from_a_misspecified_thickness(hand, grasp):
    """A |h_PIP| off by dh moves x_PIP along the circle of radius l_MP about the (exact) x_DIP
    by s = dh / cos(q_PIP) (the PIP marker's offset is perpendicular to PP, the circle's
    tangent perpendicular to MP). To first order the MP bone turns by s / l_MP, which is the
    DIP error; x_MCP then slides along the metacarpal by s sin(q_PIP) / cos(q_MCP), so PP turns
    by at most s (cos q_PIP + sin q_PIP tan q_MCP) / l_PP, the MCP error; the PIP error is
    at most the sum of the two."""
    t, q = grasp
    dh = 0.0002  # m
    model = sk.thesis_model(hand)
    res = hand.markers_to_angles(hand.synthesize_markers(q), method="thesis", thickness={"PIP2": model.thickness["PIP2"] + dh})
    col = {d: hand.joint_names.index(f"index_{d}") for d in ("mcp_flex", "pip_flex", "dip_flex")}
    q_mcp, q_pip = q[:, col["mcp_flex"]], q[:, col["pip_flex"]]
    s = dh / np.cos(q_pip)
    mp = s / model.bone_length["index_dip_flex"]
    pp = s * (np.cos(q_pip) + np.sin(q_pip) * np.tan(q_mcp)) / model.bone_length["index_pip_flex"]
    err = {d: np.abs(res.q[:, j] - q[:, j]) for d, j in col.items()}
    assert np.all(err["dip_flex"] <= 1.01 * mp) and np.all(err["dip_flex"] >= 0.9 * mp)  # rad
    assert np.all(err["mcp_flex"] <= 1.01 * pp + 1e-12)
    assert np.all(err["pip_flex"] <= 1.01 * (mp + pp))
    others = [j for j in range(hand.nq) if not hand.joint_names[j].startswith("index_")]
    assert np.abs(res.q[:, others] - q[:, others]).max() < THESIS_BOUND
    # given the right thickness (and the 3 mm skin offset of a 6 mm marker) it is exact again
    markers = hand.synthesize_markers(q, thickness={"PIP2": 0.012}, skin_offset=0.003)
    h = {n: v + 0.003 for n, v in model.thickness.items()}
    h["PIP2"] = 0.015
    assert np.abs(hand.markers_to_angles(markers, method="thesis", thickness=h).q - q).max() < THESIS_BOUND
    matching = sk.default_marker_set(hand, {"PIP2": 0.012}, 0.003)
    assert np.abs(hand.markers_to_angles(markers, method="thesis", marker_set=matching).q - q).max() < THESIS_BOUND
    assert np.abs(hand.markers_to_angles(markers, marker_set=matching).q - q).max() < 1e-5


@pytest.mark.parametrize("mode", ["trajectory", "frame"])
def test_optimal_method_recovers_a_noise_free_grasp(hand, grasp, mode):
    t, q = grasp
    markers = hand.synthesize_markers(q, rate=100.0, base_pose=_moving_base(t))
    res = hand.markers_to_angles(markers, mode=mode)
    assert res.converged.all(), set(res.status)
    assert np.abs(res.q - q).max() < 1e-5  # rad
    assert np.nanmax(res.marker_error) < 1e-4  # m: E_i <= 0.1 mm (Eq 2.28)
    np.testing.assert_allclose(res.base_pose, _moving_base(t), atol=1e-7)  # {BH} refined, m and rad


@pytest.mark.parametrize("seed", [3, 4])
def test_noisy_markers_optimal_is_no_worse_than_thesis(hand, grasp, seed):
    t, q = grasp
    markers = hand.synthesize_markers(q, noise=0.0005, seed=seed)
    thesis = hand.markers_to_angles(markers, method="thesis")
    frame = hand.markers_to_angles(markers, mode="frame")
    smooth = hand.markers_to_angles(markers, mode="trajectory", smoothness=1e-5)
    print(f"0.5 mm noise, seed {seed}: joint-angle RMS error thesis {_rms_deg(thesis, q):.2f}°, optimal per frame "
          f"{_rms_deg(frame, q):.2f}°, optimal trajectory {_rms_deg(smooth, q):.2f}°")
    assert np.isfinite(thesis.q).all() and _rms_deg(thesis, q) < 5.0
    assert _rms_deg(frame, q) <= _rms_deg(thesis, q)
    assert _rms_deg(smooth, q) <= _rms_deg(frame, q)
    # with every base-fixed marker informing {BH}, the reprojection error is near the noise level
    assert np.sqrt(np.nanmean(frame.marker_error**2)) < 0.0008  # m


def test_an_occluded_marker(hand, grasp):
    """Thesis: the gap is reported and its digit is NaN there. Optimal: bridged, E_i reported."""
    t, q = grasp
    markers = hand.synthesize_markers(q, occlusions={"DIP2": (20, 40)})
    i = markers.names.index("DIP2")
    thesis = hand.markers_to_angles(markers, method="thesis")
    assert thesis.gaps == {"DIP2": [(20, 40)]}
    assert thesis.status[19] == "ok" and thesis.status[20] == "gap: DIP2" and thesis.status[40] == "ok"
    index = [hand.joint_names.index(f"index_{d}") for d in ("mcp_flex", "pip_flex", "dip_flex")]
    assert np.isnan(thesis.q[20:40, index]).all() and not thesis.converged[20:40].any()
    others = np.delete(np.arange(hand.nq), index)  # the MCP Ab/Ad plane still has PIP2 and Tip2
    assert np.abs(thesis.q[:, others] - q[:, others]).max() < THESIS_BOUND
    assert np.abs(thesis.q[:20] - q[:20]).max() < THESIS_BOUND
    # E_i is reported for every marker whose bone does not hang on a missing angle
    lost = [markers.names.index(n) for n in ("PIP2", "DIP2", "Tip2")]
    assert np.isnan(thesis.marker_error[20:40, lost]).all()
    assert np.nanmax(np.delete(thesis.marker_error[20:40], lost, axis=1)) < 1e-12  # m, and finite:
    assert np.isfinite(np.delete(thesis.marker_error[20:40], lost, axis=1)).all()
    # CMC1 only helps to find the thumb's CMC plane (Eq A.1a needs MCP1 alone): no gap in q
    helper = hand.markers_to_angles(hand.synthesize_markers(q, occlusions={"CMC1": (0, 30)}), method="thesis")
    assert helper.gaps == {"CMC1": [(0, 30)]} and helper.converged.all()
    assert np.abs(helper.q - q).max() < THESIS_BOUND
    res = hand.markers_to_angles(markers)
    truth = hand.synthesize_markers(q).positions[:, i]
    assert np.isnan(res.marker_error[20:40, i]).all() and np.isfinite(res.marker_error[:20, i]).all()
    assert np.isfinite(np.delete(res.marker_error[20:40], i, axis=1)).all()
    assert np.nanmax(res.marker_error[20:40]) < 1e-4  # m: E_i of the markers seen in the gap
    assert np.linalg.norm(res.reconstructed[20:40, i] - truth[20:40], axis=1).max() < 1e-4  # m
    assert np.abs(res.q - q).max() < 1e-4  # rad: the default smoothness term biases by ~1e-5


def test_palm_arc_and_thumb_model_comparisons(hand):
    """§2.3.1 B-C on a synthetic thumb-little finger opposition (Task S2) and a grasp:
    a rigid palm misplaces the little and ring fingers (Figs 2.11-2.12); the 4-DoF thumb errs
    more than the 5-DoF one, which errs most distally, and the 6-DoF thumb fits (Fig 2.13)."""
    q = motions.opposition(hand.joint_names, np.linspace(0, 1, 21))
    markers = hand.synthesize_markers(q)
    palm = sk.compare_models(hand, markers, sk.PALM_MODELS)
    arc, rigid = palm["palm arc (2-DoF CMC4, CMC5)"]["max_error"], palm["rigid palm (static CMC4, CMC5)"]["max_error"]
    little = ("MCP5", "PIP5", "DIP5", "Tip5")
    assert max(arc[m] for m in little + ("MCP4", "Tip4")) < 1e-5  # m
    assert min(rigid[m] for m in little) > 0.005  # m: > 5 mm at every little-finger marker
    assert max(rigid[m] for m in little) > 2 * max(rigid[m] for m in ("Tip2", "Tip3", "Tip1"))
    model = hand.pinocchio_model
    grasp = hand.synthesize_markers(motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, np.linspace(0, 1, 21))[0])
    palm = sk.compare_models(hand, grasp, sk.PALM_MODELS)
    arc, rigid = palm["palm arc (2-DoF CMC4, CMC5)"]["max_error"], palm["rigid palm (static CMC4, CMC5)"]["max_error"]
    assert max(arc.values()) < 1e-5 and max(rigid[m] for m in little) > 0.002  # m
    thumb_markers = ("CMC1", "MCP1", "IP1", "Tip1")
    for task in (markers, grasp):
        thumb = sk.compare_models(hand, task, sk.THUMB_MODELS)
        worst = {name: max(c["max_error"][m] for m in thumb_markers) for name, c in thumb.items()}
        four, five, six = worst.values()
        assert four > five > 1e-4 > 1e-5 > six
        e5 = thumb["5-DoF thumb (no IP P/S)"]["max_error"]
        assert max(e5["IP1"], e5["Tip1"]) > max(e5["CMC1"], e5["MCP1"])


@pytest.mark.parametrize("suffix", [".c3d", ".trc", ".csv"])
def test_marker_file_round_trips(hand, grasp, tmp_path, suffix):
    t, q = grasp
    markers = hand.synthesize_markers(q[:10], occlusions={"Tip3": (2, 4)})
    writer = {".c3d": io.write_c3d, ".trc": io.write_trc, ".csv": io.write_markers_csv}[suffix]
    path = writer(tmp_path / f"m{suffix}", markers.names, markers.positions, markers.rate)
    names, X, rate, start = io.read_markers(path)
    assert names == markers.names and rate == pytest.approx(100.0) and start == 0.0
    assert np.array_equal(np.isnan(X), np.isnan(markers.positions))
    assert np.nanmax(np.abs(X - markers.positions)) < 1e-7  # m (mm files keep 6 decimals)


def test_custom_marker_labels(hand, grasp):
    t, q = grasp
    markers = hand.synthesize_markers(q[:10])
    labels = ["R_" + n for n in markers.names]
    mapped = MarkerData(labels, markers.positions, markers.rate)
    res = hand.markers_to_angles(mapped, method="thesis", marker_map=dict(zip(labels, markers.names)))
    assert np.abs(res.q - q[:10]).max() < THESIS_BOUND
    with pytest.raises(ValueError, match=r"unknown marker name\(s\) \['R_MCP2'"):
        hand.markers_to_angles(mapped)
    with pytest.raises(ValueError, match="not in the marker data"):
        hand.markers_to_angles(markers, marker_map={"MCP9": "MCP2"})


def test_bad_marker_input(hand, upper_limb, grasp, tmp_path):
    t, q = grasp
    markers = hand.synthesize_markers(q[:5])
    with pytest.raises(ValueError, match=r"base link is \{BH\}"):
        upper_limb.markers_to_angles(markers)
    with pytest.raises(ValueError, match="unknown marker name"):
        hand.markers_to_angles(MarkerData(["MCP2x"] + markers.names[1:], markers.positions, 100.0))
    X = markers.positions.copy()
    X[2, markers.names.index("BHx")] = np.nan
    with pytest.raises(ValueError, match=r"BHx is missing \(NaN\) in frame\(s\) \[2\]"):
        hand.markers_to_angles(MarkerData(markers.names, X, 100.0))
    X = markers.positions.copy()
    X[3] = np.nan
    with pytest.raises(ValueError, match="missing"):
        hand.markers_to_angles(MarkerData(markers.names, X, 100.0), method="thesis")
    keep = [i for i, n in enumerate(markers.names) if n != "Tip4"]
    with pytest.raises(ValueError, match=r"method='thesis' needs the Fig 2.7 markers; missing \['Tip4'\]"):
        hand.markers_to_angles(MarkerData([markers.names[i] for i in keep], markers.positions[:, keep], 100.0), method="thesis")
    with pytest.raises(ValueError, match="method must be 'thesis' or 'optimal'"):
        hand.markers_to_angles(markers, method="fmincon")
    with pytest.raises(ValueError, match="thickness given for 'PIP9'"):
        hand.markers_to_angles(markers, method="thesis", thickness={"PIP9": 0.009})
    with pytest.raises(ValueError, match=r"thickness of PIP2 must be in \(0, 50\) mm"):
        hand.markers_to_angles(markers, method="thesis", thickness={"PIP2": 9.0})  # mm given as m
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
    thick = tmp_path / "h.csv"
    thick.write_text("marker,h\nPIP2,9\n")
    with pytest.raises(io.MotionFileError, match="header 'marker,h_mm'"):
        io.read_thickness(thick)
    thick.write_text("marker,h_mm\nPIP2,0.009\nDIP2,abc\n")
    with pytest.raises(io.MotionFileError, match="row 3"):
        io.read_thickness(thick)


def test_kinematics_command(hand, grasp, tmp_path, capsys):
    from hand_ocp.cli import main

    t, q = grasp
    markers = hand.synthesize_markers(q[:20], occlusions={"Tip3": (5, 8)})
    path = io.write_c3d(tmp_path / "trial.c3d", markers.names, markers.positions, markers.rate)
    assert main(["kinematics", "--markers", str(path), "--out", str(tmp_path / "q.mot")]) == 0
    labels, data, in_degrees = io.read_storage(tmp_path / "q.mot")
    err = np.abs(np.radians(data[:, 1:]) - q[:20])
    assert in_degrees and np.delete(err, [5, 6, 7], axis=0).max() < 1e-4
    assert err[5:8].max() < np.radians(1.0)  # the middle DIP without its Tip marker: bridged by smoothness
    out = capsys.readouterr().out
    assert "RMS E_i [mm]" in out and "gap: Tip3 missing in frames 5-7 (bridged)" in out
    thick = tmp_path / "h.csv"
    thick.write_text("marker,h_mm\nPIP2,9.9\n")
    assert main(["kinematics", "--markers", str(path), "--method", "thesis", "--thickness", str(thick), "--out", str(tmp_path / "t.mot")]) == 0
    labels, data, _ = io.read_storage(tmp_path / "t.mot")
    middle = [labels.index(f"middle_{d}") for d in ("mcp_flex", "pip_flex", "dip_flex")]
    assert np.isnan(data[5:8, middle]).all()
    rest = [k for k in range(1, data.shape[1]) if k not in middle]
    assert np.abs(np.radians(data[:, rest]) - q[:20, [k - 1 for k in rest]]).max() < 1e-6  # the .mot keeps 8 digits
    labels_q, Q, in_degrees = io.read_storage(tmp_path / "t_surface_angles.mot")
    assert in_degrees and Q.shape == (20, hand.nq + 1) and labels_q[1:] == hand.joint_names
    text = (tmp_path / "t_centres.csv").read_text()
    assert text.startswith("# centres of rotation") and "PIP2_x" in text
    labels, E, _ = io.read_storage(tmp_path / "t_marker_error.sto")
    assert np.isnan(E[5:8, labels.index("Tip3")]).all() and np.nanmax(E[:, 1:]) < 1e-4  # mm: C3D keeps single precision
    out = capsys.readouterr().out
    assert "thesis (Algorithm 2.2)" in out and "gap: Tip3 missing in frames 5-7 (the angles that need it are NaN there in the .mot)" in out
    assert main(["kinematics", "--markers", str(path), "--thickness", str(thick), "--out", str(tmp_path / "x.mot")]) == 2
    assert "--thickness is an input of the thesis method" in capsys.readouterr().err
