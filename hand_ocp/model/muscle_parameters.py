"""Hill parameters of the default paths (model 4): PCSA, optimal fibre length and their
sources, per path, by the rules below (thesis Table 3.4 for the index, Holzbaur et al. 2005 for
the other extrinsics, hand_ocp choices where no reference gives a value).
"""

from __future__ import annotations

#: S of Eq 3.22, N/m². 96 N/cm² makes the thesis' index PCSA choices (Lieber et al. 1992,
#: Table 3.4) reproduce Holzbaur et al.'s (2005) index forces on average (FDS 95, FDP 111,
#: EDC 94, EIP 84 N/cm²); it lies in the 22-137 N/cm² range the thesis cites.
MAX_STRESS = 96e4

_HOLZBAUR = {  # Holzbaur et al. 2005 (MoBL-ARMS): F_max [N], l_m,o [m]
    "FDS3": (258.8, 0.0749), "FDS4": (171.2, 0.0736), "FDS5": (75.3, 0.0515),
    "FDP3": (212.4, 0.0835), "FDP4": (172.9, 0.0798), "FDP5": (236.8, 0.0749),
    "EDC3": (94.4, 0.0724), "EDC4": (109.2, 0.0626), "EDC5": (39.4, 0.065),
    "EDM": (72.4, 0.0675), "FPL": (201.0, 0.0552), "EPL": (88.3, 0.054), "EPB": (46.0, 0.0675), "AbPL": (116.7, 0.0713),
}  # fmt: skip
_LIEBER = "PCSA Lieber et al. 1992, l_m,o Holzbaur et al. 2005 (thesis Table 3.4)"
_INDEX = {  # thesis Table 3.4 choices: PCSA [mm²] (Lieber et al. 1992; Jacobson et al. 1992), l_m,o [mm]
    "FDS2": (171, 84.0, _LIEBER),
    "FDP2": (177, 75.0, _LIEBER),
    "EDC2": (52, 70.0, _LIEBER),
    "EIP": (56, 59.0, _LIEBER),
    "DI1": (150, 38.9, "Jacobson et al. 1992 (thesis Table 3.4), split equally between the heads"),
    "PI1": (75, 30.7, "Jacobson et al. 1992 (thesis Table 3.4)"),
    "LU1": (11, 68.0, "Jacobson et al. 1992 (thesis Table 3.4)"),
}
_CHOICE = "hand_ocp choice of the order of Jacobson et al. 1992 (no value in the references); split equally between the heads"
_DI1 = "index DI1 values (Jacobson et al. 1992) assumed; split equally between the heads"
_OTHER = {  # muscle: (PCSA of the whole muscle [mm²], l_m,o [mm], source)
    "DI2": (150, 38.9, _DI1),
    "DI3": (150, 38.9, _DI1),
    "DI4": (150, 38.9, _DI1),
    "PI2": (75, 36.0, "index PI1 PCSA (Jacobson et al. 1992) assumed; l_m,o 36 mm keeps l_m/l_m,o >= 0.5 at 90° MCP flexion (Eq 3.29)"),
    "PI3": (75, 30.7, "index PI1 values (Jacobson et al. 1992) assumed"),
    "LU2": (11, 68.0, "index LU1 values (Jacobson et al. 1992) assumed"),
    "LU3": (11, 68.0, "index LU1 values (Jacobson et al. 1992) assumed; split equally between the heads"),
    "LU4": (11, 60.0, "index LU1 PCSA (Jacobson et al. 1992) assumed, l_m,o shortened to fit the little-finger path; split equally"),
    "FPB": (90, 36.0, _CHOICE), "AbPB": (70, 37.0, _CHOICE), "AdP": (200, 36.0, _CHOICE),
    "OP": (100, 25.0, _CHOICE + "; l_m,o 25 mm to fit the 33-mm path"),
    "FDM": (35, 34.0, _CHOICE), "AbDM": (90, 41.0, _CHOICE),
    "ODM": (95, 24.0, _CHOICE + "; l_m,o 24 mm to fit the 30-mm path"),
}  # fmt: skip


def hill_parameters(paths):
    """Hill parameters (PCSA m², l_m,o m, source) of every path, by the rules above."""
    heads = {}
    for p in paths:
        heads[p["muscle"]] = heads.get(p["muscle"], 0) + 1
    for p in paths:
        name, muscle = p["name"], p["muscle"]
        if name in _HOLZBAUR:
            force, l_mo = _HOLZBAUR[name]
            p["hill"] = {"pcsa": force / MAX_STRESS, "optimal_fiber_length": l_mo,
                         "source": f"Holzbaur et al. 2005: F_max {force} N (PCSA = F_max / S), l_m,o {l_mo * 1e3:.1f} mm"}  # fmt: skip
            continue
        if name in _INDEX:  # one path per finger compartment: no split
            pcsa, l_mo, source = _INDEX[name]
            share = 1
        else:  # a muscle's PCSA is shared equally by its heads/paths
            pcsa, l_mo, source = _INDEX.get(muscle) or _OTHER[muscle]
            share = heads[muscle]
        p["hill"] = {"pcsa": pcsa * 1e-6 / share, "optimal_fiber_length": l_mo / 1000.0, "source": source}
