"""Published numbers the model is built from, converted to SI once, here.

Every table is kept as printed (units of the source) next to the one conversion to SI
(metres, kilograms, kg·m², N·m, N·m·s/rad, radians) that the rest of the package uses.
Nothing outside this module converts a thesis table.

Sources
-------
* Thesis Table 2.5 -- anthropometric properties of the hand (radius, length, mass,
  inertia of every phalanx and metacarpal).
* Thesis Table 2.6 -- joint damping coefficients (Vignais & Marin 2014; Tkany 2018).
* Thesis Table 2.8 -- joint stiffness coefficients (thumb: Wu et al. 2009a, Vignais & Marin
  2014; fingers: Agarwal et al. 2013). The 2nd-3rd digit block of the printed table is
  shifted by one row; the index MCP, PIP and DIP F/E coefficients are the ones printed for
  the 4th-5th digits, and they are used for all four fingers (thesis footnote b).
* Buchholz, Armstrong & Goldstein (1992), "Anthropometric data for describing the
  kinematics of the human hand", Ergonomics 35(3):261-274, Table 4 (segment length
  coefficients x hand length) and Table 5 (joint-centre positions).
* de Leva (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
  J Biomech 29(9):1223-1230, Table 4 (male): upper arm, forearm and hand parameters of the
  33-DoF upper-limb variant.
"""

from __future__ import annotations

import math
from types import MappingProxyType

MM = 1e-3
G = 1e-3
G_CM2 = 1e-7  # g·cm² -> kg·m²
DEG = math.pi / 180.0
N_MM = 1e-3  # N·mm -> N·m
PER_DEG = 180.0 / math.pi  # 1/° -> 1/rad

DIGITS = ("thumb", "index", "middle", "ring", "little")

#: Thesis Table 2.5 as printed: r [mm], l [mm], m [g], I_x, I_y, I_z [g·cm²].
#: The thesis names the fifth digit "pinky"; hand_ocp calls it "little".
#: In Table 2.5 the axial moment (½ m r², Eq 2.30b) is the one printed as I_z.
TABLE_2_5_PRINTED = {
    ("thumb", "MC"): (10.3, 52.4, 18.5, 40.7218, 40.72180, 9.8161),
    ("thumb", "PP"): (10.3, 35.28, 12.5, 10.6234, 10.6234, 6.6115),
    ("thumb", "DP"): (10.3, 28.44, 10.0, 9.4372, 9.4372, 5.3297),
    ("index", "MC"): (9.9, 64.6, 20.9, 70.7716, 70.7716, 10.0128),
    ("index", "PP"): (9.9, 44.1, 14.2, 20.6548, 20.6548, 6.9121),
    ("index", "MP"): (9.1, 25.7, 7.0, 5.3136, 5.3136, 2.8749),
    ("index", "DP"): (8.2, 20.5, 4.6, 2.3683, 2.3683, 1.5402),
    ("middle", "MC"): (10.0, 64.4, 21.4, 70.9481, 70.9481, 10.0723),
    ("middle", "PP"): (10.0, 47.9, 15.9, 30.4447, 30.4447, 7.9722),
    ("middle", "MP"): (9.1, 30.6, 8.5, 8.3869, 8.3869, 3.5325),
    ("middle", "DP"): (8.3, 25.8, 5.8, 4.2387, 4.2387, 1.9900),
    ("ring", "MC"): (9.4, 56.7, 16.5, 40.7734, 40.7734, 7.2102),
    ("ring", "PP"): (9.4, 43.9, 12.8, 20.3348, 20.3348, 5.5890),
    ("ring", "MP"): (8.5, 29.7, 7.2, 6.5896, 6.5896, 2.6119),
    ("ring", "DP"): (7.7, 24.3, 4.8, 3.0592, 3.0592, 1.4200),
    ("little", "MC"): (8.3, 49.2, 11.2, 20.4420, 20.4420, 3.7965),
    ("little", "PP"): (8.3, 36.7, 8.3, 10.0768, 10.0768, 2.8323),
    ("little", "MP"): (7.6, 21.1, 4.1, 2.0997, 2.0997, 1.1853),
    ("little", "DP"): (7.0, 18.7, 3.1, 1.2695, 1.2695, 0.7491),
}


def _table_2_5_si():
    out = {}
    for key, (r, length, m, ix, iy, iz) in TABLE_2_5_PRINTED.items():
        out[key] = MappingProxyType(
            {
                "radius": r * MM,
                "length": length * MM,
                "mass": m * G,
                # transverse (I_x = I_y as printed) and axial (printed I_z) moments, kg·m²
                "inertia_transverse": ix * G_CM2,
                "inertia_transverse_2": iy * G_CM2,
                "inertia_axial": iz * G_CM2,
            }
        )
    return MappingProxyType(out)


#: Table 2.5 in SI: {(digit, segment): {radius [m], length [m], mass [kg], inertia_* [kg·m²]}}
TABLE_2_5 = _table_2_5_si()

#: Hand length that Table 2.5 corresponds to: its proximal and middle phalanges equal
#: Buchholz et al. (1992) Table 4 coefficients x 180 mm (within 0.1 mm).
TABLE_2_5_HAND_LENGTH = 0.180

#: Thesis Table 2.6 as printed, K_j [N·mm·s/°], keyed by (digit, dof).
TABLE_2_6_PRINTED = {
    ("thumb", "cmc_abd"): 0.262,
    ("thumb", "cmc_flex"): 0.262,
    ("thumb", "mcp_abd"): 0.175,
    ("thumb", "mcp_flex"): 0.175,
    ("thumb", "ip_ps"): 0.087,
    ("thumb", "ip_flex"): 0.087,
    **{(d, "mcp_abd"): 1.27 for d in ("index", "middle", "ring", "little")},
    **{(d, "mcp_flex"): 1.27 for d in ("index", "middle", "ring", "little")},
    **{(d, "pip_flex"): 0.419 for d in ("index", "middle", "ring", "little")},
    **{(d, "dip_flex"): 0.237 for d in ("index", "middle", "ring", "little")},
    **{(d, "cmc_abd"): 0.262 for d in ("ring", "little")},
    **{(d, "cmc_flex"): 0.262 for d in ("ring", "little")},
}

#: Table 2.6 in SI: K_j [N·m·s/rad].
TABLE_2_6 = MappingProxyType({k: v * N_MM * PER_DEG for k, v in TABLE_2_6_PRINTED.items()})

#: Thesis Table 2.8, thumb (linear model, Eq 2.33) as printed: (h_j [N·mm/°], q_j0 [°]).
TABLE_2_8_THUMB_PRINTED = {
    "cmc_abd": (2.618, 0.0),
    "cmc_flex": (2.618, 0.0),
    "mcp_abd": (1.745, 10.0),
    "mcp_flex": (1.745, 10.0),
    "ip_ps": (0.873, 5.0),
    "ip_flex": (0.873, 5.0),
}

#: Thesis Table 2.8, fingers (double exponential, Eq 2.32) as printed:
#: (A [N·mm], B [1/°], C [N·mm], D [1/°], E [°], F [°]). These are the rows printed under the
#: 4th-5th digits; the 2nd-3rd digit block of the printed table is shifted by one row.
TABLE_2_8_FINGER_PRINTED = {
    "mcp_flex": (1.01, 0.05, 3.39, 0.05, 70.96, 13.68),
    "pip_flex": (0.70, 0.05, 2.35, 0.05, 36.3, 23.31),
    "dip_flex": (0.31, 0.05, 1.04, 0.05, -10.99, 6.06),
}

#: Table 2.8 thumb in SI: {dof: (h [N·m/rad], q0 [rad])}.
TABLE_2_8_THUMB = MappingProxyType(
    {k: (h * N_MM * PER_DEG, q0 * DEG) for k, (h, q0) in TABLE_2_8_THUMB_PRINTED.items()}
)

#: Table 2.8 fingers in SI: {dof: (A [N·m], B [1/rad], C [N·m], D [1/rad], E [rad], F [rad])}.
TABLE_2_8_FINGER = MappingProxyType(
    {
        k: (a * N_MM, b * PER_DEG, c * N_MM, d * PER_DEG, e * DEG, f * DEG)
        for k, (a, b, c, d, e, f) in TABLE_2_8_FINGER_PRINTED.items()
    }
)

#: Buchholz et al. (1992) Table 4: segment length = coefficient x hand length.
#: Columns: (carpal+metacarpal link, proximal, middle, distal phalanx to tip); for the
#: thumb (CMC link, metacarpal, proximal phalanx, distal phalanx to tip).
BUCHHOLZ_1992_SEGMENT_LENGTH = MappingProxyType(
    {
        "thumb": (0.118, 0.251, 0.196, 0.158),
        "index": (0.463, 0.245, 0.143, 0.097),
        "middle": (0.446, 0.266, 0.170, 0.108),
        "ring": (0.421, 0.244, 0.165, 0.107),
        "little": (0.414, 0.204, 0.117, 0.093),
    }
)

#: Buchholz et al. (1992) Table 5: thumb CMC and finger MCP centres relative to the wrist
#: centre: (along the hand x hand length, across the hand x hand breadth, + toward the thumb).
BUCHHOLZ_1992_JOINT_POSITION = MappingProxyType(
    {
        "thumb": (0.073, 0.196),
        "index": (0.447, 0.251),
        "middle": (0.446, 0.000),
        "ring": (0.409, -0.206),
        "little": (0.368, -0.402),
    }
)

#: Hand breadth used when not measured, as a fraction of hand length (a choice: the
#: ratio of mean breadth to mean length of adult hands is 0.43-0.47).
DEFAULT_BREADTH_RATIO = 0.45

#: Body density of Eq 2.30a: 1.1 g/cm³ in kg/m³.
BODY_DENSITY = 1100.0

#: de Leva (1996) Table 4, males: mass fraction of body mass, segment length [m], centre of
#: mass from the proximal joint (fraction of length), radii of gyration (fraction of length)
#: about the sagittal, transverse and longitudinal axes.
DE_LEVA_1996_MALE = MappingProxyType(
    {
        "upper_arm": (0.0271, 0.2817, 0.5772, (0.285, 0.269, 0.158)),
        "forearm": (0.0162, 0.2689, 0.4574, (0.276, 0.265, 0.121)),
        "hand": (0.0061, 0.0862, 0.7900, (0.628, 0.513, 0.401)),
    }
)

#: Body mass of de Leva's (1996) male reference subject [kg].
DE_LEVA_1996_BODY_MASS = 73.0
