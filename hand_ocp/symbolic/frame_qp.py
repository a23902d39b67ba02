"""A compiled per-frame static-optimisation solver: SQP over an exact active-set box QP.

The frame-mode problem of :mod:`hand_ocp.activation_estimation` with the cost exponent 2,
positive weights and free reserves is, after eliminating the reserves
``r = (tau - J^T F(u)) / s`` (``s = 1 / sqrt(W_r)``, so each reserve costs ``r^2``)::

    minimise    phi(u) = sum_i w_i u_i^2 + sum_j ((tau_j - sum_i J_ij F_i(u_i)) / s_j)^2
    subject to  0 <= u <= 1

a box-constrained problem whose only nonlinearity is each path's own force ``F_i(u_i)``
(the rigid-tendon Hill model is affine in ``u`` but for ``ldot_max(u)`` of Eq 3.26).
``frame_qp.c`` solves it frame after frame in one call:

* **SQP** with the exact Hessian ``D + B^T B`` (``B = sqrt(2) S^-1 J^T diag(F')``,
  ``D = diag(2 w - 2 F'' J S^-2 res)``, floored at ``w`` where the curvature term would lower
  it), full steps, until the step is below ``tol_step``;
* each QP by a **primal active-set method**: the subspace minimiser through the Woodbury
  identity (one ``nd x nd`` Cholesky factorisation per iteration), the ratio test fixing the
  first blocking bound, the release of the most wrongly signed multiplier. The QP is strictly
  convex (``D >= w > 0``), so the method terminates at the exact QP minimiser;
* **warm starts**: a frame starts from the previous frame's activations and working set, so a
  smooth motion needs one or two SQP iterations of one or two active-set iterations each.

A frame is converged when the projected-gradient residual ``max_i |u_i - clip(u_i - g_i / D_i,
0, 1)|`` (in units of ``u``) is at most ``tol_kkt``; others are reported (status 1, or 2 when a
QP could not be solved) and the caller solves them with IPOPT.

The solver is generated C: the muscle-force function ``hand_ocp_force(u, l_mt, ldot_mt) ->
(F, dF/du, d2F/du2)`` (CasADi's code generator, from the same Hill expression IPOPT uses)
compiled together with ``frame_qp.c`` and cached on disk by their contents, like every
compiled Function (:mod:`hand_ocp.symbolic.codegen`): once per model and machine, shared by
every process.
"""

from __future__ import annotations

import ctypes
from importlib import resources

import numpy as np

from hand_ocp.symbolic import codegen

FORCE_FUNCTION = "hand_ocp_force"

#: Status codes of :meth:`FrameSolver.solve`.
CONVERGED, NOT_CONVERGED, QP_FAILED = 0, 1, 2

_DOUBLE = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_INT = np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")


def _source():
    return resources.files("hand_ocp.symbolic").joinpath("frame_qp.c").read_text()


class FrameSolver:
    """The compiled solver for one force function (see the module docstring).

    Parameters
    ----------
    force : casadi.Function
        ``(u, l_mt, ldot_mt) -> (F, dF/du, d2F/du2)``, each (n, 1), named ``hand_ocp_force``.
    """

    def __init__(self, force):
        if force.name() != FORCE_FUNCTION or force.n_in() != 3 or force.n_out() != 3:
            raise ValueError(f"the force function must be {FORCE_FUNCTION}(u, l_mt, ldot_mt) -> (F, dF, d2F)")
        self.n = force.size1_in(0)
        source = _source()

        def generated(directory):  # the force function's C first: it defines casadi_real and the rest
            return f'#include "{codegen.generate_c(force, directory).name}"\n\n{source}'

        lib = codegen.compiled_source("frame_qp", generated, key=force.serialize() + source)
        fn = lib.hand_ocp_frames
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_int] * 3 + [_DOUBLE] * 7 + [ctypes.c_int] * 2 + [ctypes.c_double] * 2 + [_DOUBLE, _DOUBLE, _DOUBLE, _INT, _INT, _INT, _DOUBLE, _DOUBLE, _DOUBLE]
        self._lib, self._fn = lib, fn

    def solve(self, l_mt, ldot_mt, J, tau, weights, reserve_unit, u0=None, max_sqp=30, max_qp=None, tol_step=1e-10, tol_kkt=1e-6):
        """Solve T frames in order, each warm-started from the one before.

        Parameters
        ----------
        l_mt, ldot_mt : numpy.ndarray, shape (T, n)
            m, m/s.
        J : numpy.ndarray, shape (T, n, nd)
            Moment arms of the paths about the balanced DoFs, m.
        tau : numpy.ndarray, shape (T, nd)
            The torque the muscles must supply, N·m.
        weights : numpy.ndarray, shape (n,)
            ``w_i > 0``.
        reserve_unit : numpy.ndarray, shape (nd,)
            ``s_j = 1 / sqrt(W_r,j)``, N·m.
        u0 : numpy.ndarray, shape (n,), optional
            Start of the first frame (default 0), and of any frame after one that failed.
        max_sqp, max_qp : int
            SQP iterations per frame; active-set iterations per QP (default ``10 (n + 1)``).
        tol_step : float
            A frame is converged when an SQP step is at most this, in ``u``.
        tol_kkt : float
            ... and its projected-gradient residual at most this, in ``u`` (a guard).

        Returns
        -------
        dict
            ``u`` (T, n); ``r`` (T, nd), reserves in units of ``reserve_unit``; ``F`` (T, n),
            the forces at ``u``, N (all three NaN in a frame that is not converged); ``status`` (T,)
            of :data:`CONVERGED`, :data:`NOT_CONVERGED`, :data:`QP_FAILED`; ``sqp_iterations``,
            ``qp_iterations`` (T,); ``kkt`` (T,), the projected-gradient residual in units of
            ``u``; ``step`` (T,), the last SQP step; ``seconds`` (T,) per frame.
        """
        l_mt, ldot_mt, J, tau = (np.ascontiguousarray(x, dtype=np.float64) for x in (l_mt, ldot_mt, J, tau))
        T, n = l_mt.shape
        nd = tau.shape[1]
        if n != self.n or ldot_mt.shape != (T, n) or J.shape != (T, n, nd) or tau.shape != (T, nd):
            raise ValueError(f"frame solver: shapes l_mt {l_mt.shape}, ldot_mt {ldot_mt.shape}, J {J.shape}, tau {tau.shape} do not fit {self.n} paths")
        weights = np.ascontiguousarray(weights, dtype=np.float64)
        reserve_unit = np.ascontiguousarray(reserve_unit, dtype=np.float64)
        if weights.shape != (n,) or not np.all(weights > 0) or reserve_unit.shape != (nd,) or not np.all(reserve_unit > 0):
            raise ValueError("frame solver: weights and reserve units must be positive, one per path and per DoF")
        u0 = np.zeros(n) if u0 is None else np.ascontiguousarray(u0, dtype=np.float64)
        if u0.shape != (n,) or not np.all(np.isfinite(u0)):
            raise ValueError(f"frame solver: u0 must be {n} finite activations, got shape {u0.shape}")
        out = {"u": np.empty((T, n)), "r": np.empty((T, nd)), "F": np.empty((T, n)), "status": np.empty(T, np.int32), "sqp_iterations": np.empty(T, np.int32),
               "qp_iterations": np.empty(T, np.int32), "kkt": np.empty(T), "step": np.empty(T), "seconds": np.empty(T)}  # fmt: skip
        max_qp = 10 * (n + 1) if max_qp is None else int(max_qp)
        code = self._fn(T, n, nd, l_mt, ldot_mt, J, tau, weights, reserve_unit, u0, int(max_sqp), max_qp, float(tol_step), float(tol_kkt),
                        out["u"], out["r"], out["F"], out["status"], out["sqp_iterations"], out["qp_iterations"], out["kkt"], out["step"], out["seconds"])  # fmt: skip
        if code != 0:
            raise MemoryError("frame solver: could not allocate its working memory")
        return out
