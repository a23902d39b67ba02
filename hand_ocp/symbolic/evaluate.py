"""Numeric evaluation of a ``casadi.Function`` on one state or on a trajectory."""

from __future__ import annotations

import functools

import numpy as np


def evaluate(fun, *arrays, matrix=None):
    """``fun(*arrays)`` as numpy, for one state per input or T of them.

    Parameters
    ----------
    fun : casadi.Function
        Column-vector inputs.
    *arrays : numpy.ndarray, shape (n_i,) or (T, n_i)
        All single states or all trajectories with the same T (checked by the caller).
    matrix : bool, optional
        Whether the outputs are matrices (kept 2-D even with one column); default: those
        with more than one column.

    Returns
    -------
    numpy.ndarray or list of numpy.ndarray
        Per output: ``(rows,)`` or ``(rows, cols)`` for single states; ``(T, rows)`` or
        ``(T, rows, cols)`` for trajectories (``fun.map`` over chunks of :data:`CHUNK` rows, serially).
    """
    is_matrix = [fun.size_out(k)[1] > 1 if matrix is None else matrix for k in range(fun.n_out())]
    if arrays[0].ndim == 1:
        res = fun(*arrays)
        res = [res] if fun.n_out() == 1 else res
        out = [np.asarray(r.full()) if is_matrix[k] else np.asarray(r.full()).ravel() for k, r in enumerate(res)]
    else:
        T = arrays[0].shape[0]
        n = T if T <= CHUNK else CHUNK
        pad = -T % n
        if pad:  # whole chunks: the last row repeated, its results dropped
            arrays = [np.concatenate([x, np.repeat(x[-1:], pad, axis=0)]) for x in arrays]
        mapped, scatter = _mapped(fun, n)
        full = [np.empty((T + pad, *fun.size_out(k))) for k in range(fun.n_out())]
        for start in range(0, T + pad, n):
            res = _into_numpy(mapped, scatter, [x[start : start + n].T for x in arrays])
            for k, r in enumerate(res):
                rows, cols = fun.size_out(k)
                full[k][start : start + n] = r.reshape(rows, n, cols).transpose(1, 0, 2)
        out = [f[:T] if is_matrix[k] or f.shape[2] > 1 else f[:T, :, 0] for k, f in enumerate(full)]
    return out[0] if fun.n_out() == 1 else out


#: Frames per evaluation of a long trajectory: ``fun.map`` is built once per Function and size
#: (building a map costs time in proportion to its size), then reused chunk after chunk.
CHUNK = 128


@functools.lru_cache(maxsize=64)
def _mapped(fun, n):
    """``fun.map(n)`` and, per output, the (row, column) indices of its nonzeros (None if dense)."""
    mapped = fun.map(n, "serial")
    scatter = []
    for k in range(mapped.n_out()):
        sp = mapped.sparsity_out(k)
        scatter.append(None if sp.is_dense() else tuple(np.asarray(v, dtype=np.intp) for v in sp.get_triplet()))
    return mapped, scatter


def _into_numpy(fun, scatter, inputs):
    """Dense numpy outputs of ``fun`` on dense numpy inputs, through a function buffer: the
    outputs' nonzeros are written straight into numpy arrays (no ``DM`` in between, whose
    conversion costs more than the evaluation of a large trajectory); ``scatter`` from :func:`_mapped`."""
    buffer, run = fun.buffer()
    keep = []
    for k, x in enumerate(inputs):
        if fun.size_in(k) != x.shape or not fun.sparsity_in(k).is_dense():
            raise ValueError(f"input {k} of {fun.name()} must be dense of shape {fun.size_in(k)}, got {x.shape}")
        x = np.asfortranarray(x, dtype=np.float64)
        keep.append(x)
        buffer.set_arg(k, memoryview(x.T))  # x.T: C-contiguous, the same column-major bytes
    nonzeros = [np.empty(fun.nnz_out(k)) for k in range(fun.n_out())]
    for k, nz in enumerate(nonzeros):
        buffer.set_res(k, memoryview(nz))
    run()
    out = []
    for k, nz in enumerate(nonzeros):
        sp = fun.sparsity_out(k)
        if scatter[k] is None:
            out.append(nz.reshape(sp.shape, order="F"))
        else:
            dense = np.zeros(sp.shape)
            dense[scatter[k]] = nz
            out.append(dense)
    return out


def homogeneous(p, R, names, single=False):
    """Placements as 4x4 transforms keyed by name.

    Parameters
    ----------
    p : numpy.ndarray, shape (T, 3, n)
        Origins, m.
    R : numpy.ndarray, shape (T, 3, 3 n)
        Rotations side by side.
    names : sequence of str, length n
    single : bool
        Return (4, 4) per name (for T = 1) instead of (T, 4, 4).
    """
    out = {}
    for k, name in enumerate(names):
        T = np.tile(np.eye(4), (p.shape[0], 1, 1))
        T[:, :3, :3] = R[:, :, 3 * k : 3 * k + 3]
        T[:, :3, 3] = p[:, :, k]
        out[name] = T[0] if single else T
    return out
