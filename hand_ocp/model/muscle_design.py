"""The default muscle geometry: 27 muscles as 47 paths (thesis Table 3.2), written as a file.

The geometry is designed once here, in anatomical terms, for the default right hand at
q = 0 and written to ``hand_ocp/data/muscles_default.toml`` (``make docs`` regenerates it with
:func:`write_default_file`; a test checks the committed file is current).
Points are stored scaled by their link's reference length so ``Hand.from_hand_length``
scales them.

Design rules
    Fingers (digits 2-5). Tendon locations at the MCP, PIP and DIP follow the An et al. (1979) normative
    model as tabulated for the middle finger (Synek et al. 2019 model files; the MCP UI sign fix
    applied): per joint and tendon, a point on the proximal bone and one on the distal bone, with their
    distances from the joint centre along the bones, dorsal/palmar and radial/ulnar offsets, all
    normalised. An et al. normalise by the middle phalanx; hand_ocp multiplies the normalised values by
    ``k_level x l_MP`` (the finger's medial phalanx), where the one factor per joint level (MCP, PIP,
    DIP) is chosen so that the *index* FDP moment arm at q = 0 equals Ketchum et al. (1978) (10.1, 9.8,
    6.5 mm); dorsal tendons (extensor mechanism) keep An's values x ``l_MP``, for which no measured
    moment arm is available here. Every other flexor moment arm (index FDS, and FDP/FDS of digits 3-5)
    then follows from An's profile and the bone lengths, and is checked against Ketchum in the tests.
    Flexors run through via points (the pulleys) and a moving joint pulley at each finger joint
    (:func:`joint_pulley_depth`: the moment arm stays at its q = 0 value over the range of motion);
    dorsal paths wrap a cylinder at each finger joint they cross (centred on the joint, along its F/E
    axis, radius 0.9 x the smaller dorsal offset of the two bounding points, passing dorsally when the
    joint flexes, Fig 3.16). Through the extensor mechanism each path carries the central-slip and band
    shares of Synek et al.'s (2019) identified model (:data:`CENTRAL_SLIP`, :func:`mechanism_points`).
    Extrinsic paths enter the hand at a carpal-tunnel point (flexors, 12 mm palmar) or an
    extensor-retinaculum point (extensors, 10 mm dorsal) fixed in {BH}; in the 33-DoF model they start
    on the humerus, ulna or radius (Table 3.2 origins) and cross the wrist.
    At the index MCP the radial offsets of FDP, FDS, the long extensors and the lumbrical are An's
    *index* values (:meth:`Designer.index_mcp_radial`), not the middle finger's.
    Interossei run from their metacarpal(s) through An's RI/UI points at the MCP to the proximal phalanx
    (the index's DI1 and PI1 from An's index table at Wu et al.'s 2008 scale); the palmar interossei,
    like the lumbricals (from the FDP tendon in the palm through An's LU point), go on through the
    extensor mechanism over the PIP and DIP (An et al. 1983 measure their PIP and DIP extension).
    Hypothenar muscles from the hamate/pisiform region of {BH} to the little finger.
    Thumb. No normative table is available here: offsets are hand_ocp choices in units of the thumb
    proximal phalanx length, FPL/FPB on the flexion side, EPL/EPB on the extension side (wrapping
    cylinders at MCP and IP), abductors on the palmar-abduction side, adductor heads from the capitate,
    the second and third metacarpals. AbPL inserts on the radial (extension) side of the first
    metacarpal's base; as the palmar tendon of the first dorsal compartment its extension offset (0.15)
    is about half EPB's. The thumb's base (its CMC centre) lies palmar of the finger MCP plane by
    MyoHand's proportion (``urdf.HandGeometry.default(thumb_depth="myohand")``), and the points
    near it are placed relative to that base. Fitted to Smutz et al. (1998): with the base palmar,
    the offsets toward adduction (negative ``abd``) of the FPB origins (-0.05, -0.2) and its
    metacarpal via point (-0.05 for FPB2), of EPL's carpal and first-metacarpal points (-0.3,
    -0.15) and of the AdP insertion (-0.13), and the extension offsets of EPL and EPB at the MCP
    (0.26/0.22 and 0.24/0.19), were chosen so that the CMC signs of their stated functions and the
    summed moment potentials of their Figure 2 come out (``validation.thumb_function_comparison``,
    ``thumb_potential_comparison``). Those tables are therefore the thumb's *fit*; its checks are
    the functional postures, the motions and the tip pinch against Mathiowetz et al. (1985).
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin

from hand_ocp.model import muscle_file, urdf
from hand_ocp.model.anthropometry import reference_lengths
from hand_ocp.model.muscle_parameters import MAX_STRESS, hill_parameters
from hand_ocp.model.tables import AN_1979_INDEX_PRINTED, KETCHUM_1978, SYNEK_2019_CENTRAL_SLIP_FRACTION, TABLE_2_5, WU_2008_INDEX_SCALE, an_1979_index_mcp_points, mechanism_points
from hand_ocp.model.tables import AN_1979_MIDDLE as AN_1979
from hand_ocp.musculotendon_paths import wrap_length
from hand_ocp.names import DIGIT_NUMBER, FINGERS

DEFAULT_FILE = Path(__file__).resolve().parents[1] / "data" / "muscles_default.toml"

#: Ketchum et al. (1978) index FDP moment arms at q = 0 that set the per-level scale, m.
KETCHUM_INDEX_FDP = {level: KETCHUM_1978[("FDP", "index", level.lower())] for level in ("MCP", "PIP", "DIP")}

LEVELS = ("MCP", "PIP", "DIP")
#: Tendons whose index-MCP radial offsets are An et al.'s (1979) index values (design -> table key).
INDEX_TABLE_TENDON = {"FDP": "FP", "FDS": "FS", "LE": "LE", "LU": "LU"}
#: bones on either side of each finger joint level
_BONES = {"MCP": ("metacarpal", "proximal"), "PIP": ("proximal", "medial"), "DIP": ("medial", "distal")}
WRAP_FACTOR = 0.9  # cylinder radius / smaller dorsal offset of the bounding points
#: Pulley via points of palmar tendons: distance from the joint centre along each bone as a
#: multiple of the moment arm, large enough that the tendon stays palmar of the joint axis
#: over the whole range of motion (2 m c cos(theta) + (c^2 - m^2) sin(theta) > 0 up to 90°,
#: 110° and 80° flexion at the MCP, PIP and DIP).
PULLEY_RATIO = {"MCP": 1.5, "PIP": 1.6, "DIP": 1.2}
PULLEY_DEGREE = 5  #: of the moving joint pulley's polynomial in the joint angle (:func:`joint_pulley_depth`)
#: The flexion joint at each finger level, and the link it moves (the pulley rides on its parent).
_FLEX_JOINT = {"MCP": ("mcp_flex", "mcp_abd_link", "proximal"), "PIP": ("pip_flex", "proximal", "medial"), "DIP": ("dip_flex", "medial", "distal")}


def joint_pulley_depth(half_angle, c, m):
    """Distance from the joint axis of the moving pulley on the joint's bisector, m.

    A palmar tendon leaves the proximal pulley at ``c`` proximal of the joint and ``m``
    palmar of the bone, and enters the distal one symmetrically. Held by two fixed pulleys
    only, its moment arm grows with flexion (the bowstring: to about 1.9 m at 110° for c =
    1.6 m). Passing also through a point on the bisector of the joint angle at the distance
    returned here, each half of the path has length ``c - m phi`` (``phi`` = half the joint
    angle), so the moment arm is exactly ``m`` at every angle (the annular pulleys and the
    volar plate keep the flexors' moment arms nearly constant: An et al. 1983's mean moment
    arms over the range are within 25 % of the near-neutral ones of Ketchum et al. 1978).
    The root is the one continuous with ``m`` at ``phi = 0`` on both sides.
    """
    s, co = np.sin(half_angle), np.cos(half_angle)
    disc = (c * c - m * m) * s * s + 2 * c * m * (s * co - half_angle) + (m * half_angle) ** 2
    return c * s + m * co - np.sign(half_angle) * np.sqrt(np.maximum(disc, 0.0))

ARM_BODIES = ("humerus", "ulna", "radius")
#: Central-slip share ``f`` of each tendon's force in the extensor mechanism (Synek et al. 2019,
#: identified): LE for the long extensors, LU the lumbricals, UI the palmar interossei; the rest
#: runs in the lateral band(s) over the PIP into the terminal tendon. One path carries the whole
#: force, so by virtual work it runs at ``f ES + (1 - f) band`` over the PIP, ``(1 - f) TE`` over the DIP.
CENTRAL_SLIP = {k: SYNEK_2019_CENTRAL_SLIP_FRACTION[k] for k in ("LE", "LU", "UI")}


def chord_moment_arm(proximal, distal):
    """Moment arm at q = 0 of a straight segment between An-style proximal/distal points (same units)."""
    (dp, yp, _), (dd, yd, _) = proximal, distal
    return abs(dp * yd + dd * yp) / math.hypot(dp + dd, yp - yd)


class Designer:
    """Design helpers on the default right hand at q = 0 ({BH} coordinates, metres).

    Parameters
    ----------
    model : pinocchio.Model
        The hand built from ``geometry`` (no muscles: the design needs none).
    geometry : hand_ocp.model.urdf.HandGeometry
    """

    def __init__(self, model, geometry):
        self.model = model
        data = model.createData()
        q0 = np.zeros(model.nq)
        pin.forwardKinematics(model, data, q0)
        pin.updateFramePlacements(model, data)
        self.T = {f.name: (data.oMf[i].rotation.copy(), data.oMf[i].translation.copy()) for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}
        self.seg = geometry.segments
        self.bt_R, self.bt_p = self.T["thumb_base"]
        self.u = {d: self.seg[(d, "MP")].length for d in FINGERS}
        self.u_thumb = self.seg[("thumb", "PP")].length
        self.u_index_default = TABLE_2_5[("index", "MP")]["length"]  # the hand Wu et al.'s scale is for
        mcp_index = self.joint("index", "MCP")
        self.k = {}
        for level in LEVELS:
            m = chord_moment_arm(*AN_1979[level]["FDP"])
            self.k[level] = KETCHUM_INDEX_FDP[level] / (m * self.u["index"])
        self.wrist_x = -(0.446 * geometry.hand_length - self.seg[("middle", "MC")].length)
        self.ray_y = {d: mcp_index[1] if d == "index" else self.joint(d, "MCP")[1] for d in FINGERS}
        self.reference = reference_lengths(geometry)

    # -- coordinates ---------------------------------------------------------------------
    def joint(self, digit, level):
        """{BH} position of a joint centre at q = 0."""
        frame = {
            ("thumb", "CMC"): "thumb_base", ("thumb", "MCP"): "thumb_mcp_abd_link", ("thumb", "IP"): "thumb_ip_ps_link",
            ("thumb", "tip"): "thumb_tip",
        }.get((digit, level))  # fmt: skip
        if frame is None:
            frame = {
                "CMC": f"{digit}_cmc_abd_link" if digit in ("ring", "little") else f"{digit}_metacarpal",
                "MCP": f"{digit}_mcp_abd_link",
                "PIP": f"{digit}_medial",
                "DIP": f"{digit}_distal",
                "tip": f"{digit}_tip",
            }[level]
        return self.T[frame][1].copy()

    def finger(self, digit, level, along, dorsal, radial):
        """{BH} point: ``along`` distal of the joint, ``dorsal`` (+) / palmar (-), ``radial`` (+), m."""
        return self.joint(digit, level) + np.array([along, radial, dorsal])

    def thumb(self, level, along, flex, abd):
        """{BH} point near a thumb joint, in {BT} terms: along the thumb, toward the flexion
        side (+z of {BT}) and toward palmar abduction (-y of {BT}), m."""
        J = self.bt_R.T @ (self.joint("thumb", level) - self.bt_p)
        return self.bt_p + self.bt_R @ (J + np.array([along, -abd, flex]))

    def local(self, body, p_bh):
        R, p = self.T[body]
        return R.T @ (np.asarray(p_bh) - p)

    def point(self, body, p_bh):
        """A file point: scaled by the link's reference length."""
        return {"body": body, "scaled": self.local(body, p_bh) / self.reference[body]}

    def an_points(self, digit, level, tendon, radial_shift=0.0, table=None, scale=None):
        """The two An et al. points of ``tendon`` at a finger joint, as file points.

        Palmar tendons (``y < 0`` at both points) become pulley points: both at An's
        neutral moment arm ``m`` (the chord of An's two points), ``PULLEY_RATIO x m`` from the
        joint along each bone, with An's radial offsets, and a moving joint pulley between
        them that holds the moment arm at ``m`` over the range of motion
        (:meth:`joint_pulley`). Dorsal tendons keep An's points. Index MCP radial offsets:
        :meth:`index_mcp_radial`.
        """
        (dp, yp, zp), (dd, yd, zd) = AN_1979[level][tendon] if table is None else table
        # the per-level Ketchum scale k applies to palmar tendons; dorsal ones keep An x l_MP
        s = self.u[digit] * (self.k[level] if yp < 0 or yd < 0 else 1.0) if scale is None else scale
        if digit == "index" and level == "MCP" and tendon in INDEX_TABLE_TENDON:
            zp, zd = (z / s for z in self.index_mcp_radial(tendon))
        if yp < 0 and yd < 0:
            m = chord_moment_arm((dp, yp, zp), (dd, yd, zd))
            dp = dd = PULLEY_RATIO[level] * m
            yp = yd = -m
        prox, dist = _BONES[level]
        ends = [
            self.point(f"{digit}_{prox}", self.finger(digit, level, -dp * s, yp * s, zp * s + radial_shift)),
            self.point(f"{digit}_{dist}", self.finger(digit, level, dd * s, yd * s, zd * s + radial_shift)),
        ]
        if yp < 0 and yd < 0:
            ends.insert(1, self.joint_pulley(digit, level, dp * s, m * s, 0.5 * (zp + zd) * s + radial_shift))
        return ends

    def index_mcp_radial(self, tendon):
        """Radial (+) / ulnar (-) offsets of ``tendon`` at the index MCP (proximal, distal
        point), m: An et al.'s (1979) index table at Wu et al.'s (2008) scale, scaled with the hand."""
        _, (zp, zd) = AN_1979_INDEX_PRINTED[("mcp", INDEX_TABLE_TENDON[tendon])]
        scale = WU_2008_INDEX_SCALE["mcp"] * self.u["index"] / self.u_index_default
        return zp * scale, zd * scale

    def joint_pulley(self, digit, level, c, m, radial):
        """The moving point on the bisector of a finger joint (:func:`joint_pulley_depth`), as a
        file point on the joint's parent link with a degree-``PULLEY_DEGREE`` polynomial fitted
        over the joint's range of motion."""
        name, parent, child = (f"{digit}_{x}" for x in _FLEX_JOINT[level])
        joint = self.model.joints[self.model.getJointId(name)]
        lo, hi = self.model.lowerPositionLimit[joint.idx_q], self.model.upperPositionLimit[joint.idx_q]
        data, q = self.model.createData(), np.zeros(self.model.nq)
        q[joint.idx_q] = 1.0
        pin.framesForwardKinematics(self.model, data, q)
        axis = pin.log3(data.oMf[self.model.getFrameId(child)].rotation @ self.T[child][0].T)  # world axis of a +1 rad turn
        theta = np.linspace(lo, hi, 201)
        world = [self.finger(digit, level, 0.0, 0.0, radial) + joint_pulley_depth(t / 2, c, m) * (pin.exp3(axis * t / 2) @ np.array([0.0, 0.0, -1.0])) for t in theta]
        local = np.array([self.local(parent, w) for w in world])
        powers = np.column_stack([theta**k for k in range(1, PULLEY_DEGREE + 1)])
        coefficients = np.linalg.lstsq(powers, local - self.local(parent, self.finger(digit, level, 0.0, -m, radial)), rcond=None)[0]
        point = self.point(parent, self.finger(digit, level, 0.0, -m, radial))
        point["moving"] = {"joint": name, "scaled": coefficients / self.reference[parent]}
        return point

    def dorsal_cylinder(self, digit, level, tendon, segment, table=None):
        """Obstacle dict for a dorsal wrap at a finger joint (sense fixed later)."""
        s = self.u[digit]  # dorsal tendons: An et al. x l_MP (see an_points)
        (_, yp, _), (_, yd, _) = AN_1979[level][tendon] if table is None else table
        # at the MCP the cylinder rides on the Ab/Ad link, so its axis is the F/E axis in any abduction
        body = f"{digit}_mcp_abd_link" if level == "MCP" else f"{digit}_{_BONES[level][0]}"
        return self._cylinder(body, self.joint(digit, level), np.array([0.0, 1.0, 0.0]), WRAP_FACTOR * min(abs(yp), abs(yd)) * s, segment)

    def _cylinder(self, body, centre_bh, axis_bh, radius, segment):
        R, _ = self.T[body]
        L = self.reference[body]
        return {
            "segment": segment,
            "body": body,
            "centre_scaled": self.local(body, centre_bh) / L,
            "axis": R.T @ axis_bh,
            "radius_scaled": radius / L,
        }

    def thumb_cylinder(self, level, offset, segment):
        body = {"MCP": "thumb_mcp_abd_link", "IP": "thumb_ip_ps_link"}[level]
        return self._cylinder(body, self.joint("thumb", level), self.bt_R @ np.array([0.0, 1.0, 0.0]), WRAP_FACTOR * offset * self.u_thumb, segment)

    def hand_base(self, p_bh):
        return self.point("hand_base", p_bh)


# -- the 47 paths ------------------------------------------------------------------------
def _arm(body, xyz):
    return {"body": body, "position": np.asarray(xyz, float)}


#: Forearm/humerus part of the extrinsic paths (33-DoF model only), m in the link frames.
#: Link axes at q = 0: x anterior (radial), y medial (palmar), z up.
ARM_POINTS = {
    "FDS": [_arm("humerus", (0.0, 0.030, -0.270)), _arm("radius", (0.0, 0.012, -0.240))],
    "FDP": [_arm("ulna", (-0.005, 0.010, -0.070)), _arm("radius", (0.0, 0.012, -0.245))],
    "EDC": [_arm("humerus", (0.0, -0.030, -0.275)), _arm("radius", (0.0, -0.012, -0.245))],
    "EIP": [_arm("ulna", (-0.005, -0.010, -0.180)), _arm("radius", (-0.003, -0.012, -0.250))],
    "EDM": [_arm("humerus", (0.0, -0.030, -0.275)), _arm("radius", (-0.008, -0.012, -0.245))],
    "FPL": [_arm("radius", (0.008, 0.008, -0.090)), _arm("radius", (0.008, 0.012, -0.245))],
    "EPL": [_arm("ulna", (-0.005, -0.010, -0.120)), _arm("radius", (0.004, -0.013, -0.250))],
    "EPB": [_arm("radius", (0.006, -0.006, -0.170)), _arm("radius", (0.014, -0.006, -0.245))],
    "AbPL": [_arm("ulna", (0.0, -0.008, -0.110)), _arm("radius", (0.015, 0.0, -0.240))],
}


def _finger_extensor(D, digit, name, muscle, radial_shift=0.0, wrist_y=None):
    wrist_y = 0.6 * D.ray_y[digit] if wrist_y is None else wrist_y
    points = list(ARM_POINTS[muscle]) + [D.hand_base((D.wrist_x, wrist_y, 0.010))]
    n0 = len(points)
    pip, dip = mechanism_points("PIP", CENTRAL_SLIP["LE"], ("RB", "UB")), mechanism_points("DIP", CENTRAL_SLIP["LE"], ())
    points += D.an_points(digit, "MCP", "LE", radial_shift) + D.an_points(digit, "PIP", "ES", radial_shift, table=pip) + D.an_points(digit, "DIP", "TE", radial_shift, table=dip)
    obstacles = [
        D.dorsal_cylinder(digit, "MCP", "LE", n0),
        D.dorsal_cylinder(digit, "PIP", "ES", n0 + 2, table=pip),
        D.dorsal_cylinder(digit, "DIP", "TE", n0 + 4, table=dip),
    ]
    return {"name": name, "muscle": muscle, "role": "extensor", "points": points, "obstacles": obstacles}


def _extrinsic_finger_paths(D):
    """FDP, FDS, EDC of digits 2-5, EIP and EDM."""
    paths = []
    for digit in FINGERS:
        n = DIGIT_NUMBER[digit]
        wrist_f = D.hand_base((D.wrist_x, 0.4 * D.ray_y[digit], -0.012))
        fdp = list(ARM_POINTS["FDP"]) + [wrist_f]
        for level in LEVELS:
            fdp += D.an_points(digit, level, "FDP")
        paths.append({"name": f"FDP{n}", "muscle": "FDP", "role": "flexor", "points": fdp})
        fds = list(ARM_POINTS["FDS"]) + [wrist_f] + D.an_points(digit, "MCP", "FDS") + D.an_points(digit, "PIP", "FDS")
        paths.append({"name": f"FDS{n}", "muscle": "FDS", "role": "flexor", "points": fds})
    for digit in FINGERS:
        paths.append(_finger_extensor(D, digit, f"EDC{DIGIT_NUMBER[digit]}", "EDC"))
    ulnar_shift = -0.05 * D.u["index"]
    paths.append(_finger_extensor(D, "index", "EIP", "EIP", ulnar_shift, wrist_y=0.3 * D.ray_y["index"]))
    paths.append(_finger_extensor(D, "little", "EDM", "EDM", -0.05 * D.u["little"], wrist_y=0.8 * D.ray_y["little"]))
    return paths


def _interossei(D):
    """The 11 interosseous paths from their metacarpal(s) through An's RI/UI points."""
    paths = []
    # interossei: (name, muscle, origin digit, origin side (+1 radial, -1 ulnar), insertion digit, An point)
    interossei = (
        ("DI1-T", "DI1", "thumb", 0, "index", "RI"),
        ("DI1-I", "DI1", "index", 1, "index", "RI"),
        ("DI2-I", "DI2", "index", -1, "middle", "RI"),
        ("DI2-M", "DI2", "middle", 1, "middle", "RI"),
        ("DI3-M", "DI3", "middle", -1, "middle", "UI"),
        ("DI3-R", "DI3", "ring", 1, "middle", "UI"),
        ("DI4-R", "DI4", "ring", -1, "ring", "UI"),
        ("DI4-P", "DI4", "little", 1, "ring", "UI"),
        ("PI1", "PI1", "index", -1, "index", "UI"),
        ("PI2", "PI2", "ring", 1, "ring", "RI"),
        ("PI3", "PI3", "little", 1, "little", "RI"),
    )
    for name, muscle, origin, side, insertion, tendon in interossei:
        if origin == "thumb":
            l_mc = D.seg[("thumb", "MC")].length
            first = D.point("thumb_metacarpal", D.thumb("CMC", 0.5 * l_mc, 0.25 * D.u_thumb, -0.2 * D.u_thumb))
        else:
            mc = D.seg[(origin, "MC")].length
            shaft = D.joint(origin, "MCP") + np.array([-0.45 * mc, side * 0.35 * D.u[origin], -0.15 * D.u[origin]])
            first = D.point(f"{origin}_metacarpal", shaft)
        index = insertion == "index"  # the index's own interossei: An et al. 1979's index table at Wu et al. 2008's scale
        points = D.an_points(insertion, "MCP", tendon, table=an_1979_index_mcp_points(tendon) if index else None,
                             scale=WU_2008_INDEX_SCALE["mcp"] * D.u["index"] / D.u_index_default if index else None)  # fmt: skip
        path = {"name": name, "muscle": muscle, "role": "intrinsic", "points": [first] + points}
        if muscle.startswith("PI"):  # the palmar interossei insert into the extensor expansion: on over the PIP and DIP
            band, side = ("UB", -1.0) if tendon == "UI" else ("RB", 1.0)
            pip = 1 + len(points)
            at_pip, at_dip = mechanism_points("PIP", CENTRAL_SLIP["UI"], (band,)), mechanism_points("DIP", CENTRAL_SLIP["UI"], ())
            path["points"] += D.an_points(insertion, "PIP", band, table=at_pip) + D.an_points(insertion, "DIP", "TE", side * 0.1 * D.u[insertion], table=at_dip)
            path["obstacles"] = [D.dorsal_cylinder(insertion, "PIP", band, pip, table=at_pip), D.dorsal_cylinder(insertion, "DIP", "TE", pip + 2, table=at_dip)]
        paths.append(path)
    return paths


def _lumbricals(D):
    """The 6 lumbrical paths: FDP tendon in the palm, LU point, radial band, terminal tendon."""
    paths = []
    # lumbricals: (name, muscle, origin digit (FDP tendon), origin side shift, insertion digit)
    lumbricals = (
        ("LU1", "LU1", "index", 0.0, "index"),
        ("LU2", "LU2", "middle", 0.0, "middle"),
        ("LU3-M", "LU3", "middle", -1.0, "ring"),
        ("LU3-R", "LU3", "ring", 1.0, "ring"),
        ("LU4-R", "LU4", "ring", -1.0, "little"),
        ("LU4-P", "LU4", "little", 1.0, "little"),
    )
    for name, muscle, origin, shift, insertion in lumbricals:
        mc = D.seg[(origin, "MC")].length
        s = D.k["MCP"] * D.u[origin]
        tendon = D.joint(origin, "MCP") + np.array([-0.4 * mc, shift * 0.25 * s, -0.55 * s])
        points = [D.point(f"{origin}_metacarpal", tendon)]
        mcp = D.an_points(insertion, "MCP", "LU")
        at_pip, at_dip = mechanism_points("PIP", CENTRAL_SLIP["LU"], ("RB",)), mechanism_points("DIP", CENTRAL_SLIP["LU"], ())
        points += mcp + D.an_points(insertion, "PIP", "RB", table=at_pip) + D.an_points(insertion, "DIP", "TE", 0.1 * D.u[insertion], table=at_dip)
        first_pip = 1 + len(mcp)  # the segment from the first PIP point on wraps the PIP, and so on
        obstacles = [D.dorsal_cylinder(insertion, "PIP", "RB", first_pip, table=at_pip), D.dorsal_cylinder(insertion, "DIP", "TE", first_pip + 2, table=at_dip)]
        paths.append({"name": name, "muscle": muscle, "role": "intrinsic", "points": points, "obstacles": obstacles})
    return paths


def _hypothenar(D):
    """FDM, AbDM and ODM."""
    paths = []
    # hypothenar
    u5, s5 = D.u["little"], D.k["MCP"] * D.u["little"]
    hamate = (0.004, 0.5 * (D.ray_y["ring"] + D.ray_y["little"]), -0.012)
    pisiform = (D.wrist_x * 0.6, D.ray_y["little"] - 0.002, -0.008)
    paths.append({"name": "FDM", "muscle": "FDM", "role": "flexor", "points": [
        D.hand_base(hamate),
        # pulley points (see PULLEY_RATIO) at a 0.3 s moment arm
        D.point("little_metacarpal", D.finger("little", "MCP", -0.45 * s5, -0.3 * s5, -0.15 * s5)),
        D.point("little_proximal", D.finger("little", "MCP", 0.45 * s5, -0.3 * s5, -0.2 * s5)),
    ]})  # fmt: skip
    paths.append({"name": "AbDM", "muscle": "AbDM", "role": "intrinsic", "points": [
        D.hand_base(pisiform),
        D.point("little_metacarpal", D.finger("little", "MCP", -0.35 * s5, -0.15 * s5, -0.5 * s5)),
        D.point("little_proximal", D.finger("little", "MCP", 0.15 * s5, -0.02 * s5, -0.45 * s5)),
    ]})  # fmt: skip
    l_mc5 = D.seg[("little", "MC")].length
    paths.append({"name": "ODM", "muscle": "ODM", "role": "intrinsic", "points": [
        D.hand_base(hamate),
        D.point("little_metacarpal", D.joint("little", "CMC") + np.array([0.6 * l_mc5, -0.35 * u5, -0.3 * u5])),
    ]})  # fmt: skip
    return paths


def _thumb_paths(D):
    """The 13 thumb paths (extrinsics enter at the wrist; intrinsics from the carpus)."""
    paths = []
    # thumb
    u = D.u_thumb
    l_mc1 = D.seg[("thumb", "MC")].length
    T = D.thumb
    mc, pp, dp = "thumb_metacarpal", "thumb_proximal", "thumb_distal"
    # thumb extrinsics enter the hand through the carpal tunnel (FPL), Lister's tubercle (EPL)
    # and the first dorsal compartment (EPB, AbPL) at the wrist
    tunnel = D.hand_base((D.wrist_x, 0.010, -0.012))
    lister = D.hand_base((D.wrist_x, 0.008, 0.010))
    first_compartment = D.hand_base((D.wrist_x, 0.020, 0.0))
    paths.append({"name": "FPL", "muscle": "FPL", "role": "flexor", "points": list(ARM_POINTS["FPL"]) + [
        tunnel, D.hand_base(T("CMC", -0.45 * u, 0.35 * u, 0.0)),
        D.point(mc, T("CMC", 0.3 * u, 0.3 * u, 0.0)), D.point(mc, T("MCP", -0.3 * u, 0.28 * u, 0.0)),
        D.point(pp, T("MCP", 0.2 * u, 0.25 * u, 0.0)), D.point(pp, T("IP", -0.3 * u, 0.22 * u, 0.0)),
        D.point(dp, T("IP", 0.25 * u, 0.18 * u, 0.0)),
    ]})  # fmt: skip
    for name, origin_abd, via_abd in (("FPB1", -0.05, 0.0), ("FPB2", -0.2, -0.05)):
        paths.append({"name": name, "muscle": "FPB", "role": "flexor", "points": [
            D.hand_base(T("CMC", 0.0, 0.45 * u, origin_abd * u)),
            D.point(mc, T("MCP", -0.25 * u, 0.3 * u, via_abd * u)),
            D.point(pp, T("MCP", 0.15 * u, 0.25 * u, via_abd * u)),
        ]})  # fmt: skip
    arm = ARM_POINTS["EPL"]
    epl = list(arm) + [
        lister, D.hand_base(T("CMC", -0.45 * u, -0.3 * u, -0.3 * u)),
        D.point(mc, T("CMC", 0.3 * u, -0.3 * u, -0.15 * u)), D.point(mc, T("MCP", -0.1 * u, -0.26 * u, 0.0)),
        D.point(pp, T("MCP", 0.1 * u, -0.22 * u, 0.0)), D.point(pp, T("IP", -0.05 * u, -0.2 * u, 0.0)),
        D.point(dp, T("IP", 0.1 * u, -0.18 * u, 0.0)),
    ]  # fmt: skip
    n0 = len(arm) + 3
    paths.append({"name": "EPL", "muscle": "EPL", "role": "extensor", "points": epl,
                  "obstacles": [D.thumb_cylinder("MCP", 0.25, n0), D.thumb_cylinder("IP", 0.18, n0 + 2)]})  # fmt: skip
    arm = ARM_POINTS["EPB"]
    epb = list(arm) + [
        first_compartment, D.hand_base(T("CMC", -0.45 * u, -0.2 * u, 0.2 * u)),
        D.point(mc, T("CMC", 0.3 * u, -0.25 * u, 0.12 * u)), D.point(mc, T("MCP", -0.1 * u, -0.24 * u, 0.08 * u)),
        D.point(pp, T("MCP", 0.1 * u, -0.19 * u, 0.05 * u)),
    ]  # fmt: skip
    paths.append({"name": "EPB", "muscle": "EPB", "role": "extensor", "points": epb,
                  "obstacles": [D.thumb_cylinder("MCP", 0.22, len(arm) + 3)]})  # fmt: skip
    paths.append({"name": "AbPL", "muscle": "AbPL", "role": "intrinsic", "points": list(ARM_POINTS["AbPL"]) + [
        first_compartment, D.hand_base(T("CMC", -0.45 * u, -0.15 * u, 0.35 * u)), D.point(mc, T("CMC", 0.15 * u, -0.15 * u, 0.3 * u)),
    ]})  # fmt: skip
    for name, origin in (("AbPB1", (0.0, 0.15, 0.45)), ("AbPB2", (0.1, 0.3, 0.4))):
        paths.append({"name": name, "muscle": "AbPB", "role": "intrinsic", "points": [
            D.hand_base(T("CMC", origin[0] * u, origin[1] * u, origin[2] * u)),
            D.point(mc, T("MCP", -0.25 * u, 0.1 * u, 0.35 * u)),
            D.point(pp, T("MCP", 0.15 * u, 0.05 * u, 0.3 * u)),
        ]})  # fmt: skip
    insertion = D.point(pp, T("MCP", 0.15 * u, 0.2 * u, -0.13 * u))
    l_mc3 = D.seg[("middle", "MC")].length
    adductor_origins = (
        ("AdPt", D.point("middle_metacarpal", (0.45 * l_mc3, 0.0, -0.008))),
        ("AdPo1", D.hand_base((0.002, 0.004, -0.012))),
        ("AdPo2", D.point("index_metacarpal", (0.008, D.ray_y["index"], -0.010))),
        ("AdPo3", D.point("middle_metacarpal", (0.015, 0.0, -0.010))),
    )
    for name, origin in adductor_origins:
        paths.append({"name": name, "muscle": "AdP", "role": "intrinsic", "points": [origin, insertion]})
    paths.append({"name": "OP", "muscle": "OP", "role": "intrinsic", "points": [
        D.hand_base(T("CMC", 0.0, 0.35 * u, 0.3 * u)), D.point(mc, T("CMC", 0.6 * l_mc1, 0.1 * u, 0.3 * u)),
    ]})  # fmt: skip
    return paths


def design_paths(model, geometry):
    """The 47 default paths, as file dictionaries in Table 3.2 order.

    Parameters
    ----------
    model : pinocchio.Model
        The skeleton built from ``geometry`` (the default right hand).
    geometry : hand_ocp.model.urdf.HandGeometry
    """
    D = Designer(model, geometry)
    paths = _extrinsic_finger_paths(D) + _interossei(D) + _lumbricals(D) + _hypothenar(D) + _thumb_paths(D)
    _choose_wrap_senses(D, paths)
    hill_parameters(paths)
    return _table_3_2_order(paths)


TABLE_3_2_ORDER = (
    "FDS2", "FDS3", "FDS4", "FDS5", "FDP2", "FDP3", "FDP4", "FDP5", "EDC2", "EDC3", "EDC4", "EDC5", "EIP", "EDM",
    "DI1-T", "DI1-I", "DI2-I", "DI2-M", "DI3-M", "DI3-R", "DI4-R", "DI4-P", "PI1", "PI2", "PI3",
    "LU1", "LU2", "LU3-M", "LU3-R", "LU4-R", "LU4-P", "FDM", "AbDM", "ODM",
    "FPL", "FPB1", "FPB2", "EPL", "EPB", "AbPL", "AbPB1", "AbPB2", "AdPt", "AdPo1", "AdPo2", "AdPo3", "OP",
)  # fmt: skip


def _table_3_2_order(paths):
    by_name = {p["name"]: p for p in paths}
    return [by_name[n] for n in TABLE_3_2_ORDER]


def _world_point(D, placements, point):
    R, p = placements[point["body"]]
    return p + R @ (np.asarray(point["scaled"]) * D.reference[point["body"]])


def _choose_wrap_senses(D, paths):
    """Give each cylinder the sense whose wrapped route is the shorter one when its joint
    is flexed by 60° (the dorsal route for an extensor)."""
    model = D.model
    data = model.createData()
    for path in paths:
        for ob in path.get("obstacles", []):
            a, b = path["points"][ob["segment"]], path["points"][ob["segment"] + 1]
            # flex every DoF between the two links by 60° (the joint the cylinder sits at)
            support_a = set(model.supports[model.frames[model.getFrameId(a["body"])].parentJoint])
            support_b = set(model.supports[model.frames[model.getFrameId(b["body"])].parentJoint])
            q = np.zeros(model.nq)
            for j in support_a ^ support_b:
                if model.names[j].endswith("_flex"):
                    q[model.joints[j].idx_q] = math.radians(60)
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            placements = {f.name: (data.oMf[i].rotation, data.oMf[i].translation) for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}
            A, B = _world_point(D, placements, a), _world_point(D, placements, b)
            R, p = placements[ob["body"]]
            L = D.reference[ob["body"]]
            centre = np.asarray(ob["centre_scaled"]) * L
            axis = np.asarray(ob["axis"]) / np.linalg.norm(ob["axis"])
            helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
            x = np.cross(helper, axis)
            x /= np.linalg.norm(x)
            RO = np.column_stack([x, np.cross(axis, x), axis])
            to_O = lambda X: RO.T @ (R.T @ (X - p) - centre)  # noqa: E731
            best = None
            for sign in (1.0, -1.0):
                r = sign * abs(ob["radius_scaled"]) * L
                length, flag = (float(v) for v in ca.evalf(ca.vertcat(*wrap_length(ca.DM(to_O(A)), ca.DM(to_O(B)), r))).full().ravel())
                if flag == 1 and (best is None or length < best[0]):
                    best = (length, sign)
            if best is None:
                raise RuntimeError(f"{path['name']}: the cylinder of segment {ob['segment']} is not wrapped at 60° flexion")
            ob["radius_scaled"] = best[1] * abs(ob["radius_scaled"])


HEADER = """hand_ocp default muscle geometry: 27 muscles as 47 musculotendon paths (thesis Table 3.2).
Generated by `make docs` (hand_ocp.model.muscle_design; design rules in hand_ocp/model/muscle_design.py).
Units: SI. Points are 'scaled' by their link's reference length (bone length; third
metacarpal for hand_base; thumb metacarpal for thumb_base), so the file scales with the hand.
Sources: An et al. (1979) J Biomech 12:775-788 normative tendon locations (middle finger as
tabulated in Synek et al. 2019 PeerJ 7:e7470, scaled per joint level so the index FDP matches
Ketchum et al. (1978) J Hand Surg 3:571-578; index radial offsets and interossei from An's index
table at Wu et al.'s 2008 scale); origins and insertions after Lippert (2011), thesis Table 3.2.
Palmar finger tendons pass a moving joint pulley (a 'moving' point) holding their q = 0 moment
arm; extensor-mechanism shares: Synek et al.'s (2019) identified central-slip fractions.
Points on humerus/ulna/radius are used by the 33-DoF model only.
Hill parameters: PCSA and optimal fibre length per path with their sources (each [paths.hill]
table); max_stress is S of Eq 3.22 (see hand_ocp/model/muscle_parameters.py for the choice)."""


def default_file_text():
    """Text of the default muscle file, designed on the default right hand.

    Needs only the skeleton (the URDF of :meth:`HandGeometry.default`), never a loadable
    muscle file, so a broken default file can always be regenerated.
    """
    geometry = urdf.HandGeometry.default()
    _, text = urdf.build(geometry)
    paths = design_paths(pin.buildModelFromXML(text), geometry)
    for p in paths:
        for pt in p["points"]:
            if "position" in pt:
                pt["position"] = [float(v) for v in pt["position"]]
    return muscle_file.dumps(paths, header=HEADER, optional_bodies=ARM_BODIES, max_stress=MAX_STRESS)


def write_default_file(path=DEFAULT_FILE):
    """Regenerate the default muscle file (``make docs``); returns its path."""
    return muscle_file.write(default_file_text(), path)
