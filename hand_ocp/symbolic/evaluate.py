"""Numeric evaluation of a ``casadi.Function`` on one state or on a trajectory."""

from __future__ import annotations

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
        ``(T, rows, cols)`` for trajectories (``fun.map`` over the rows, serially).
    """
    is_matrix = [fun.size_out(k)[1] > 1 if matrix is None else matrix for k in range(fun.n_out())]
    if arrays[0].ndim == 1:
        res = fun(*arrays)
        res = [res] if fun.n_out() == 1 else res
        out = [np.asarray(r.full()) if is_matrix[k] else np.asarray(r.full()).ravel() for k, r in enumerate(res)]
    else:
        T = arrays[0].shape[0]
        res = _into_numpy(fun.map(T, "serial"), [x.T for x in arrays])
        out = []
        for k, r in enumerate(res):
            rows, cols = fun.size_out(k)
            out.append(r.reshape(rows, T, cols).transpose(1, 0, 2) if is_matrix[k] else r.T)
    return out[0] if fun.n_out() == 1 else out


def _into_numpy(fun, inputs):
    """Dense numpy outputs of ``fun`` on dense numpy inputs, through a function buffer: the
    outputs' nonzeros are written straight into numpy arrays (no ``DM`` in between, whose
    conversion costs more than the evaluation of a large trajectory)."""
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
        if sp.is_dense():
            out.append(nz.reshape(sp.shape, order="F"))
        else:
            dense = np.zeros(sp.shape)
            rows, cols = sp.get_triplet()
            dense[np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp)] = nz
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
