"""Model 1, skeletal kinematics: markers -> joint angles (thesis §2.2.1 B-D).

* :mod:`.markers`: the Fig 2.7 marker set, marker data, results, synthetic markers;
* :mod:`.chains`: batched numpy forward kinematics and the plane geometry of the thesis method;
* :mod:`.thesis`: the surface-to-skeleton method (Algorithm 2.2);
* :mod:`.optimal`: optimal marker inverse kinematics with IPOPT;
* :mod:`.angles`: :func:`markers_to_angles`, the entry point for both methods;
* :mod:`.comparison`: reduced-model comparisons (Figs 2.11-2.13).
"""

from hand_ocp.kinematics.angles import markers_to_angles
from hand_ocp.kinematics.comparison import PALM_MODELS, THUMB_MODELS, compare_models, comparison_table
from hand_ocp.kinematics.markers import (
    KinematicsResult,
    Marker,
    MarkerData,
    base_pose_from_cluster,
    default_marker_set,
    synthesize_markers,
)
from hand_ocp.kinematics.thesis import (
    ThesisInverse,
    ThesisModel,
    ThesisSolution,
    singular_message,
    surface_inverse,
    thesis_inverse,
    thesis_model,
)

__all__ = [
    "KinematicsResult",
    "Marker",
    "MarkerData",
    "PALM_MODELS",
    "THUMB_MODELS",
    "ThesisInverse",
    "ThesisModel",
    "ThesisSolution",
    "base_pose_from_cluster",
    "compare_models",
    "comparison_table",
    "default_marker_set",
    "markers_to_angles",
    "singular_message",
    "surface_inverse",
    "synthesize_markers",
    "thesis_inverse",
    "thesis_model",
]
