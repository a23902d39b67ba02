"""The 26-DoF hand and the 33-DoF upper limb as URDF (thesis §2.2.1 A, Fig 2.3, Table 2.4).

The kinematic chain of every digit is the skeletal D-H table of the thesis (Table 2.4):
each row ``k`` (theta_k = q_k, d_k, a_k, alpha_k) becomes one revolute URDF joint about the
z-axis of D-H frame ``k-1`` followed by the constant transform ``Trans_z(d_k) Trans_x(a_k)
Rot_x(alpha_k)`` to the next joint. The link rotating with joint ``k`` carries the bone
whose length is ``a_k``.

Frames and sign conventions (right hand; a left hand is the mirror image, see
:func:`mirror`)
    {BH}, the hand base: origin at the base of the third metacarpal, x distal along the
    third metacarpal, y radial (toward the thumb), z dorsal. Metacarpals 2 and 3 are fixed
    in {BH}. The thesis groups the four metacarpal bases into one point; with Table 2.5's
    metacarpal lengths a single point would splay the little finger 41° at q = 0, so each
    ray's base sits on the y-axis of {BH} at the lateral offset of Buchholz et al. (1992)
    Table 5 (hand breadth 0.45 HL) and the metacarpals are parallel to x. The MCP heads
    then lie within 1.1 mm of Buchholz's along-hand positions.

    Finger D-H frame {0}: x distal, z palmar. Flexion is positive (a flexion moves the
    distal bone palmarly). Abduction is positive: away from the middle finger for the
    index, ring and little fingers, radial for the middle finger (the D-H axis of Table
    2.4 is flipped, ``sign = -1``, where needed; the structure is unchanged).

    {BT}, the thumb base (Eq 2.5): ``BH_T_BT`` with ``BH_R_BT = Rx(gx) Ry(gy) Rz(gz)``;
    default (gx, gy, gz) = (90°, 40°, -30°) and origin from Buchholz Table 5. It puts the
    thumb metacarpal 40° radial and 30° palmar of the third metacarpal with the flexion
    direction across the palm. Thumb D-H frame {0} is {BT}. Thumb flexion (CMC, MCP, IP)
    moves the thumb across the palm; CMC abduction is palmar abduction.

Outputs
    :func:`hand26_urdf` and :func:`upper_limb33_urdf` return URDF text; the committed
    files ``urdf/hand26_right.urdf`` and ``urdf/upper_limb33_right.urdf`` are their output
    for the defaults (a test regenerates and compares them).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass, field, replace

import numpy as np

from hand_ocp.io.atomic import write_text
from hand_ocp.model import anthropometry, tables, urdf_validation
from hand_ocp.names import DEG, FINGERS, SEGMENT_LINK



@dataclass(frozen=True)
class Joint:
    """One degree of freedom of the model.

    Attributes
    ----------
    name : str
        URDF joint name, ``<digit>_<dof>``.
    digit : str
    dof : str
        ``cmc_abd``, ``cmc_flex``, ``mcp_abd``, ``mcp_flex``, ``pip_flex``, ``dip_flex``,
        ``ip_ps``, ``ip_flex`` (hand) or an upper-limb DoF.
    label : str
        Thesis name (Table 2.4).
    lower, upper : float
        Range of motion, rad.
    passive : bool
        True for the DoFs muscles do not balance by default (:data:`LIGAMENT_HELD`): the thumb
        IP P/S (driven by contact) and the palm arc, CMC4 and CMC5 (held by ligaments).
    limit_source : str
    """

    name: str
    digit: str
    dof: str
    label: str
    lower: float
    upper: float
    passive: bool = False
    limit_source: str = ""


#: DoFs the muscles do not balance by default in activation estimation (name them in ``dofs``
#: to include them). The thumb IP P/S is driven by contact (thesis §2.2.1 A). The palm arc
#: (CMC4, CMC5 Ab/Ad and F/E) moves 10-20° and is held by the strong carpometacarpal and
#: intermetacarpal ligaments; Table 2.8 gives it no stiffness, no muscle of the model is there
#: to balance it (every finger flexor and extensor crossing it has 9-13 mm moment arms about
#: both of its axes), and hand models commonly treat the palm as rigid. Balancing it with the
#: muscles too holds none of the 10 functional postures (reserves 0.003-0.089 N·m, at the ring
#: and little PIP and DIP); leaving it to the ligaments holds 5 (``hand-ocp postures``).
LIGAMENT_HELD = frozenset({("thumb", "ip_ps"), ("ring", "cmc_abd"), ("ring", "cmc_flex"), ("little", "cmc_abd"), ("little", "cmc_flex")})


# -- Table 2.4: skeletal D-H parameters -------------------------------------------------
# (dof, label, a_k segment or None, alpha_k, sign of the URDF axis w.r.t. z_{k-1},
#  segment carried by the link after this joint or None)
_THUMB_ROWS = (
    ("cmc_abd", "CMC Ab/Ad", None, math.pi / 2, -1, None),
    ("cmc_flex", "CMC F/E", "MC", -math.pi / 2, 1, "MC"),
    ("mcp_abd", "MCP Ab/Ad", None, math.pi / 2, -1, None),
    ("mcp_flex", "MCP F/E", "PP", -math.pi / 2, 1, "PP"),
    ("ip_ps", "IP P/S (passive)", None, math.pi / 2, -1, None),
    ("ip_flex", "IP F/E", "DP", 0.0, 1, "DP"),
)
_FINGER_ROWS = (
    ("mcp_abd", "MCP Ab/Ad", None, math.pi / 2, None, None),
    ("mcp_flex", "MCP F/E", "PP", 0.0, 1, "PP"),
    ("pip_flex", "PIP F/E", "MP", 0.0, 1, "MP"),
    ("dip_flex", "DIP F/E", "DP", 0.0, 1, "DP"),
)
_PALM_ROWS = (
    ("cmc_abd", "CMC Ab/Ad", None, math.pi / 2, None, None),
    ("cmc_flex", "CMC F/E", "MC", -math.pi / 2, 1, "MC"),
)

#: D-H rows of each digit (Table 2.4: 1st digit; 2nd-3rd digits; 4th-5th digits).
DH_ROWS = {
    "thumb": _THUMB_ROWS,
    "index": _FINGER_ROWS,
    "middle": _FINGER_ROWS,
    "ring": _PALM_ROWS + _FINGER_ROWS,
    "little": _PALM_ROWS + _FINGER_ROWS,
}

#: Sign of the Ab/Ad axes (+1: D-H z-axis as is). With frame {0} x distal and z palmar a
#: positive D-H Ab/Ad angle moves a right-hand finger ulnarly.
_ABD_SIGN = {"index": -1, "middle": -1, "ring": 1, "little": 1}


_INDEX_ROM = "thesis §3.2.2 B (index finger ranges of motion)"
_FINGER_ROM = "thesis §3.2.2 B, index ranges assumed for digits 3-5"
_CHOICE = "hand_ocp choice (no range given in the thesis; order of magnitude of AAOS 1965)"

#: Ranges of motion [°] and their source, per (digit, dof).
RANGE_OF_MOTION_DEG = {
    ("thumb", "cmc_abd"): (-10.0, 50.0, _CHOICE),
    ("thumb", "cmc_flex"): (-25.0, 30.0, "hand_ocp choice: the 53° F/E arc of Cooney et al. (1981)"),
    ("thumb", "mcp_abd"): (-15.0, 15.0, _CHOICE),
    ("thumb", "mcp_flex"): (-10.0, 60.0, _CHOICE),
    ("thumb", "ip_ps"): (-15.0, 15.0, _CHOICE),
    ("thumb", "ip_flex"): (-15.0, 80.0, _CHOICE),
    **{(d, "mcp_abd"): (-20.0, 20.0, _CHOICE) for d in FINGERS},
    ("index", "mcp_flex"): (-10.0, 90.0, _INDEX_ROM),
    ("index", "pip_flex"): (0.0, 110.0, _INDEX_ROM),
    ("index", "dip_flex"): (0.0, 80.0, _INDEX_ROM),
    **{(d, "mcp_flex"): (-10.0, 90.0, _FINGER_ROM) for d in ("middle", "ring", "little")},
    **{(d, "pip_flex"): (0.0, 110.0, _FINGER_ROM) for d in ("middle", "ring", "little")},
    **{(d, "dip_flex"): (0.0, 80.0, _FINGER_ROM) for d in ("middle", "ring", "little")},
    ("ring", "cmc_abd"): (-5.0, 5.0, _CHOICE),
    ("ring", "cmc_flex"): (0.0, 15.0, _CHOICE),
    ("little", "cmc_abd"): (-10.0, 10.0, _CHOICE),
    ("little", "cmc_flex"): (0.0, 25.0, _CHOICE),
}

#: Default Eq 2.5 angles (gx, gy, gz) of BH_R_BT = Rx(gx) Ry(gy) Rz(gz), rad.
DEFAULT_BT_ANGLES = (90.0 * DEG, 40.0 * DEG, -30.0 * DEG)


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_from_matrix(R):
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix, rad."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if abs(math.cos(pitch)) < 1e-12:
        roll, yaw = math.atan2(-R[1, 2], R[1, 1]), 0.0
    else:
        roll, yaw = math.atan2(R[2, 1], R[2, 2]), math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def matrix_from_rpy(rpy):
    return rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])


@dataclass
class Link:
    """A URDF link: inertial data at ``com`` (axes of the link frame), kg, m, kg·m²."""

    name: str
    mass: float = 0.0
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0, 0.0, 0.0)  # principal moments ixx, iyy, izz in the link axes


@dataclass
class UrdfJoint:
    """A URDF joint: ``child = parent * Trans(xyz) Rot(rpy) * Rot(axis, q)``."""

    name: str
    parent: str
    child: str
    xyz: tuple
    rpy: tuple
    axis: tuple = (0.0, 0.0, 1.0)
    kind: str = "revolute"
    lower: float = 0.0
    upper: float = 0.0


@dataclass
class Tree:
    """Links, joints and DoF table of a kinematic tree, in URDF order."""

    name: str
    links: list = field(default_factory=list)
    joints: list = field(default_factory=list)
    dofs: list = field(default_factory=list)


@dataclass(frozen=True)
class HandGeometry:
    """Everything the 26-DoF URDF is generated from.

    Attributes
    ----------
    segments : dict
        ``{(digit, segment): anthropometry.Segment}``.
    ray_offsets : dict
        ``{digit: y}`` lateral position of each finger ray's base on the y-axis of {BH}, m.
    bt_origin : tuple
        ``BH_X_BT0`` of Eq 2.5, m.
    bt_angles : tuple
        (gx, gy, gz) of Eq 2.5, rad.
    dh_offsets : dict
        ``{joint name: d_k}`` D-H offsets of Table 2.4, m; absent joints have d_k = 0.
    side : {"right", "left"}
    """

    segments: dict
    ray_offsets: dict
    bt_origin: tuple
    bt_angles: tuple = DEFAULT_BT_ANGLES
    dh_offsets: dict = field(default_factory=dict)
    side: str = "right"
    hand_length: float = tables.TABLE_2_5_HAND_LENGTH

    @classmethod
    def default(cls, segments=None, hand_length=tables.TABLE_2_5_HAND_LENGTH, hand_breadth=None, thumb_depth="myohand"):
        """Geometry with Buchholz et al. (1992) Table 5 base positions.

        Parameters
        ----------
        segments : dict, optional
            Bones; default Table 2.5.
        hand_length, hand_breadth : float, optional
            m; breadth defaults to 0.45 x length.
        thumb_depth : {"myohand", "planar"}
            Where the thumb CMC centre ({BT}'s origin, Eq 2.5) lies across the palm: Buchholz
            et al.'s positions are planar, and ``"planar"`` puts it in the plane of the finger
            MCPs (z = 0), as the thesis does. ``"myohand"`` (default) puts it palmar of that
            plane by :data:`hand_ocp.model.tables.THUMB_CMC_PALMAR_RATIO` (0.384, MyoHand,
            Caggiano et al. 2022) times its distance proximal of the index MCP: 25.9 mm for
            the Table 2.5 hand. In the plane, the adductor pollicis abducts the CMC
            (docs/muscles.md).
        """
        if thumb_depth not in ("myohand", "planar"):
            raise ValueError(f"thumb_depth must be 'myohand' or 'planar', not {thumb_depth!r}")
        segments = anthropometry.table_2_5_segments() if segments is None else segments
        breadth = tables.DEFAULT_BREADTH_RATIO * hand_length if hand_breadth is None else hand_breadth
        positions = tables.BUCHHOLZ_1992_JOINT_POSITION
        offsets = {d: positions[d][1] * breadth for d in FINGERS}
        # wrist centre in {BH}: the third metacarpal base lies (0.446 HL - l_MC3) distal of it
        wrist_x = -(positions["middle"][0] * hand_length - segments[("middle", "MC")].length)
        bt_x = wrist_x + positions["thumb"][0] * hand_length
        depth = 0.0 if thumb_depth == "planar" else -tables.THUMB_CMC_PALMAR_RATIO * (segments[("index", "MC")].length - bt_x)
        bt = (bt_x, positions["thumb"][1] * breadth, depth)
        return cls(segments=segments, ray_offsets=offsets, bt_origin=bt, hand_length=hand_length)


def _segment_link(name, segment, d_offset=0.0):
    """Link carrying a bone of length ``a`` along x (and ``d`` along z): COM at mid-bone."""
    return Link(
        name=name,
        mass=segment.mass,
        com=(segment.length / 2.0, 0.0, d_offset / 2.0),
        inertia=(segment.inertia_axial, segment.inertia_transverse, segment.inertia_transverse),
    )


def _digit_chain(tree, digit, base_parent, base_xyz, base_R, geometry):
    """Append the D-H chain of one digit (Table 2.4) starting at D-H frame {0}."""
    parent, xyz, rpy = base_parent, tuple(base_xyz), tuple(rpy_from_matrix(base_R))
    for dof, label, a_segment, alpha, sign, carried in DH_ROWS[digit]:
        name = f"{digit}_{dof}"
        if sign is None:
            sign = _ABD_SIGN[digit]
        d_k = float(geometry.dh_offsets.get(name, 0.0))
        a_k = geometry.segments[(digit, a_segment)].length if a_segment else 0.0
        child = f"{digit}_{SEGMENT_LINK[carried]}" if carried else f"{digit}_{dof}_link"
        lo, hi, source = RANGE_OF_MOTION_DEG[(digit, dof)]
        tree.joints.append(UrdfJoint(name, parent, child, xyz, rpy, (0.0, 0.0, float(sign)), "revolute", lo * DEG, hi * DEG))
        tree.dofs.append(Joint(name, digit, dof, label, lo * DEG, hi * DEG, (digit, dof) in LIGAMENT_HELD, source))
        if carried:
            tree.links.append(_segment_link(child, geometry.segments[(digit, carried)], d_k))
        else:
            tree.links.append(Link(child))
        parent, xyz, rpy = child, (a_k, 0.0, d_k), (alpha, 0.0, 0.0)
    tip = f"{digit}_tip"
    tree.links.append(Link(tip))
    tree.joints.append(UrdfJoint(f"{digit}_tip_fixed", parent, tip, xyz, rpy, kind="fixed"))


def hand_tree(geometry, base_link="hand_base", tree=None):
    """The 26-DoF hand as a :class:`Tree` (right-hand geometry; mirrored when left).

    Parameters
    ----------
    geometry : HandGeometry
    base_link : str
        Name of the {BH} link.
    tree : Tree, optional
        Append to this tree (the upper-limb variant) instead of a new one; ``base_link``
        must then already be in it.
    """
    if tree is None:
        tree = Tree(name="hand26")
        tree.links.append(Link(base_link))
    seg = geometry.segments
    finger_R0 = rot_x(math.pi)  # x distal, y ulnar, z palmar
    identity = np.eye(3)
    # One fixed joint per digit from {BH}; their names sort in digit order, which makes
    # Pinocchio (whose URDF reader visits sibling joints by name) number the DoFs
    # thumb, index, middle, ring, little as the thesis does (q_1 ... q_26).
    gx, gy, gz = geometry.bt_angles
    bt_R = rot_x(gx) @ rot_y(gy) @ rot_z(gz)
    tree.links.append(Link("thumb_base"))  # {BT}, thumb D-H frame {0}
    tree.joints.append(UrdfJoint("digit1_thumb_base", base_link, "thumb_base", tuple(geometry.bt_origin), tuple(rpy_from_matrix(bt_R)), kind="fixed"))
    _digit_chain(tree, "thumb", "thumb_base", (0.0, 0.0, 0.0), identity, geometry)
    for number, digit in ((2, "index"), (3, "middle")):
        mc = f"{digit}_metacarpal"  # fixed in {BH}
        tree.links.append(_segment_link(mc, seg[(digit, "MC")]))
        tree.joints.append(UrdfJoint(f"digit{number}_{digit}_base", base_link, mc, (0.0, geometry.ray_offsets[digit], 0.0), (0.0, 0.0, 0.0), kind="fixed"))
        _digit_chain(tree, digit, mc, (seg[(digit, "MC")].length, 0.0, 0.0), finger_R0, geometry)
    for number, digit in ((4, "ring"), (5, "little")):
        base = f"{digit}_base"  # D-H frame {0} at the CMC
        tree.links.append(Link(base))
        tree.joints.append(UrdfJoint(f"digit{number}_{digit}_base", base_link, base, (0.0, geometry.ray_offsets[digit], 0.0), tuple(rpy_from_matrix(finger_R0)), kind="fixed"))
        _digit_chain(tree, digit, base, (0.0, 0.0, 0.0), identity, geometry)
    return mirror(tree) if geometry.side == "left" else tree


_MIRROR = np.diag([1.0, -1.0, 1.0])


def mirror(tree):
    """Mirror a right-limb tree into a left one through the x-z plane.

    A reflection ``M`` maps a frame ``R`` to ``M R M`` and a joint axis ``u`` to ``-M u``
    so the same joint angle gives the mirrored motion: flexion stays positive, abduction
    stays positive.
    """
    out = Tree(name=tree.name, dofs=list(tree.dofs))
    for link in tree.links:
        out.links.append(replace(link, com=tuple(_MIRROR @ np.array(link.com))))
    for j in tree.joints:
        R = _MIRROR @ matrix_from_rpy(j.rpy) @ _MIRROR
        out.joints.append(
            replace(
                j,
                xyz=tuple(_MIRROR @ np.array(j.xyz)),
                rpy=tuple(rpy_from_matrix(R)),
                axis=tuple(-_MIRROR @ np.array(j.axis)) if j.kind != "fixed" else j.axis,
            )
        )
    return out


# -- 33-DoF upper limb -------------------------------------------------------------------
#: Upper-limb DoFs: (name, label, axis in the world frame at q = 0, range [°]).
#: World: x anterior, y left, z up; right arm hanging, palm facing the thigh.
_ARM_DOFS = (
    ("shoulder_flex", "shoulder F/E", (0.0, -1.0, 0.0), (-60.0, 180.0)),
    ("shoulder_abd", "shoulder Ab/Ad", (-1.0, 0.0, 0.0), (-30.0, 180.0)),
    ("shoulder_rot", "shoulder internal/external rotation", (0.0, 0.0, 1.0), (-90.0, 90.0)),
    ("elbow_flex", "elbow F/E", (0.0, -1.0, 0.0), (0.0, 150.0)),
    ("elbow_pronation", "forearm pronation/supination", (0.0, 0.0, 1.0), (-90.0, 90.0)),
    ("wrist_flex", "wrist F/E", (1.0, 0.0, 0.0), (-70.0, 80.0)),
    ("wrist_dev", "wrist radial/ulnar deviation", (0.0, -1.0, 0.0), (-30.0, 20.0)),
)
_ARM_ROM = "hand_ocp choice (order of magnitude of AAOS 1965 active ranges)"

#: {BH} in the world at q = 0: x_BH down the forearm, y_BH anterior (radial), z_BH lateral (dorsal).
_WORLD_R_BH = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


def _de_leva_link(name, segment, mass):
    frac, length, com, (r_sag, r_trans, r_long) = tables.DE_LEVA_1996_MALE[segment]
    return Link(
        name=name,
        mass=mass,
        com=(0.0, 0.0, -com * length),
        inertia=(mass * (r_sag * length) ** 2, mass * (r_trans * length) ** 2, mass * (r_long * length) ** 2),
    )


def upper_limb_tree(geometry, body_mass=tables.DE_LEVA_1996_BODY_MASS):
    """The 33-DoF variant: shoulder (3), elbow (2, incl. pronation), wrist (2) and the hand.

    Segment parameters are de Leva (1996) Table 4 (male) for a body mass ``body_mass``
    (default 73 kg, de Leva's reference subject). The upper arm and forearm masses sit on
    the humerus and ulna links (the radius link, rotated by pronation, carries no mass of
    its own); the carpus and palm carry de Leva's hand mass minus the bones of Table 2.5,
    as a sphere of 20 mm radius of gyration between the wrist centre and {BH}.
    """
    tree = Tree(name="upper_limb33")
    tree.links.append(Link("thorax"))
    upper_arm = tables.DE_LEVA_1996_MALE["upper_arm"]
    forearm = tables.DE_LEVA_1996_MALE["forearm"]
    hand = tables.DE_LEVA_1996_MALE["hand"]
    links = {
        "shoulder_flex": Link("shoulder_flex_link"),
        "shoulder_abd": Link("shoulder_abd_link"),
        "shoulder_rot": _de_leva_link("humerus", "upper_arm", upper_arm[0] * body_mass),
        "elbow_flex": _de_leva_link("ulna", "forearm", forearm[0] * body_mass),
        "elbow_pronation": Link("radius"),
        "wrist_flex": Link("proximal_carpal_row"),
    }
    segments = geometry.segments
    bones = sum(s.mass for s in segments.values())
    carpus_mass = max(hand[0] * body_mass - bones, 0.0)
    wrist_to_bh = tables.BUCHHOLZ_1992_JOINT_POSITION["middle"][0] * geometry.hand_length - segments[("middle", "MC")].length
    # every upper-limb link frame is parallel to the world at q = 0
    origins = {
        "shoulder_flex": (0.0, 0.0, 0.0),
        "shoulder_abd": (0.0, 0.0, 0.0),
        "shoulder_rot": (0.0, 0.0, 0.0),
        "elbow_flex": (0.0, 0.0, -upper_arm[1]),
        "elbow_pronation": (0.0, 0.0, 0.0),
        "wrist_flex": (0.0, 0.0, -forearm[1]),
        "wrist_dev": (0.0, 0.0, 0.0),
    }
    parent = "thorax"
    for name, label, axis, (lo, hi) in _ARM_DOFS:
        child = links[name].name if name in links else "carpus"
        if name == "wrist_dev":
            tree.links.append(Link("carpus", carpus_mass, (0.0, 0.0, -wrist_to_bh / 2.0), (carpus_mass * 0.02**2,) * 3))
        else:
            tree.links.append(links[name])
        tree.joints.append(UrdfJoint(name, parent, child, origins[name], (0.0, 0.0, 0.0), axis, "revolute", lo * DEG, hi * DEG))
        tree.dofs.append(Joint(name, "arm", name, label, lo * DEG, hi * DEG, False, _ARM_ROM))
        parent = child
    tree.links.append(Link("hand_base"))
    tree.joints.append(
        UrdfJoint("carpus_to_hand_base", "carpus", "hand_base", (0.0, 0.0, -wrist_to_bh), tuple(rpy_from_matrix(_WORLD_R_BH)), kind="fixed")
    )
    right = replace(geometry, side="right")
    hand_tree(right, "hand_base", tree)
    return mirror(tree) if geometry.side == "left" else tree


# -- writing -----------------------------------------------------------------------------
def _num(value):
    """Shortest text that reads back as the same double (so limits and masses are exact)."""
    value = float(value)
    return "0" if abs(value) < 1e-15 else repr(value)


def _fmt(values):
    return " ".join(_num(v) for v in values)


def tree_to_urdf(tree, comment=""):
    """URDF XML text of a :class:`Tree` (deterministic, so it can be committed and diffed)."""
    out = io.StringIO()
    out.write('<?xml version="1.0"?>\n')
    out.write("<!-- Generated by hand_ocp.model.urdf; do not edit by hand. -->\n")
    for line in comment.strip().splitlines():
        out.write(f"<!-- {line} -->\n")
    out.write(f'<robot name="{tree.name}">\n')
    for link in tree.links:
        if link.mass > 0:
            ixx, iyy, izz = link.inertia
            out.write(f'  <link name="{link.name}">\n    <inertial>\n')
            out.write(f'      <origin xyz="{_fmt(link.com)}" rpy="0 0 0"/>\n')
            out.write(f'      <mass value="{_num(link.mass)}"/>\n')
            out.write(f'      <inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" izz="{_num(izz)}"/>\n')
            out.write("    </inertial>\n  </link>\n")
        else:
            out.write(f'  <link name="{link.name}"/>\n')
    for j in tree.joints:
        out.write(f'  <joint name="{j.name}" type="{j.kind}">\n')
        out.write(f'    <parent link="{j.parent}"/>\n    <child link="{j.child}"/>\n')
        out.write(f'    <origin xyz="{_fmt(j.xyz)}" rpy="{_fmt(j.rpy)}"/>\n')
        if j.kind == "revolute":
            out.write(f'    <axis xyz="{_fmt(j.axis)}"/>\n')
            # effort and velocity are required by the URDF schema; hand_ocp does not use them
            out.write(f'    <limit lower="{_num(j.lower)}" upper="{_num(j.upper)}" effort="100" velocity="100"/>\n')
        out.write("  </joint>\n")
    out.write("</robot>\n")
    return out.getvalue()


def build(geometry=None, upper_limb=False):
    """Tree and URDF text of the 26-DoF hand or the 33-DoF upper limb.

    Parameters
    ----------
    geometry : HandGeometry, optional
        Default: Table 2.5, right hand.
    upper_limb : bool

    Returns
    -------
    tree : Tree
    text : str
    """
    geometry = HandGeometry.default() if geometry is None else geometry
    if upper_limb:
        tree = upper_limb_tree(geometry)
        comment = f"33-DoF {geometry.side} upper limb: de Leva (1996) arm segments + the 26-DoF hand."
    else:
        tree = hand_tree(geometry)
        comment = f"26-DoF {geometry.side} hand, thesis Table 2.4 D-H chains."
    return tree, tree_to_urdf(tree, comment=comment)


def hand26_urdf(geometry=None):
    """URDF text of the 26-DoF hand (default: Table 2.5, right hand)."""
    return build(geometry)[1]


def upper_limb33_urdf(geometry=None):
    """URDF text of the 33-DoF upper limb (default hand: Table 2.5, right)."""
    return build(geometry, upper_limb=True)[1]


def validate_urdf(text):
    """See :func:`hand_ocp.model.urdf_validation.validate_urdf`."""
    return urdf_validation.validate_urdf(text)


def complete_limits(text):
    """See :func:`hand_ocp.model.urdf_validation.complete_limits`."""
    return urdf_validation.complete_limits(text)


def write_urdf(text, path):
    """Validate and write URDF text atomically to ``path``."""
    validate_urdf(text)
    return write_text(path, text)
