"""The URDF hand: DoF table, conventions, anthropometry (Table 2.5), scaling, mirroring."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from hand_ocp import Hand
from hand_ocp.model import anthropometry, tables, urdf

ROOT = Path(__file__).resolve().parents[1]

THESIS_ORDER = [
    "thumb_cmc_abd", "thumb_cmc_flex", "thumb_mcp_abd", "thumb_mcp_flex", "thumb_ip_ps", "thumb_ip_flex",
    "index_mcp_abd", "index_mcp_flex", "index_pip_flex", "index_dip_flex",
    "middle_mcp_abd", "middle_mcp_flex", "middle_pip_flex", "middle_dip_flex",
    "ring_cmc_abd", "ring_cmc_flex", "ring_mcp_abd", "ring_mcp_flex", "ring_pip_flex", "ring_dip_flex",
    "little_cmc_abd", "little_cmc_flex", "little_mcp_abd", "little_mcp_flex", "little_pip_flex", "little_dip_flex",
]  # fmt: skip


@pytest.mark.parametrize(
    "filename, upper_limb", [("hand26_right.urdf", False), ("upper_limb33_right.urdf", True)]
)
def test_committed_urdf_is_what_the_code_generates(filename, upper_limb):
    text = urdf.build(upper_limb=upper_limb)[1]
    committed = (ROOT / "urdf" / filename).read_text()
    assert committed == text, f"urdf/{filename} is stale: regenerate with `hand-ocp model`"
    robot = urdf.validate_urdf(text)
    assert isinstance(robot, yourdfpy.URDF)


def test_joint_order_is_the_thesis_order(hand):
    assert hand.nq == 26
    assert hand.joint_names == THESIS_ORDER
    assert hand.joint_names[7] == "index_mcp_flex"  # q_8 of Eq 3.17
    assert [d.name for d in hand.dofs if d.passive] == ["thumb_ip_ps", "ring_cmc_abd", "ring_cmc_flex", "little_cmc_abd", "little_cmc_flex"]


def test_upper_limb_has_33_dofs(upper_limb):
    assert upper_limb.nq == 33
    assert upper_limb.joint_names[:7] == [
        "shoulder_flex", "shoulder_abd", "shoulder_rot", "elbow_flex", "elbow_pronation", "wrist_flex", "wrist_dev",
    ]  # fmt: skip
    assert upper_limb.joint_names[7:] == THESIS_ORDER


def test_index_limits_follow_thesis(hand):
    lo, hi = np.degrees(hand.pinocchio_model.lowerPositionLimit), np.degrees(hand.pinocchio_model.upperPositionLimit)
    for name, (a, b) in {"index_mcp_flex": (-10, 90), "index_pip_flex": (0, 110), "index_dip_flex": (0, 80)}.items():
        j = hand.joint_names.index(name)
        assert (lo[j], hi[j]) == pytest.approx((a, b), abs=1e-9)


def _tip(hand, q, digit):
    return hand.body_placements(q)[f"{digit}_tip"][:3, 3]


@pytest.mark.parametrize("side", ["right", "left"])
def test_sign_conventions(side):
    hand = Hand.default(side=side)
    q0 = np.zeros(hand.nq)
    radial = 1.0 if side == "right" else -1.0  # +y of {BH} is radial for a right hand
    for digit in ("index", "middle", "ring", "little"):
        q = q0.copy()
        q[hand.joint_names.index(f"{digit}_mcp_flex")] = 0.3
        assert _tip(hand, q, digit)[2] < _tip(hand, q0, digit)[2] - 0.01, f"{digit} flexion moves the tip palmar (-z)"
        q = q0.copy()
        q[hand.joint_names.index(f"{digit}_mcp_abd")] = 0.2
        dy = (_tip(hand, q, digit)[1] - _tip(hand, q0, digit)[1]) * radial
        expected = 1.0 if digit in ("index", "middle") else -1.0
        assert np.sign(dy) == expected and abs(dy) > 0.01, f"{digit} abduction direction"
    q = q0.copy()
    q[hand.joint_names.index("thumb_cmc_flex")] = 0.5
    dy = (_tip(hand, q, "thumb")[1] - _tip(hand, q0, "thumb")[1]) * radial
    assert dy < -0.02, "thumb CMC flexion moves the thumb across the palm (ulnarly)"
    q = q0.copy()
    q[hand.joint_names.index("thumb_cmc_abd")] = 0.5
    assert _tip(hand, q, "thumb")[2] < _tip(hand, q0, "thumb")[2] - 0.02, "thumb CMC abduction is palmar"


def test_left_hand_is_the_mirror_image():
    right, left = Hand.default(), Hand.default(side="left")
    rng = np.random.default_rng(6)
    q = rng.uniform(right.pinocchio_model.lowerPositionLimit, right.pinocchio_model.upperPositionLimit)
    pr, pl = right.body_placements(q), left.body_placements(q)
    for name in pr:
        assert np.allclose(pl[name][:3, 3], pr[name][:3, 3] * [1, -1, 1], atol=1e-12), name


def test_masses_and_inertias_equal_table_2_5(hand):
    # Table 2.5 totals 207.3 g; Pinocchio folds the fixed metacarpals 2-3 into the base
    # (inertias[0]), which a fixed-base model never moves.
    model = hand.pinocchio_model
    assert sum(inertia.mass for inertia in model.inertias) == pytest.approx(0.2073, abs=1e-12)  # kg
    mc23 = tables.TABLE_2_5[("index", "MC")]["mass"] + tables.TABLE_2_5[("middle", "MC")]["mass"]
    assert pin.computeTotalMass(model) == pytest.approx(0.2073 - mc23, abs=1e-12)
    robot = yourdfpy.URDF.load(str(hand.urdf_path), build_scene_graph=False, load_meshes=False)
    links = {"MC": "metacarpal", "PP": "proximal", "MP": "medial", "DP": "distal"}
    for (digit, seg), (r, length, m, ix, iy, iz) in tables.TABLE_2_5_PRINTED.items():
        inertial = robot.link_map[f"{digit}_{links[seg]}"].inertial
        assert inertial.mass == pytest.approx(m * 1e-3, rel=1e-12), f"{digit} {seg} mass"
        I = inertial.inertia
        # link x is the bone axis: URDF ixx = Table 2.5 I_z (axial), iyy = izz = I_x = I_y
        assert I[0, 0] == pytest.approx(iz * 1e-7, rel=1e-12)
        assert I[1, 1] == pytest.approx(ix * 1e-7, rel=1e-12)
        assert I[2, 2] == pytest.approx(iy * 1e-7, rel=1e-12)
        assert inertial.origin[0, 3] == pytest.approx(length * 1e-3 / 2, rel=1e-12), "COM at mid-segment"


def test_bone_lengths_set_the_joint_spacing(hand):
    q = np.zeros(hand.nq)
    T = hand.body_placements(q)
    for digit, a, b, seg in (("index", "proximal", "medial", "PP"), ("ring", "metacarpal", "proximal", "MC"), ("thumb", "proximal", "distal", "PP")):
        dist = np.linalg.norm(T[f"{digit}_{b}"][:3, 3] - T[f"{digit}_{a}"][:3, 3])
        assert dist == pytest.approx(tables.TABLE_2_5[(digit, seg)]["length"], abs=1e-12), f"{digit} {seg} (m)"


def test_from_hand_length_scales_with_buchholz_and_eq_2_30():
    hand = Hand.from_hand_length(0.20)
    robot = yourdfpy.URDF.load(str(hand.urdf_path), build_scene_graph=False, load_meshes=False)
    # proximal phalanx of the middle finger: 0.266 HL (Buchholz et al. 1992 Table 4)
    T = hand.body_placements(np.zeros(hand.nq))
    pp = np.linalg.norm(T["middle_medial"][:3, 3] - T["middle_proximal"][:3, 3])
    assert pp == pytest.approx(0.266 * 0.20, abs=1e-12)
    seg = anthropometry.scaled_segments(0.20)[("middle", "PP")]
    r = 10.0e-3 * 0.20 / 0.18
    mass = 1100.0 * np.pi * r**2 * 0.266 * 0.20
    assert seg.mass == pytest.approx(mass, rel=1e-12)
    inertial = robot.link_map["middle_proximal"].inertial
    assert inertial.mass == pytest.approx(mass, rel=1e-12)
    assert inertial.inertia[0, 0] == pytest.approx(0.5 * mass * r**2, rel=1e-12)
    assert inertial.inertia[1, 1] == pytest.approx(mass * (3 * r**2 + (0.266 * 0.2) ** 2) / 12, rel=1e-12)


def test_dh_offsets_are_settable():
    geometry = replace(urdf.HandGeometry.default(), dh_offsets={"index_pip_flex": 0.002})
    hand = Hand.from_geometry(geometry)
    T = hand.body_placements(np.zeros(hand.nq))
    base = Hand.default().body_placements(np.zeros(26))
    shift = T["index_distal"][:3, 3] - base["index_distal"][:3, 3]
    # d_3 = 2 mm along z_2 of the D-H chain, the PIP F/E axis (radial, +y of {BH}, at q = 0)
    assert shift == pytest.approx([0.0, 0.002, 0.0], abs=1e-12)


def test_the_thumb_cmc_lies_palmar_by_myohands_proportion():
    """MyoHand's body offsets (hand_ocp/data/myohand_thumb_cmc.csv) put its thumb CMC centre
    4.3 mm radial, 55.9 mm proximal and 21.5 mm palmar of its index MCP centre (sums of the file's
    values, to 0.05 mm as quoted); the default hand puts its CMC palmar by the same proportion of
    its own proximal distance (0.384 x 67.3 mm = 25.9 mm), to round-off. "planar" is the thesis'
    z = 0 and only the depth differs; anything else is refused."""
    radial, proximal, dorsal = (v * 1e3 for v in tables.MYOHAND_THUMB_CMC_FROM_INDEX_MCP)
    assert abs(radial - 4.3) < 0.05 and abs(proximal - 55.9) < 0.05 and abs(dorsal + 21.5) < 0.05
    g, planar = urdf.HandGeometry.default(), urdf.HandGeometry.default(thumb_depth="planar")
    distance = g.segments[("index", "MC")].length - g.bt_origin[0]  # index MCP at x = l_MC2 in {BH}
    assert abs(distance - 0.0673) < 5e-5
    assert abs(-g.bt_origin[2] - 0.021460 / 0.055894 * distance) < 1e-12 and planar.bt_origin[2] == 0.0
    assert g.bt_origin[:2] == planar.bt_origin[:2]
    hand = Hand.default()
    mcp = hand.body_placements(np.zeros(hand.nq))["index_proximal"][:3, 3]
    cmc = hand.body_placements(np.zeros(hand.nq))["thumb_metacarpal"][:3, 3]
    assert abs((mcp[2] - cmc[2]) - 0.021460 / 0.055894 * (mcp[0] - cmc[0])) < 1e-12  # m, through Pinocchio
    scaled = urdf.HandGeometry.default(anthropometry.scaled_segments(0.2), 0.2)
    assert abs(-scaled.bt_origin[2] / (scaled.segments[("index", "MC")].length - scaled.bt_origin[0]) - tables.THUMB_CMC_PALMAR_RATIO) < 1e-12
    with pytest.raises(ValueError, match="thumb_depth"):
        urdf.HandGeometry.default(thumb_depth="deep")
