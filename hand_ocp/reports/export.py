"""Exports: moment arms over a motion (CSV + NPZ), the muscle Functions as CasADi files,
C source and a shared library, each with what a user needs to load them, and an imported
OpenSim model as URDF + muscle file."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from hand_ocp import io
from hand_ocp.model import muscle_file
from hand_ocp.musculotendon_paths import length_rate
from hand_ocp.reports import runs
from hand_ocp.symbolic import codegen

#: ``--method`` of ``hand-ocp moment-arms``: (scheme, step in rad) of the finite differences.
#: The thesis' forward differences use 1e-5 rad (Eq 3.15); central differences take 1e-6 rad,
#: near the optimum step (eps^(1/3) ~ 6e-6) for lengths of order 0.1 m.
FD_METHODS = {"fd": ("forward", 1e-5), "fd-central": ("central", 1e-6)}


def moment_arms_over_motion(hand, t, q, method="ad"):
    """``(l_mt (T, n), ldot_mt (T, n), J (T, n, nq))`` over a motion, SI.

    ``method`` is ``"ad"`` (exact) or a key of :data:`FD_METHODS`; ``ldot`` uses ``q'`` from
    central differences of the motion (zero for a single frame).
    """
    lengths = hand.musculotendon_length(q)
    if method == "ad":
        J = hand.moment_arms(q)
    elif method in FD_METHODS:
        scheme, delta = FD_METHODS[method]
        J = hand.moment_arms_fd(q, delta=delta, scheme=scheme)
    else:
        raise ValueError(f"method must be 'ad' or one of {sorted(FD_METHODS)}, got {method!r}")
    v = np.gradient(q, t, axis=0) if len(t) > 1 else np.zeros_like(q)
    return lengths, length_rate(J, v), J


def write_moment_arms(hand, t, q, stem, method="ad"):
    """Write :func:`moment_arms_over_motion` as ``<stem>.csv`` and ``<stem>.npz``; returns both paths."""
    lengths, ldot, J = moment_arms_over_motion(hand, t, q, method)
    return io.write_moment_arms(Path(stem), t, q, lengths, ldot, J, hand.path_names, hand.joint_names, method,
                                velocity_note="ldot uses q' from central differences of the motion.")  # fmt: skip


def manifest_files(funs):
    """The files :func:`export_functions` writes besides ``manifest.json``."""
    return [f"{f.name()}.casadi" for f in funs] + ["hand_ocp_muscles.c", "hand_ocp_muscles.h", "libhand_ocp_muscles.so"]


def export_functions(hand, out):
    """Write ``musculotendon_length``, ``moment_arms`` and ``moment_arm_derivative`` into ``out``.

    As ``.casadi`` files, one C source with a header, ``libhand_ocp_muscles.so`` (portable
    ``-O2``, no ``-march=native``: the library is meant to be shipped) and ``manifest.json``
    (units, names, shapes, the SHA-256 of each file). Everything is built in a temporary folder
    first; then the old ``manifest.json`` is removed, the files are moved in (the folder may hold
    the user's other files, so it is not replaced whole), and the new manifest is written last:
    a folder with a manifest is a complete set whose hashes match. Returns the Functions.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    funs = [hand.musculotendon_length_fun(), hand.moment_arms_fun(), hand.moment_arm_derivative_fun()]
    with tempfile.TemporaryDirectory(dir=out) as tmp:
        tmp = Path(tmp)
        cg = ca.CodeGenerator("hand_ocp_muscles.c", {"with_header": True})
        for f in funs:
            f.save(str(tmp / f"{f.name()}.casadi"))
            cg.add(f)
        cg.generate(str(tmp) + "/")
        codegen.compile_shared(tmp / "hand_ocp_muscles.c", tmp / "libhand_ocp_muscles.so", flags=("-O2",))
        manifest = {
            "model": hand.description,
            "units": "SI: q [rad], l_mt [m], J = -dl_mt/dq [m], dJ_dq [m/rad]",
            "joint_names": hand.joint_names,
            "path_names": hand.path_names,
            "functions": {
                f.name(): {
                    "inputs": {f.name_in(i): list(f.size_in(i)) for i in range(f.n_in())},
                    "outputs": {f.name_out(i): list(f.size_out(i)) for i in range(f.n_out())},
                }
                for f in funs
            },
            "dJ_dq_layout": "row i * nq + k holds d J[i, k] / d q",
        }
        # the old manifest goes first: while files are being replaced one by one the folder holds
        # no manifest, so an interrupted export never looks like a complete set
        (out / "manifest.json").unlink(missing_ok=True)
        for item in tmp.iterdir():
            shutil.move(str(item), str(out / item.name))
        # written last: its presence means the set is complete, its hashes say which files belong to it
        manifest["sha256"] = {name: io.file_sha256(out / name) for name in sorted(manifest_files(funs))}
        io.write_text(out / "manifest.json", json.dumps(manifest, indent=2) + "\n")
    return funs


def write_osim_import(imported, source, out):
    """``hand-ocp import-osim``: ``model.urdf``, ``muscles.toml`` (version 2) and
    ``import_report.md`` of an imported OpenSim model, written as one set into folder ``out``
    (:func:`hand_ocp.io.atomic_directory`), with a manifest; returns the file names.

    A model whose joint angles are functions of its coordinates has no URDF equivalent: a
    ValueError says so (use ``Hand.from_osim`` or ``--osim`` directly).
    """
    if imported.coordinate_map is not None:
        raise ValueError(f"{Path(source).name}: its joint angles are functions of its coordinates (splines, scaled functions, couplers); "
                         "a URDF and a muscle file cannot carry that: use Hand.from_osim or --osim directly")  # fmt: skip
    header = f"Imported from {Path(source).name} by hand-ocp import-osim (docs/osim.md).\nimport_report.md lists what was mapped, approximated or dropped."
    report = [(k, n, "not written", "markers have no place in a URDF or a muscle file: use --osim for marker IK") if k == "Marker" else (k, n, st, d) for k, n, st, d in imported.report]
    rows = ["| element | name | status | detail |", "|---|---|---|---|"] + [f"| {k} | {n} | {st} | {d} |" for k, n, st, d in report]
    files = {"model.urdf": imported.urdf_text, "muscles.toml": muscle_file.dumps_v2(imported.paths, imported.gravity, header=header),
             "import_report.md": f"# Import of {Path(source).name}\n\n" + "\n".join(rows) + "\n"}  # fmt: skip
    with io.atomic_directory(out) as tmp:
        for name, text in files.items():
            (tmp / name).write_text(text, encoding="utf-8")
        runs.write_manifest(tmp / "manifest.json", "import-osim", {"osim": str(source)}, {}, [tmp / n for n in files])
    return list(files)
