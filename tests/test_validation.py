"""Honest validation: signed comparisons with every reference, roles fit/check, and checks that
fail when the geometry moves by a millimetre."""

import tomllib

import numpy as np
import pytest

from hand_ocp import Hand
from hand_ocp.model import anthropometry, muscle_design, muscle_file, tables, urdf
from hand_ocp.reports import scenarios, validation


@pytest.fixture(scope="module")
def rows(hand):
    return validation.reference_comparison(hand)


def test_comparisons_are_signed(rows):
    """FDS2 runs ulnarly at the index MCP, as An et al.'s index table puts it (-1.86 mm; the
    middle finger's table, used before, made it +0.80 mm, a wrong sign the signed comparison
    reported). Its radial offsets are An's index values, so the row is a fit, equal to 0.05 mm."""
    fds = [r for r in rows if r["path"] == "FDS2" and r["dof"] == "index_mcp_abd"]
    assert len(fds) == 1 and fds[0]["model"] < 0 and fds[0]["reference"] < 0 and fds[0]["sign_ok"] and fds[0]["role"] == "fit"
    assert abs(fds[0]["model"] - fds[0]["reference"]) < 0.05e-3  # m
    # extensors have negative flexion moment arms in both model and reference
    edc = [r for r in rows if r["path"] == "EDC2" and r["dof"] == "index_mcp_flex"][0]
    assert edc["model"] < 0 and edc["reference"] < 0 and edc["sign_ok"]


def test_the_fitting_reference_is_not_counted_as_a_check(rows):
    fitted = {(r["path"], r["dof"]) for r in rows if r["role"] == "fit"}
    ketchum = {("FDP2", "index_mcp_flex"), ("FDP2", "index_pip_flex"), ("FDP2", "index_dip_flex")}
    an_index = {(p, d) for p in ("DI1-I", "PI1") for d in ("index_mcp_flex", "index_mcp_abd")}  # the index interossei's MCP points
    radial = {(p, "index_mcp_abd") for p in ("FDP2", "FDS2", "EDC2", "EIP", "LU1")}  # An's index radial offsets at the MCP
    assert fitted == ketchum | an_index | radial
    summary = validation.comparison_summary(rows)
    assert summary["n"] == len(rows) - 12


def test_an_index_reference_values_follow_the_printed_table():
    # FS at the MCP: y = -0.589, -0.477 and z = -0.114, -0.074 x 19.74 mm
    flex, abd = tables.AN_1979_INDEX[("mcp", "FS")]
    assert flex == pytest.approx(0.5 * (0.589 + 0.477) * 0.01974, rel=1e-14)
    assert abd == pytest.approx(-0.5 * (0.114 + 0.074) * 0.01974, rel=1e-14)


def _hand_with_fdp2_pulley_moved(tmp_path, millimetres):
    """The default hand with FDP2's moving MCP joint pulley moved palmar by ``millimetres``."""
    data = tomllib.loads(muscle_design.DEFAULT_FILE.read_text())
    path = next(p for p in data["paths"] if p["name"] == "FDP2")
    point = next(pt for pt in path["points"] if pt.get("moving", {}).get("joint") == "index_mcp_flex")
    default = Hand.default()
    lengths = anthropometry.reference_lengths(default.geometry)
    R = default.body_placements(np.zeros(default.nq))[point["body"]][:3, :3]
    palmar = R.T @ np.array([0.0, 0.0, -1.0])  # -z of {BH}, in the link frame
    point["scaled"] = list(np.asarray(point["scaled"]) + palmar * millimetres * 1e-3 / lengths[point["body"]])
    text = muscle_file.dumps(data["paths"], max_stress=data["max_stress"], optional_bodies=data["optional_bodies"], reference_lengths=lengths)
    muscles = tmp_path / "moved.toml"
    muscles.write_text(text)
    return Hand.from_urdf(Hand.default().urdf_path, muscles=muscles)


def test_a_via_point_moved_1_mm_fails_the_fitted_moment_arm(tmp_path, hand):
    """The FDP2 MCP moment arm was fitted to Ketchum's 10.1 mm; moving its joint pulley 1 mm
    palmar changes it by about 1 mm (the pulley sets the moment arm), and the fit check
    (0.05 mm) fails."""
    ketchum = tables.KETCHUM_1978[("FDP", "index", "mcp")]
    j, i = hand.joint_names.index("index_mcp_flex"), hand.path_names.index("FDP2")
    assert abs(hand.moment_arms(np.zeros(hand.nq))[i, j] - ketchum) < 5e-5  # m
    moved = _hand_with_fdp2_pulley_moved(tmp_path, 1.0)
    assert abs(moved.moment_arms(np.zeros(moved.nq))[i, j] - ketchum) > 2e-4


def test_sweeps_move_one_dof_within_its_range(hand):
    result = scenarios.sweep(hand, n=11)
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    for dof, s in result.items():
        j = hand.joint_names.index(dof)
        moving = np.nonzero(np.ptp(s["q"], axis=0))[0]
        assert moving.tolist() == [j]
        assert s["q"][0, j] == lo[j] and s["q"][-1, j] == hi[j]


def test_an_1983_excursions_are_converted_once_from_the_printed_table():
    """FP at the PIP: 14.06 mm per 100 deg -> 8.055 mm mean moment arm, a flexor; UI at the
    DIP: 2.39 mm per 100 deg, an extensor there (the extensor mechanism)."""
    assert len(tables.AN_1983_INDEX) == 18
    rom, value, sd = tables.AN_1983_INDEX[("pip", "FP")]
    assert rom == pytest.approx(np.radians(89.5), abs=1e-12)
    assert value == pytest.approx(14.06e-3 / np.radians(100.0), abs=1e-12) and sd == pytest.approx(2.03e-3 / np.radians(100.0), abs=1e-12)
    assert tables.AN_1983_INDEX[("dip", "UI")][1] == pytest.approx(-2.39e-3 / np.radians(100.0), abs=1e-12)
    assert tables.AN_1983_INDEX[("mcp", "UI")][1] > 0


def test_smutz_1998_functions_are_read_once_from_the_file():
    """14 stated actions of the eight thumb muscles: AdP "a major flexor as well as an adductor",
    AbPL "an extensor as well as an abductor"; "pure flexor" (FPL) states flexion only."""
    S = tables.SMUTZ_1998_THUMB_CMC
    assert len(S) == 14
    assert S[("AdP", "thumb_cmc_flex")] == 1 and S[("AdP", "thumb_cmc_abd")] == -1
    assert S[("AbPL", "thumb_cmc_flex")] == -1 and S[("AbPL", "thumb_cmc_abd")] == 1
    assert ("FPL", "thumb_cmc_abd") not in S and S[("FPL", "thumb_cmc_flex")] == 1


def test_thumb_function_range_mean_equals_the_mean_of_the_ad_moment_arm(hand):
    """The range mean of each muscle (length difference / range, F_max-weighted over its paths)
    == the weighted mean of J = -dl/dq (AD) over the range by 200-point Gauss-Legendre; the
    q = 0 value == the weighted J there. Bound 1e-6 m (the quadrature error of a kinked J, as for
    An et al. 1983 above), far below the 1.2-18 mm moment arms checked."""
    nodes, weights = np.polynomial.legendre.leggauss(200)
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    force = hand.hill_parameters.max_isometric_force
    rows = validation.thumb_function_comparison(hand)
    assert len(rows) == 14
    for r in rows:
        j = hand.joint_names.index(r["dof"])
        w = force * np.array([p.muscle == r["path"] for p in hand.muscle_paths])
        q = np.zeros((nodes.size, hand.nq))
        q[:, j] = lo[j] + (hi[j] - lo[j]) * (nodes + 1) / 2
        mean = float(np.sum(weights * (hand.moment_arms(q)[:, :, j] @ w)) / 2 / w.sum())
        assert abs(mean - r["model"]) < 1e-6, (r["path"], r["dof"])
        assert abs(hand.moment_arms(np.zeros(hand.nq))[:, j] @ w / w.sum() - r["model_neutral"]) < 1e-12
        assert r["role"] == "fit" and r["range"] == pytest.approx(hi[j] - lo[j])


def test_the_thumb_keeps_every_function_smutz_1998_states(hand):
    """All 14 CMC statements of Smutz et al. (1998) hold at q = 0 and over the range (AbPL
    extends: it inserts on the radial side of the first metacarpal; FPB, EPL and AdP adduct: the
    CMC lies palmar of the MCP plane). These signs are the thumb's fit, so this guards the fit;
    with the CMC in the MCP plane the three adduction statements fail, which the end checks."""
    rows = validation.thumb_function_comparison(hand)
    assert len(rows) == 14
    wrong = [(r["path"], r["dof"], round(r["model_neutral"] * 1e3, 2), round(r["model"] * 1e3, 2)) for r in rows if not r["sign_ok"]]
    assert not wrong, f"thumb CMC moment arms against Smutz et al.'s stated functions (mm at q = 0, over the range): {wrong}"
    planar = validation.thumb_function_comparison(Hand.from_geometry(urdf.HandGeometry.default(thumb_depth="planar")))
    assert sorted(r["path"] for r in planar if not r["sign_ok"]) == ["AdP", "EPL", "FPB"]


def test_smutz_1998_potentials_are_read_once_from_the_file():
    S = tables.SMUTZ_1998_THUMB_POTENTIALS
    assert len(S) == 8 and S[("thumb_cmc_flex", 1)] == 8.9 and S[("thumb_cmc_abd", -1)] == 3.23 and S[("thumb_mcp_flex", -1)] == 0.9


def test_thumb_potentials_from_ad_equal_those_from_central_differences(hand):
    """The summed moment potentials with J by AD == with J by central differences of the lengths
    (step 1e-6 rad): truncation ~ h^2 d3l/dq3 ~ 1e-14 m and round-off ~ 1e-16 x 0.1 m / 1e-6 =
    1e-11 m per moment arm, times at most ~800 N of F_max summed: bound 1e-7 N·m."""
    ad = validation.thumb_potential_comparison(hand)
    fd = validation.thumb_potential_comparison(hand, moment_arms=hand.moment_arms_fd(np.zeros(hand.nq), delta=1e-6, scheme="central"))
    assert len(ad) == 8
    for a, f in zip(ad, fd):
        assert (a["dof"], a["sense"]) == (f["dof"], f["sense"]) and abs(a["model"] - f["model"]) < 1e-7, (a["dof"], a["sense"])
        assert a["role"] == "fit"


def test_the_thumbs_potentials_are_smutz_1998s_but_mcp_abduction(hand):
    """7 of the 8 summed potentials within ±30 % of Smutz et al.'s Figure 2 (measured 0.95, 0.95,
    1.24, 1.02, 1.21, 1.19, 1.07); MCP abduction (AbPB, EPB) is 0.72, reported in docs/muscles.md.
    The offsets were fitted to these sums, so this guards the fit."""
    rows = {(r["dof"], r["sense"]): r for r in validation.thumb_potential_comparison(hand)}
    off = sorted(key for key, r in rows.items() if not r["magnitude_ok"])
    assert off == [("thumb_mcp_abd", 1)], {key: round(r["ratio"], 2) for key, r in rows.items()}


def test_an_1983_excursion_equals_the_mean_of_the_ad_moment_arm(hand):
    """Excursion / range (lengths) == the mean of J = -dl/dq (AD) over the range (200-point
    Gauss-Legendre): two computations that share nothing but the path. Bound 1e-6 m, far below
    the 0.3-5 mm differences the check reports; a wrap onset puts a kink in J (LU1 at the PIP:
    1.2e-6 m off with 20 points, within the bound from 200)."""
    nodes, weights = np.polynomial.legendre.leggauss(200)
    for r in validation.excursion_comparison(hand):
        j, i = hand.joint_names.index(r["dof"]), hand.path_names.index(r["path"])
        q = np.zeros((nodes.size, hand.nq))
        q[:, j] = r["range"] * (nodes + 1) / 2
        mean = float(np.sum(weights * hand.moment_arms(q)[:, i, j]) / 2)
        assert abs(mean - r["model"]) < 1e-6, (r["path"], r["dof"])
        assert r["role"] == "check"
