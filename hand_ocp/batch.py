"""Whole studies: the pipeline of every trial, in parallel on Dask (``dask.distributed``).

Input
    A folder of trial files (motion files ``.mot``/``.sto``/``.csv`` or marker files
    ``.c3d``/``.trc``, found recursively; a trial's subject is its folder relative to the input),
    or a manifest: CSV with a ``trial`` column (paths relative to the manifest) and optional
    ``subject``, ``hand_length_mm``, ``side``, ``model`` (an OpenSim ``.osim`` file), ``urdf``
    and ``muscles`` (a user model: both), ``mode``, ``dofs`` (separated by ``;`` or spaces) and
    ``convention`` columns, or TOML with ``[[trial]]`` tables of the same keys (``path`` for the
    file; ``dofs`` a list or a string). A trial's model is one of: the generated hand (default,
    or scaled to ``hand_length_mm``), ``model``, or ``urdf`` + ``muscles``; a trial that names
    none gets the command's (``hand-ocp batch --osim``, ``--urdf --muscles``). A trial's
    ``mode``, ``dofs`` and ``convention`` override the command's options.
Per trial
    The pipeline of :func:`hand_ocp.reports.pipeline.run` (optimal marker IK first for marker
    files) on its model, into ``OUT/<subject>/<trial>/``, written as one atomic set whose last
    file is ``done.json`` (the completion record, with the SHA-256 of the input and of the model
    files, and the options). A rerun skips every trial whose record matches its input, model and
    options; a trial that fails is reported with its error and does not stop the others.
    Each worker process builds a model once and reuses it for all its trials (the compiled
    symbolic functions come from the on-disk cache).
Output
    ``OUT/summary.csv`` (written atomically when all trials have finished): per trial its
    subject, status (``ok``, ``skipped`` = done before, ``failed``), frames, converged frames,
    the reserve share of the required torque, the peak activation, the seconds it took and the
    error.
"""

from __future__ import annotations

import csv
import dataclasses
import io as _stringio
import json
import logging
import os
import time
import tomllib
import warnings
from pathlib import Path

import numpy as np

from hand_ocp import io
from hand_ocp.io.motion import read_text_lines
from hand_ocp.hand import Hand
from hand_ocp.kinematics import MarkerData
from hand_ocp.reports import pipeline

MOTION_SUFFIXES = (".mot", ".sto", ".csv")
MARKER_SUFFIXES = (".c3d", ".trc")
SUMMARY_FIELDS = ("subject", "trial", "status", "frames", "converged", "reserve_share", "peak_u", "seconds", "error")


#: Per-trial options a manifest may set (they override the command's).
TRIAL_OPTIONS = ("mode", "dofs", "convention")


@dataclasses.dataclass(frozen=True)
class Trial:
    """One trial: ``path`` (absolute), ``subject``, ``hand_length_mm`` (None: the default hand),
    ``side``; ``model`` (an ``.osim`` file) or ``urdf`` + ``muscles`` (absolute paths, None: the
    generated hand); ``options``, ``((name, value), ...)`` of :data:`TRIAL_OPTIONS`."""

    path: str
    subject: str = ""
    hand_length_mm: float = None
    side: str = "right"
    model: str = None
    urdf: str = None
    muscles: str = None
    options: tuple = ()

    @property
    def model_files(self):
        """The files the trial's model is read from (empty for the generated hand)."""
        return tuple(f for f in (self.model, self.urdf, self.muscles) if f)

    @property
    def id(self):
        """``<subject>/<file stem>`` (or the stem alone): its output folder under OUT."""
        stem = Path(self.path).stem
        return f"{self.subject}/{stem}" if self.subject else stem


def read_input(path):
    """The trials of a folder or a manifest (see the module docstring), with one clear error for a bad input."""
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.is_file() and p.suffix.lower() in MOTION_SUFFIXES + MARKER_SUFFIXES)
        trials = [Trial(str(p.resolve()), "" if p.parent == path else p.parent.relative_to(path).as_posix()) for p in files]
    elif path.suffix.lower() == ".csv":
        rows = list(csv.DictReader(line for line in read_text_lines(path) if line.strip() and not line.startswith("#")))
        if not rows or "trial" not in rows[0]:
            raise ValueError(f"{path}: a batch manifest needs a header row with a 'trial' column and at least one trial")
        trials = [_trial(path, {**r, "path": r.get("trial")}) for r in rows]
    elif path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"{path}: {exc}") from None
        rows = data.get("trial")
        if not isinstance(rows, list) or not rows:
            raise ValueError(f"{path}: a batch manifest needs [[trial]] tables with a 'path'")
        trials = [_trial(path, r) for r in rows]
    else:
        raise ValueError(f"{path}: batch input must be a folder of trial files or a .csv/.toml manifest")
    if not trials:
        raise ValueError(f"{path}: no trial files ({', '.join(MOTION_SUFFIXES + MARKER_SUFFIXES)})")
    ids = [t.id for t in trials]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        raise ValueError(f"{path}: trials with the same output folder {duplicates[:4]}; give them different subjects or names")
    return trials


def _manifest_file(manifest, file, what):
    p = Path(file) if Path(file).is_absolute() else manifest.parent / file
    if not p.is_file():
        raise ValueError(f"{manifest}: {what} {p} does not exist")
    return p


def _trial(manifest, row):
    """One manifest row (a dict of its columns or keys) as a Trial, checked."""
    file = row.get("path")
    if not file:
        raise ValueError(f"{manifest}: a trial without a file path")
    p = _manifest_file(manifest, file, "trial file")
    if p.suffix.lower() not in MOTION_SUFFIXES + MARKER_SUFFIXES:
        raise ValueError(f"{manifest}: {p.name} is neither a motion nor a marker file")
    hand_length_mm = row.get("hand_length_mm")
    hl = None if hand_length_mm in (None, "") else float(hand_length_mm)
    if hl is not None and not (np.isfinite(hl) and hl > 0):
        raise ValueError(f"{manifest}: hand_length_mm must be a positive number of millimetres, got {hand_length_mm!r}")
    files = {k: _manifest_file(manifest, row[k], f"{k} file").resolve().as_posix() for k in ("model", "urdf", "muscles") if row.get(k)}
    if files.get("model") and not files["model"].lower().endswith(".osim"):
        raise ValueError(f"{manifest}: model must be an OpenSim .osim file (a URDF goes in urdf, with muscles), got {Path(files['model']).name}")
    if ("urdf" in files) != ("muscles" in files):
        raise ValueError(f"{manifest}: {p.name}: a user model needs both urdf and muscles")
    if sum(bool(x) for x in (hl, files.get("model"), files.get("urdf"))) > 1:
        raise ValueError(f"{manifest}: {p.name}: give one model: hand_length_mm, model or urdf + muscles")
    return Trial(str(p.resolve()), row.get("subject") or "", hl, row.get("side") or "right", files.get("model"), files.get("urdf"), files.get("muscles"), _trial_options(manifest, row))


def _trial_options(manifest, row):
    out = []
    for key in TRIAL_OPTIONS:
        value = row.get(key)
        if value in (None, ""):
            continue
        if key == "dofs":
            if not isinstance(value, (str, list)) or not all(isinstance(v, str) for v in (value if isinstance(value, list) else [value])):
                raise ValueError(f"{manifest}: dofs must be DoF names (a string or a list of strings), got {value!r}")
            value = value.replace(";", " ").split() if isinstance(value, str) else value
        elif key == "mode" and value not in ("frame", "trajectory"):
            raise ValueError(f"{manifest}: mode must be frame or trajectory, got {value!r}")
        elif key == "convention" and value not in ("physical", "thesis"):
            raise ValueError(f"{manifest}: convention must be physical or thesis, got {value!r}")
        out.append((key, tuple(value) if key == "dofs" else value))
    return tuple(out)


#: Models built in this process, per (hand length, side, model files and their SHA-256,
#: wrap rule): a worker builds each once.
_HANDS = {}


def worker_hand(hand_length_mm=None, side="right", model=None, urdf=None, muscles=None, unsupported_wraps="error"):
    """The model of a trial, built once per process (again if a model file changed)."""
    files = tuple(f for f in (model, urdf, muscles) if f)
    key = (hand_length_mm, side, files, tuple(io.file_sha256(f) for f in files), unsupported_wraps)
    if key not in _HANDS:
        if model:
            _HANDS[key] = Hand.from_osim(model, unsupported_wraps=unsupported_wraps)
        elif urdf:
            _HANDS[key] = Hand.from_files(urdf, muscles, side=side)
        elif hand_length_mm is None:
            _HANDS[key] = Hand.default(side=side)
        else:
            _HANDS[key] = Hand.from_hand_length(hand_length_mm / 1000.0, side=side)
    return _HANDS[key]


def with_model(trials, model=None, urdf=None, muscles=None):
    """The trials, those that name no model of their own (nor a hand length) given this one."""
    if not (model or urdf):
        return list(trials)
    files = {k: Path(v).resolve().as_posix() if v else None for k, v in (("model", model), ("urdf", urdf), ("muscles", muscles))}
    return [t if (t.model_files or t.hand_length_mm) else dataclasses.replace(t, **files) for t in trials]


def run_trial(trial, out_dir, options=None, unsupported_wraps="error"):
    """Run one trial into ``out_dir/<trial.id>`` (skipped if its completion record matches); never raises."""
    options = {**(options or {}), **{k: list(v) if k == "dofs" else v for k, v in trial.options}}
    target = Path(out_dir) / trial.id
    start = time.perf_counter()
    base = {"subject": trial.subject, "trial": trial.id}
    try:
        digest = io.file_sha256(trial.path)
        model = {"model_files": list(trial.model_files), "model_sha256": [io.file_sha256(f) for f in trial.model_files], "hand_length_mm": trial.hand_length_mm, "side": trial.side}
        done = target / "done.json"
        if done.exists():
            record = json.loads(done.read_text(encoding="utf-8"))
            if record.get("input_sha256") == digest and record.get("options") == options and record.get("model") == model:
                return {**{k: record.get(k) for k in SUMMARY_FIELDS}, **base, "status": "skipped", "error": ""}
        hand = worker_hand(trial.hand_length_mm, trial.side, trial.model, trial.urdf, trial.muscles, unsupported_wraps)
        t, q = _angles(hand, trial.path)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # the record carries the outcome
            with io.atomic_directory(target) as tmp:
                _rows, res = pipeline.run(hand, t, q, tmp, **options)
                record = {**base, "status": "ok", "frames": int(t.size), "converged": int(res.success.sum()),
                          "reserve_share": float(np.nansum(np.abs(res.reserve)) / max(np.sum(np.abs(res.tau)), 1e-300)),
                          "peak_u": float(np.nanmax(res.u)) if np.isfinite(res.u).any() else float("nan"),
                          "seconds": time.perf_counter() - start, "error": "", "input": trial.path, "input_sha256": digest, "options": options, "model": model}  # fmt: skip
                io.write_text(tmp / "done.json", json.dumps(record, indent=1))
        return {k: record[k] for k in SUMMARY_FIELDS}
    except Exception as exc:  # a failing trial is reported, the others go on
        return {**base, "status": "failed", "frames": 0, "converged": 0, "reserve_share": float("nan"), "peak_u": float("nan"),
                "seconds": time.perf_counter() - start, "error": f"{type(exc).__name__}: {exc}".splitlines()[0]}  # fmt: skip


def _angles(hand, path):
    suffix = Path(path).suffix.lower()
    if suffix in MOTION_SUFFIXES:
        t, q, _missing = io.read_motion(path, hand.joint_names)
    else:
        names, X, rate, start = io.read_markers(path)
        kin = hand.markers_to_angles(MarkerData(names, X, rate, start))
        if not kin.converged.all():
            raise ValueError(f"marker IK did not converge in {int((~kin.converged).sum())} frame(s)")
        t, q = kin.t, kin.q
    outside = hand.out_of_range(q)
    if outside:
        raise ValueError(f"angles outside the range of motion for {', '.join(outside[:4])}")
    if t.size < 5:
        raise ValueError("at least 5 frames are needed (v and a come from a smoothing spline)")
    return t, q


def client(scheduler=None, workers=None):
    """A ``distributed.Client``: to the scheduler at ``scheduler``, or on a new ``LocalCluster`` of
    ``workers`` single-threaded worker processes (default: one per core)."""
    from distributed import Client, LocalCluster  # imported here: only a batch needs Dask

    logging.getLogger("distributed").setLevel(logging.ERROR)  # Dask's INFO lines would drown the progress
    if scheduler:
        return Client(scheduler, timeout="30s")
    n = int(workers or os.cpu_count() or 1)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster)


def run(input, out_dir, scheduler=None, workers=None, options=None, progress=None, model=None, urdf=None, muscles=None, unsupported_wraps="error"):
    """Run every trial of ``input`` into ``out_dir`` on Dask; returns the summary rows (input order).

    Parameters
    ----------
    input : str or Path
        A folder of trial files or a manifest (module docstring).
    out_dir : str or Path
    scheduler : str, optional
        Address of a running ``dask.distributed`` scheduler; default a LocalCluster.
    workers : int, optional
        Worker processes of the LocalCluster (default one per core).
    options : dict, optional
        Passed to :func:`hand_ocp.reports.pipeline.run` (``mode``, ``dofs``, ``convention``,
        ``max_iter``); a manifest's per-trial options override them.
    progress : callable, optional
        ``progress(done, total, row)`` after each trial.
    model : str or Path, optional
        An OpenSim ``.osim`` model for the trials that name no model (see :func:`with_model`).
    urdf, muscles : str or Path, optional
        A user model (both) for those trials, instead.
    unsupported_wraps : {"error", "drop"}
        How ``.osim`` models treat wrap objects hand_ocp cannot compute (:func:`hand_ocp.osim.read`).
    """
    from distributed import as_completed

    if bool(urdf) != bool(muscles) or (model and urdf):
        raise ValueError("give a model as model (.osim) or as urdf and muscles together")
    trials = with_model(read_input(input), model, urdf, muscles)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = {}
    with client(scheduler, workers) as c:
        futures = {c.submit(run_trial, trial, str(out.resolve()), options, unsupported_wraps, pure=False): trial for trial in trials}
        for k, future in enumerate(as_completed(futures), 1):
            row = future.result()
            rows[futures[future].id] = row
            if progress is not None:
                progress(k, len(trials), row)
    ordered = [rows[t.id] for t in trials]
    io.write_text(out / "summary.csv", summary_csv(ordered))
    return ordered


def summary_csv(rows):
    """The summary table as CSV text."""
    buf = _stringio.StringIO()
    writer = csv.DictWriter(buf, fieldnames=SUMMARY_FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{row[k]:.6g}" if isinstance(row[k], float) else row[k]) for k in SUMMARY_FIELDS})
    return buf.getvalue()



def summary_table(rows):
    """The rows of :func:`run` as a fixed-width text table (one line per trial)."""
    lines = [f"{'trial':<32} {'status':<8} {'frames':>6} {'conv.':>6} {'reserves':>9} {'peak u':>7} {'time [s]':>8}"]
    for r in rows:
        lines.append(f"{r['trial']:<32} {r['status']:<8} {r['frames'] or 0:>6} {r['converged'] or 0:>6} {100 * (r['reserve_share'] or 0):>8.1f}% "
                     f"{r['peak_u'] if r['peak_u'] is not None else float('nan'):>7.2f} {r['seconds'] or 0:>8.1f}" + (f"  {r['error']}" if r["error"] else ""))  # fmt: skip
    return "\n".join(lines)
