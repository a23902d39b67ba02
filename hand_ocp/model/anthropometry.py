"""Segment lengths, radii, masses and inertias of the hand (thesis §2.2.2 A, Table 2.5, Eq 2.30).

Two sources of anthropometry:

* :func:`table_2_5_segments` -- the thesis' Table 2.5 exactly (the default hand). It
  corresponds to a hand length of 180 mm.
* :func:`scaled_segments` -- any hand length ``HL``: bone lengths from Buchholz, Armstrong &
  Goldstein (1992) Table 4 (``coefficient x HL``), masses and inertias from the uniform
  cylinder of Eq 2.30 with rho = 1.1 g/cm³.

Bone lengths of :func:`scaled_segments`
    Phalanges (all digits): Buchholz et al. (1992) Table 4 coefficients x HL. Metacarpals:
    Buchholz's first link spans the wrist centre to the MCP (carpus included) and is not the
    CMC-MCP bone of Table 2.5, so the metacarpal lengths (and all radii, which Buchholz does
    not give) are those of Table 2.5 scaled by ``HL / 180 mm``. Note that Table 2.5's finger
    distal phalanges are 14-33 % longer than Buchholz x 180 mm; a scaled hand therefore
    differs from the default one in its distal phalanges even at HL = 180 mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hand_ocp.model import tables
from hand_ocp.names import FINGERS, SEGMENT_LINK

#: Segments of each digit, proximal to distal. Thumb has no medial phalanx.
DIGIT_SEGMENTS = {
    "thumb": ("MC", "PP", "DP"),
    "index": ("MC", "PP", "MP", "DP"),
    "middle": ("MC", "PP", "MP", "DP"),
    "ring": ("MC", "PP", "MP", "DP"),
    "little": ("MC", "PP", "MP", "DP"),
}


@dataclass(frozen=True)
class Segment:
    """One bone modelled as a rigid cylinder with its centre of mass at mid-length.

    Attributes
    ----------
    digit, name : str
        Digit ("thumb" ... "little") and segment ("MC", "PP", "MP", "DP").
    radius, length : float
        Cylinder radius and bone length, m.
    mass : float
        kg.
    inertia_axial, inertia_transverse : float
        Principal moments about the long axis and about any transverse axis through the
        centre of mass, kg·m² (Eq 2.30b).
    """

    digit: str
    name: str
    radius: float
    length: float
    mass: float
    inertia_axial: float
    inertia_transverse: float


def cylinder_mass_inertia(radius, length, density=tables.BODY_DENSITY):
    """Mass and principal inertias of a uniform cylinder (Eq 2.30).

    Parameters
    ----------
    radius, length : float
        m.
    density : float, optional
        kg/m³; default 1100 (1.1 g/cm³, Eq 2.30a).

    Returns
    -------
    mass : float
        kg, ``rho * pi * r**2 * l`` (Eq 2.30a).
    inertia_axial : float
        kg·m², ``m r**2 / 2`` (Eq 2.30b, first entry).
    inertia_transverse : float
        kg·m², ``m (3 r**2 + l**2) / 12`` (Eq 2.30b, second and third entries).
    """
    if radius <= 0 or length <= 0 or not np.isfinite(radius * length):
        raise ValueError(f"cylinder radius and length must be positive, got r={radius}, l={length}")
    mass = density * np.pi * radius**2 * length
    return mass, 0.5 * mass * radius**2, mass * (3 * radius**2 + length**2) / 12.0


def table_2_5_segments():
    """The default hand's bones: thesis Table 2.5 exactly.

    Returns
    -------
    dict
        ``{(digit, segment): Segment}`` in SI units.
    """
    out = {}
    for (digit, name), row in tables.TABLE_2_5.items():
        out[(digit, name)] = Segment(
            digit=digit,
            name=name,
            radius=row["radius"],
            length=row["length"],
            mass=row["mass"],
            inertia_axial=row["inertia_axial"],
            inertia_transverse=row["inertia_transverse"],
        )
    return out


def buchholz_bone_length(digit, segment, hand_length):
    """Bone length for a hand length, Buchholz et al. (1992) Table 4 (see module notes).

    Parameters
    ----------
    digit : str
    segment : {"MC", "PP", "MP", "DP"}
    hand_length : float
        Distal wrist crease to the tip of the middle finger, m.

    Returns
    -------
    float
        m.
    """
    if segment == "MC":
        return tables.TABLE_2_5[(digit, "MC")]["length"] * hand_length / tables.TABLE_2_5_HAND_LENGTH
    coefficients = tables.BUCHHOLZ_1992_SEGMENT_LENGTH[digit]
    if digit == "thumb":
        column = {"PP": 2, "DP": 3}[segment]
    else:
        column = {"PP": 1, "MP": 2, "DP": 3}[segment]
    return coefficients[column] * hand_length


def scaled_segments(hand_length, density=tables.BODY_DENSITY):
    """Bones of a hand of the given length (Buchholz et al. 1992 + Eq 2.30).

    Parameters
    ----------
    hand_length : float
        m; accepted range 0.12-0.26 m (adult hands).
    density : float, optional
        kg/m³, Eq 2.30a.

    Returns
    -------
    dict
        ``{(digit, segment): Segment}`` in SI units.
    """
    check_hand_length(hand_length)
    scale = hand_length / tables.TABLE_2_5_HAND_LENGTH
    out = {}
    for digit, names in DIGIT_SEGMENTS.items():
        for name in names:
            radius = tables.TABLE_2_5[(digit, name)]["radius"] * scale
            length = buchholz_bone_length(digit, name, hand_length)
            mass, i_axial, i_transverse = cylinder_mass_inertia(radius, length, density)
            out[(digit, name)] = Segment(digit, name, radius, length, mass, i_axial, i_transverse)
    return out


def check_hand_length(hand_length):
    """Raise ``ValueError`` unless ``hand_length`` is a plausible adult hand length in metres."""
    try:
        value = float(hand_length)
    except (TypeError, ValueError):
        raise ValueError(f"hand length must be a number in metres, got {hand_length!r}") from None
    if not np.isfinite(value) or not 0.12 <= value <= 0.26:
        hint = " (it looks like millimetres; pass metres)" if 120 <= value <= 260 else ""
        raise ValueError(
            f"hand length must be between 0.12 and 0.26 m for an adult hand, got {hand_length!r}{hint}"
        )
    return value


def reference_lengths(geometry):
    """Reference length of every link that carries points, m: its bone length, except the
    finger distal phalanges, which take the middle phalanx's.

    Every point on a finger's distal phalanx is an An et al. (1979) point at the DIP (FDP and
    terminal-extensor insertions), normalised by the middle phalanx like the DIP cylinder on
    the medial link; scaling them by the distal phalanx instead would move them relative to
    that cylinder whenever a hand's distal/middle proportion differs from Table 2.5's (with
    Buchholz et al.'s proportions they fell 12 % inside it at rest).
    """
    seg = geometry.segments
    out = {"hand_base": seg[("middle", "MC")].length, "thumb_base": seg[("thumb", "MC")].length}
    for (digit, s), segment in seg.items():
        out[f"{digit}_{SEGMENT_LINK[s]}"] = segment.length
    # intermediate (massless) links of 2-DoF joints: the bone they lead to
    for digit in FINGERS:
        out[f"{digit}_distal"] = seg[(digit, "MP")].length
        out[f"{digit}_mcp_abd_link"] = seg[(digit, "PP")].length
    for digit in ("ring", "little"):
        out[f"{digit}_cmc_abd_link"] = seg[(digit, "MC")].length
    out["thumb_cmc_abd_link"] = seg[("thumb", "MC")].length
    out["thumb_mcp_abd_link"] = seg[("thumb", "PP")].length
    out["thumb_ip_ps_link"] = seg[("thumb", "DP")].length
    return out
