"""One rule for results: a run writes a complete set of outputs, named from the full ``--out``,
and a manifest last.

* **Names.** An output stem keeps the whole ``--out`` (``S01.trial1`` stays ``S01.trial1``;
  only a suffix the command itself writes, such as ``.sto``, is taken off), so two runs never
  share a file by accident.
* **Complete sets.** A rerun replaces the set: a member the new run does not write (the thesis
  method's surface angles after an optimal run, say) is removed, so nothing stale survives.
  Folder outputs (``hand-ocp pipeline``) are written into a temporary folder that replaces
  the old one whole.
* **Manifest.** ``<stem>_manifest.json`` (or ``manifest.json`` in a folder) is written last,
  atomically: inputs with their SHA-256, options, versions, per-stage and per-frame solver
  status, outputs with their SHA-256. A set without a manifest is incomplete (an interrupted
  or failed run).
"""

from __future__ import annotations

import json
import sys
import platform
import time
from importlib import metadata
from pathlib import Path

import numpy as np

from hand_ocp.io.atomic import file_sha256, write_text
from hand_ocp.kinematics.markers import CONVERGED as _IK_CONVERGED
from hand_ocp.names import SOLVED

#: Per-frame statuses that count as converged: marker IK's and static optimisation's.
CONVERGED = _IK_CONVERGED | SOLVED


def output_stem(out, suffixes=()):
    """``out`` as a stem: one of ``suffixes`` (e.g. ``(".sto",)``) is removed, any other kept."""
    out = Path(out)
    return out.with_suffix("") if out.suffix.lower() in suffixes else out


def remove_stale(stem, members, written):
    """Delete the members (``stem`` + suffix) of a command's output set that this run did not write."""
    written = {Path(p).resolve() for p in written}
    for suffix in members:
        path = Path(f"{stem}{suffix}")
        if path.exists() and path.resolve() not in written:
            path.unlink()


def _versions():
    out = {"python": platform.python_version()}
    for dist in ("hand_ocp", "pin", "casadi", "numpy", "scipy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def stage_status(frame_status):
    """``"ok"``, or how many frames failed (a stage's status in a manifest)."""
    failed = sum(str(s) not in CONVERGED for s in frame_status)
    return "ok" if not failed else f"{failed} of {len(frame_status)} frames failed"


def write_manifest(path, command, inputs, options, outputs, stages=(), frame_status=None, allowed_failures=False, warnings=()):
    """Write the manifest of a run, last and atomically; returns its path.

    Parameters
    ----------
    path : str or Path
    command : str
        The subcommand.
    inputs : dict of str -> path
        Input files (hashed).
    options : dict
        JSON-serialisable options.
    outputs : sequence of path
        The files of the set (hashed).
    stages : sequence of dict
        Per stage: name, seconds, status.
    frame_status : sequence of str, optional
        Per-frame solver status.
    allowed_failures : bool
        ``--allow-failures`` was given.
    warnings : sequence of str
        Every warning the run printed (derivatives the data do not support, reserves, ...).
    """
    frames = None
    if frame_status is not None:
        statuses = [str(s) for s in frame_status]
        frames = {"n": len(statuses), "failed": [k for k, s in enumerate(statuses) if s not in CONVERGED], "status": statuses}
    manifest = {
        "command": command,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "versions": _versions(),
        "inputs": {name: {"path": str(p), "sha256": file_sha256(p)} for name, p in inputs.items() if p is not None},
        "options": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in options.items()},
        "stages": list(stages),
        "frames": frames,
        "allowed_failures": allowed_failures,
        "warnings": [str(w) for w in dict.fromkeys(warnings)],
        "outputs": {Path(p).name: file_sha256(p) for p in outputs},
        "complete": True,
    }
    return write_text(path, json.dumps(manifest, indent=1, default=str) + "\n")


class Progress:
    """Progress on stderr: a tqdm bar on a terminal, else a line every 10 % of the frames.

    With ``total=None`` it counts the IPOPT iterations of one NLP (trajectory mode), a line
    every ``EVERY`` iterations off a terminal.
    """

    EVERY = 10

    def __init__(self, total, what):
        from tqdm import tqdm

        self.total, self.what, self.next = total, what, 0.1
        unit = "frame" if total is not None else "iteration"
        self.bar = tqdm(total=total, unit=unit, desc=what, file=sys.stderr) if sys.stderr.isatty() else None

    def __call__(self, k, n):
        if self.bar is not None:
            self.bar.update(1)
        elif n is None:
            if k % self.EVERY == 0:
                print(f"{self.what}: IPOPT iteration {k}", file=sys.stderr, flush=True)
        elif k / n >= self.next - 1e-12:
            print(f"{self.what}: {k}/{n} frames", file=sys.stderr, flush=True)
            self.next += 0.1

    def close(self):
        if self.bar is not None:
            self.bar.close()
