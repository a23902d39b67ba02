"""Marker files: C3D (ezc3d), TRC and CSV, with unit checks; the kinematics outputs.

Positions cross this boundary in the file's units (m or mm, declared or refused when
ambiguous) and leave it in metres, shape (T, n_markers, 3), NaN where a marker is missing.
"""

from __future__ import annotations

import struct
from pathlib import Path

import ezc3d
import numpy as np

from hand_ocp.io.atomic import atomic_path, atomic_write
from hand_ocp.io.motion import MotionFileError, check_labels, read_csv_table, read_text_lines, write_csv, write_storage

_UNIT = {"m": 1.0, "mm": 1e-3}


def _check_units(positions, units, source):
    """Positions in metres from a file's ``units`` (m or mm); refuse an implausible scale."""
    if units not in _UNIT:
        raise MotionFileError(f"{source}: unknown marker units {units!r} (use m or mm)")
    X = np.asarray(positions, float) * _UNIT[units]
    finite = X[np.isfinite(X).all(axis=-1)]
    if finite.size:
        spread = np.linalg.norm(finite - np.median(finite, axis=0), axis=-1).max()
        if not 0.01 <= spread <= 3.0:
            raise MotionFileError(
                f"{source}: markers spread over {spread:.3g} m in the declared units '{units}'; a hand spans 0.01-3 m: "
                "the units look wrong (m vs mm)"
            )
    return X


def _guess_units(positions, source):
    finite = np.asarray(positions, float)
    finite = finite[np.isfinite(finite).all(axis=-1)]
    spread = np.linalg.norm(finite - np.median(finite, axis=0), axis=-1).max() if finite.size else 0.0
    if 0.01 <= spread <= 3.0:
        return "m"
    if 10.0 <= spread <= 3000.0:
        return "mm"
    raise MotionFileError(f"{source}: cannot tell whether the markers are in m or mm (spread {spread:.3g}); declare the units")


def write_trc(path, names, positions, rate, units="mm"):
    """Write markers (T, n, 3) m to a TRC file (Motion Analysis format) in ``units``."""
    path = Path(path)
    X = np.asarray(positions, float) / _UNIT[units]
    T = X.shape[0]
    with atomic_write(path) as handle:
        handle.write(f"PathFileType\t4\t(X/Y/Z)\t{path.name}\n")
        handle.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n")
        handle.write(f"{rate:g}\t{rate:g}\t{T}\t{len(names)}\t{units}\t{rate:g}\t1\t{T}\n")
        handle.write("Frame#\tTime\t" + "\t".join(f"{n}\t\t" for n in names).rstrip("\t") + "\n")
        handle.write("\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(len(names))) + "\n\n")
        for k in range(T):
            values = "\t".join("" if not np.isfinite(v) else f"{v:.6f}" for v in X[k].ravel())
            handle.write(f"{k + 1}\t{k / rate:.6f}\t{values}\n")
    return path


def read_trc(path):
    """Read a TRC file: ``(names, positions (T, n, 3) m, rate)``; empty cells are NaN."""
    path = Path(path)
    lines = read_text_lines(path)
    if len(lines) < 6 or not lines[0].startswith("PathFileType"):
        raise MotionFileError(f"{path}: not a TRC file (no PathFileType header)")
    keys, values = lines[1].split("\t"), lines[2].split("\t")
    header = dict(zip(keys, values))
    try:
        rate, n, frames = float(header["DataRate"]), int(header["NumMarkers"]), int(header["NumFrames"])
        units = header["Units"].strip()
    except (KeyError, ValueError) as exc:
        raise MotionFileError(f"{path}: malformed TRC header ({exc})") from None
    _check_rate(rate, path)
    names = check_labels([x.strip() for x in lines[3].split("\t")[2:] if x.strip()], path, "marker")
    if len(names) != n:
        raise MotionFileError(f"{path}: header says {n} markers, the label row has {len(names)}")
    rows = []
    for line in lines[5:]:
        if not line.strip():
            continue
        cells = line.split("\t")[2 : 2 + 3 * n]
        cells += [""] * (3 * n - len(cells))
        rows.append([float(c) if c.strip() else np.nan for c in cells])
    if len(rows) != frames:
        raise MotionFileError(f"{path}: the header says NumFrames={frames} but the file has {len(rows)} data rows (truncated?)")
    X = np.array(rows, float).reshape(len(rows), n, 3)
    start = float(lines[5].split("\t")[1]) if len(lines[5].split("\t")) > 1 and lines[5].split("\t")[1].strip() else 0.0
    return names, _check_units(X, units, path), rate, start


def _check_rate(rate, source):
    if not (np.isfinite(rate) and rate > 0):
        raise MotionFileError(f"{source}: the sampling rate must be a positive number of Hz, got {rate!r}")
    return rate


def _c3d_header_frames(path):
    """Frames announced by a C3D file's own header (first and last frame words), or None
    where the header defers to the parameters (65535 frames and more)."""
    head = Path(path).read_bytes()[:512]
    if len(head) < 512 or head[1] != 0x50:
        raise MotionFileError(f"{path}: not a C3D file (no C3D key in its header)")
    block = Path(path).read_bytes()[(head[0] - 1) * 512 : (head[0] - 1) * 512 + 4]
    order = ">" if len(block) == 4 and block[3] == 86 else "<"  # 84 Intel, 85 DEC, 86 MIPS (big-endian)
    first, last = struct.unpack(order + "HH", head[6:10])
    return None if last == 65535 else last - first + 1


def write_c3d(path, names, positions, rate, units="mm"):
    """Write markers (T, n, 3) m to a C3D file with ezc3d (missing markers are NaN, residual -1)."""
    X = np.asarray(positions, float) / _UNIT[units]
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(rate)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(names)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    points = np.ones((4, len(names), X.shape[0]))
    points[:3] = X.transpose(2, 1, 0)
    c3d["data"]["points"] = points
    with atomic_path(path) as tmp:
        c3d.write(str(tmp))
    return Path(path)


def read_c3d(path):
    """Read markers from a C3D file with ezc3d: ``(names, positions (T, n, 3) m, rate)``."""
    path = Path(path)
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises RuntimeError/IOError variants
        raise MotionFileError(f"{path}: cannot read C3D ({exc})") from None
    point = c3d["parameters"]["POINT"]
    names = check_labels([str(n).strip() for n in point["LABELS"]["value"]], path, "marker")
    rate = _check_rate(float(point["RATE"]["value"][0]), path)
    announced, read = _c3d_header_frames(path), np.asarray(c3d["data"]["points"]).shape[2]
    if announced is not None and announced != read:
        raise MotionFileError(f"{path}: the header announces {announced} frames but {read} could be read (truncated?)")
    units = str(point["UNITS"]["value"][0]).strip() if point.get("UNITS", {}).get("value") else ""
    X = np.asarray(c3d["data"]["points"][:3]).transpose(2, 1, 0).astype(float)
    if not units:
        units = _guess_units(X, path)
    return names, _check_units(X, units, path), rate, float(c3d["header"]["points"]["first_frame"]) / rate


def read_markers(path, units=None):
    """Markers from ``.c3d`` (ezc3d), ``.trc`` or ``.csv`` (``time`` + ``<marker>_x/_y/_z``; ``units``
    "m"/"mm", or a ``# units: mm`` comment, else guessed from the spread and refused if ambiguous).

    Returns
    -------
    names : list of str
    positions : numpy.ndarray, shape (T, n, 3)
        m; NaN where missing.
    rate : float
        Hz.
    start : float
        Time of the first frame, s (the CSV's or TRC's own time column; C3D: first frame / rate).
    """
    path = Path(path)
    if not path.exists():
        raise MotionFileError(f"marker file {path} does not exist")
    suffix = path.suffix.lower()
    if suffix == ".c3d":
        return read_c3d(path)
    if suffix == ".trc":
        return read_trc(path)
    if suffix != ".csv":
        raise MotionFileError(f"{path}: unknown marker format '{suffix}' (use .c3d, .trc or .csv)")
    comments = [line for line in read_text_lines(path) if line.startswith("#")]
    for line in comments:
        if "units:" in line and units is None:
            units = line.split("units:")[1].split()[0].strip()
    labels, data, _ = read_csv_table(path, False)
    if "time" not in labels:
        raise MotionFileError(f"{path}: no 'time' column")
    t = data[:, labels.index("time")]
    names = []
    for label in labels:
        if label.endswith("_x"):
            names.append(label[:-2])
    if not names:
        raise MotionFileError(f"{path}: no '<marker>_x/_y/_z' columns")
    try:
        X = np.stack([np.stack([data[:, labels.index(f"{n}_{c}")] for c in "xyz"], axis=1) for n in names], axis=1)
    except ValueError:
        raise MotionFileError(f"{path}: every marker needs _x, _y and _z columns") from None
    if t.size < 2:
        raise MotionFileError(f"{path}: needs at least 2 frames to know the sampling rate")
    dt = np.diff(t)
    if not np.all(dt > 0):
        raise MotionFileError(f"{path}: the time column must be strictly increasing (row {int(np.argmax(dt <= 0)) + 2} is not)")
    if np.ptp(dt) > 1e-6 * np.median(dt) + 1e-9:
        raise MotionFileError(f"{path}: the time column is not uniformly sampled (steps {dt.min():.6g} to {dt.max():.6g} s); resample it")
    rate = 1.0 / float(np.median(dt))
    units = _guess_units(X, path) if units is None else units
    return names, _check_units(X, units, path), rate, float(t[0])


def write_markers_csv(path, names, positions, rate, units="m"):
    """Write markers as CSV (``time``, ``<marker>_x/_y/_z``) with a ``# units:`` comment."""
    X = np.asarray(positions, float) / _UNIT[units]
    t = np.arange(X.shape[0]) / rate
    columns = {f"{n}_{c}": X[:, i, j] for i, n in enumerate(names) for j, c in enumerate("xyz")}
    return write_csv(path, t, columns, comment=f"units: {units}")


def read_thickness(path):
    """Marker distances ``|h_i|`` (Algorithm 2.2 "joint thickness") from a CSV file.

    Format: a header ``marker,h_mm`` and one row per marker, millimetres, e.g.
    ``PIP2,9.5``. Returns ``{marker: metres}``.
    """
    path = Path(path)
    if not path.is_file():
        raise MotionFileError(f"{path}: no such file")
    lines = [ln.strip() for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines or [c.strip() for c in lines[0].split(",")] != ["marker", "h_mm"]:
        raise MotionFileError(f"{path}: the first line must be the header 'marker,h_mm' (distances in millimetres)")
    out = {}
    for k, line in enumerate(lines[1:], start=2):
        cells = [c.strip() for c in line.split(",")]
        try:
            value = float(cells[1]) if len(cells) == 2 else float("nan")
        except ValueError:
            value = float("nan")
        if not (np.isfinite(value) and 0.0 < value < 50.0):
            raise MotionFileError(f"{path}: row {k} ({line!r}) must be '<marker>,<h in mm, 0-50>'")
        if cells[0] in out:
            raise MotionFileError(f"{path}: marker {cells[0]} is given twice")
        out[cells[0]] = value / 1000.0
    return out


def write_kinematics(path, result, joint_names):
    """Write a :class:`~hand_ocp.kinematics.KinematicsResult`.

    ``path`` (.mot, degrees) gets the joint angles; next to it ``<stem>_marker_error.sto``
    gets ``E_i`` per marker in mm (NaN where a marker was missing) and, for the thesis method,
    ``<stem>_surface_angles.mot`` the surface angles ``Q`` (degrees) and
    ``<stem>_centres.csv`` the centres of rotation in {BH} (mm). Returns the paths.
    """
    path = Path(path)
    stem = path.with_suffix("")
    t = result.t
    paths = [write_storage(path, t, {n: np.degrees(result.q[:, j]) for j, n in enumerate(joint_names)}, name=f"joint angles (markers_to_angles, method {result.method})", in_degrees=True)]
    errors = {n: 1e3 * result.marker_error[:, i] for i, n in enumerate(result.marker_names)}
    paths.append(write_storage(f"{stem}_marker_error.sto", t, errors, name="marker errors E_i = |X_i - X_hat_i| (Eq 2.28), mm"))
    if result.method == "thesis":
        Q = {n: np.degrees(result.surface_q[:, j]) for j, n in enumerate(joint_names)}
        paths.append(write_storage(f"{stem}_surface_angles.mot", t, Q, name="surface joint configuration Q (Eq 2.4d)", in_degrees=True))
        centres = {f"{n}_{axis}": 1e3 * x[:, k] for n, x in result.centres_of_rotation.items() for k, axis in enumerate("xyz")}
        paths.append(write_csv(f"{stem}_centres.csv", t, centres, comment="centres of rotation x_i = X_i - h_i (Eq 2.16) in {BH}, mm, keyed by marker"))
    return paths
