"""Model comparisons of thesis §2.3.1 B-C: reduced kinematic models fitted to the same markers.

Each model holds some joints at zero and is fitted by the optimal method (the best any
estimator can do with that model), so the errors measure the model, not the estimator
(Figs 2.11-2.13).
"""

from __future__ import annotations

import numpy as np

from hand_ocp.kinematics.angles import markers_to_angles

#: Reduced models of §2.3.1 B-C: joints held at zero.
PALM_MODELS = {
    "palm arc (2-DoF CMC4, CMC5)": (),
    "rigid palm (static CMC4, CMC5)": ("ring_cmc_abd", "ring_cmc_flex", "little_cmc_abd", "little_cmc_flex"),
}
THUMB_MODELS = {
    "4-DoF thumb (no MCP Ab/Ad, no IP P/S)": ("thumb_mcp_abd", "thumb_ip_ps"),
    "5-DoF thumb (no IP P/S)": ("thumb_ip_ps",),
    "6-DoF thumb": (),
}


def compare_models(hand, markers, models, mode="frame"):
    """Fit reduced kinematic models to the same markers and report ``E_i`` (Figs 2.11-2.13).

    Each model holds some joints at zero and is fitted by the optimal method (the best any
    estimator can do with that model), so the errors measure the model, not the estimator.

    Parameters
    ----------
    markers : MarkerData
    models : dict of str -> sequence of str
        Model name -> joints held at zero, e.g. :data:`PALM_MODELS`, :data:`THUMB_MODELS`.

    Returns
    -------
    dict of str -> dict
        Per model: ``max_error`` {marker: max_t E_i, m}, ``rms_error`` {marker: m} and the
        :class:`KinematicsResult`.
    """
    out = {}
    for name, locked in models.items():
        unknown = [j for j in locked if j not in hand.joint_names]
        if unknown:
            raise ValueError(f"model {name!r} locks unknown joint(s) {unknown}")
        res = markers_to_angles(hand, markers, method="optimal", mode=mode, locked=tuple(locked))
        E = res.marker_error
        out[name] = {
            "max_error": {n: float(np.nanmax(E[:, i])) for i, n in enumerate(res.marker_names)},
            "rms_error": {n: float(np.sqrt(np.nanmean(E[:, i] ** 2))) for i, n in enumerate(res.marker_names)},
            "result": res,
        }
    return out


def comparison_table(comparison, markers):
    """Markdown table of max ``E_i`` [mm] per model for the named markers."""
    lines = ["| model | " + " | ".join(markers) + " |", "|---|" + "---:|" * len(markers)]
    for name, c in comparison.items():
        lines.append(f"| {name} | " + " | ".join(f"{1e3 * c['max_error'][m]:.2f}" for m in markers) + " |")
    return "\n".join(lines)