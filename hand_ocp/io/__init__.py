"""Files in and out: motions and results (:mod:`.motion`), markers (:mod:`.markers`), and
the atomic writes every output goes through (:mod:`.atomic`). No CasADi, no model here."""

from hand_ocp.io.atomic import atomic_directory, atomic_path, atomic_write, file_sha256, write_text
from hand_ocp.io.markers import (
    read_c3d,
    read_markers,
    read_thickness,
    read_trc,
    write_c3d,
    write_kinematics,
    write_markers_csv,
    write_trc,
)
from hand_ocp.io.motion import (
    MotionFileError,
    read_csv_table,
    read_motion,
    read_storage,
    write_activations,
    write_csv,
    write_moment_arms,
    write_npz,
    write_storage,
)

__all__ = [
    "MotionFileError",
    "atomic_directory",
    "atomic_path",
    "atomic_write",
    "file_sha256",
    "read_c3d",
    "read_csv_table",
    "read_markers",
    "read_motion",
    "read_storage",
    "read_thickness",
    "read_trc",
    "write_activations",
    "write_c3d",
    "write_csv",
    "write_kinematics",
    "write_markers_csv",
    "write_moment_arms",
    "write_npz",
    "write_storage",
    "write_text",
    "write_trc",
]
