"""Sealed cache entries: every cached artefact carries checksums and is rebuilt when they fail.

A cache entry is a folder (the compiled bridge, the Functions it saved, generated and compiled
C). It is built in a temporary folder, *sealed* (``sealed.json``: the SHA-256 of every file)
and renamed into place whole (:func:`hand_ocp.io.atomic_directory`). Before use the seal is
checked; an entry whose files were truncated, emptied or replaced is rebuilt once with a
one-line notice, and a rebuild that still fails is a clear error, never a crash in a loader
(a truncated shared library is a bus error, a truncated ``.casadi`` file a traceback).
"""

from __future__ import annotations

import json
import shutil

from hand_ocp.io.atomic import atomic_directory, file_sha256, write_text

SEAL = "sealed.json"


def seal(directory):
    """Write the seal of every file in ``directory`` (a folder being built)."""
    files = {p.name: file_sha256(p) for p in sorted(directory.iterdir()) if p.is_file() and p.name != SEAL}
    write_text(directory / SEAL, json.dumps(files, indent=1, sort_keys=True) + "\n")


def is_sealed(directory):
    """Whether ``directory`` exists with a seal that every listed file matches."""
    try:
        files = json.loads((directory / SEAL).read_text())
        return bool(files) and all(file_sha256(directory / name) == digest for name, digest in files.items())
    except (OSError, ValueError, TypeError, AttributeError):
        return False


def cached_directory(directory, build, say, what, lock):
    """``directory``, built by ``build(tmp)`` first if it is missing or its seal fails.

    Parameters
    ----------
    directory : pathlib.Path
    build : callable
        ``build(tmp)`` fills the temporary folder ``tmp``.
    say : callable
        One-line notices (a damaged entry being rebuilt).
    what : str
        What the entry is, for the notice and the error.
    lock : callable
        ``lock(path)``: a context manager holding an inter-process lock on ``path``.
    """
    if is_sealed(directory):
        return directory
    with lock(directory.with_name(directory.name + ".lock")):
        if not is_sealed(directory):
            if directory.exists():
                say(f"{what}: the cached copy in {directory} is damaged or unsealed (checksum mismatch); rebuilding it once")
            with atomic_directory(directory) as tmp:
                build(tmp)
                seal(tmp)
    if not is_sealed(directory):
        raise OSError(f"{what}: rebuilt in {directory}, but its files still do not match their checksums (disk full or failing?)")
    return directory


def discard(directory):
    """Remove a cache entry that could not be loaded, so the next use rebuilds it."""
    shutil.rmtree(directory, ignore_errors=True)
