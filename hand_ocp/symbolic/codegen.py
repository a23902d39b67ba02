"""Generated, compiled C for any ``casadi.Function`` (built once, cached by its graph)."""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
from pathlib import Path

import casadi as ca

from hand_ocp.symbolic import store
from hand_ocp.symbolic.bridge import BackendError, _locked, _say, cache_root


def c_compiler():
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise BackendError("no C compiler found for compiled=True; install gcc (`apt-get install gcc`) or set CC")
    return cc


def generate_c(fun, directory):
    """Write ``<name>.c`` for ``fun`` into ``directory`` and return its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    cg = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": True})
    cg.add(fun)
    cg.generate(str(directory) + os.sep)
    return directory / f"{fun.name()}.c"


def compile_shared(c_file, output, flags=("-O3", "-march=native")):
    """Compile a generated C file into a shared library at ``output``."""
    cmd = [c_compiler(), "-shared", "-fPIC", *flags, str(c_file), "-o", str(output), "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise BackendError(f"compiling generated C failed ({' '.join(cmd)}):\n{result.stderr[-2000:]}")
    return output


def compiled(fun):
    """``fun`` backed by generated and compiled C (``casadi.external``), cached on disk.

    The cache key is the serialised expression graph, so a Function is compiled once per
    model, whatever process asks for it.
    """
    key = hashlib.sha256(fun.serialize().encode()).hexdigest()[:16]
    directory = cache_root() / f"codegen-{fun.name()}-{key}"
    library = directory / f"{fun.name()}.so"

    def build(tmp):
        compile_shared(generate_c(fun, tmp), tmp / library.name)

    # the seal is checked before the library is mapped: a truncated .so would be a bus error
    store.cached_directory(directory, build, lambda m: _say(None, m), f"compiled {fun.name()}", _locked)
    return ca.external(fun.name(), str(library))


#: Flags for hand_ocp's own kernels (:func:`compiled_source`): no ``-march=native`` and no
#: fused multiply-adds, so a kernel does the same IEEE operations in the same order on every
#: machine of an architecture and its answers are reproducible to the bit (a solver that
#: converges on one CPU converges on the cluster's). Generated model code keeps
#: :func:`compile_shared`'s defaults.
PORTABLE_FLAGS = ("-O2", "-ffp-contract=off")


def compiled_source(name, source, key=None):
    """A shared library compiled from C ``source`` with :data:`PORTABLE_FLAGS`, cached on
    disk, loaded with ``ctypes``: hand_ocp's own numerical kernels
    (:mod:`hand_ocp.smoothing_spline`, the frame solver).

    ``source`` is the text, or a callable ``source(directory) -> text`` for a source that is
    generated (and may write files it includes into ``directory``) only when it must be
    compiled; ``key`` then names its contents (default: the text's).
    """
    if key is None:
        key = source
    digest = hashlib.sha256((key + " ".join(PORTABLE_FLAGS)).encode()).hexdigest()[:16]
    directory = cache_root() / f"native-{name}-{digest}"
    library = directory / f"{name}.so"

    def build(tmp):
        (tmp / f"{name}.c").write_text(source(tmp) if callable(source) else source)
        compile_shared(tmp / f"{name}.c", tmp / library.name, flags=PORTABLE_FLAGS)

    store.cached_directory(directory, build, lambda m: _say(None, m), f"compiled {name}", _locked)
    return ctypes.CDLL(str(library))
