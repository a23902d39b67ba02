"""Optimal marker inverse kinematics: weighted marker least squares with joint limits.

Per frame or over the whole trajectory (with a smoothness term), missing markers simply
absent, solved with IPOPT on exact derivatives of Pinocchio's forward kinematics; {BH} may
be refined per frame from every base-fixed marker (a Cayley-vector rotation and a
translation of the cluster frame of Algorithm 2.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse

from hand_ocp import checks
from hand_ocp.symbolic import iterations

#: Bounds of the {BH} correction: Cayley vector (about ±53°) and translation, m.
CAYLEY_BOUND = 0.5
SHIFT_BOUND = 0.05
#: Residuals are formed in mm so IPOPT's tolerances stay meaningful.
RESIDUAL_SCALE = 1e3


def _triplet_dm(n, rows, cols, vals):
    """An n x n sparse DM from triplets (duplicates summed)."""
    M = scipy.sparse.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsc()
    M.sum_duplicates()
    return ca.DM(ca.Sparsity(n, n, M.indptr.tolist(), M.indices.tolist()), M.data.tolist())


def cayley(c):
    """Rotation matrix of the Cayley vector ``c`` (CasADi), smooth and exactly orthogonal."""
    C = ca.skew(c)
    return ca.SX.eye(3) + 2.0 / (1.0 + ca.dot(c, c)) * (C + ca.mtimes(C, C))


@dataclass(frozen=True)
class _MarkerProblem:
    """The per-frame pieces: decision vector z = (q, c, p), its bounds and the frame cost."""

    nz: int
    n_markers: int
    lower: np.ndarray
    upper: np.ndarray
    residual: ca.Function  # (z, X, W) -> sqrt(W)-weighted residuals, mm
    cost: ca.Function  # (z, X, W) -> sum of squared residuals, mm²


def _marker_problem(hand, markers, estimate_base, locked):
    nq, n = hand.nq, len(markers)
    nb = 6 if estimate_base else 0
    zs = ca.SX.sym("z", nq + nb)
    X_hat = hand.marker_positions_fun(markers)(zs[:nq])
    if estimate_base:
        X_hat = ca.mtimes(cayley(zs[nq : nq + 3]), X_hat) + ca.repmat(zs[nq + 3 :], 1, n)
    Xm, Wm = ca.SX.sym("X", 3, n), ca.SX.sym("W", 1, n)  # measured markers and their weights x mask
    residual = RESIDUAL_SCALE * (X_hat - Xm)
    cost = ca.Function("marker_cost", [zs, Xm, Wm], [ca.sum2(Wm * ca.sum1(residual**2))])
    weighted = ca.Function("marker_residual", [zs, Xm, Wm], [ca.vec(ca.repmat(ca.sqrt(Wm), 3, 1) * residual)])
    base_lo = [-CAYLEY_BOUND] * 3 + [-SHIFT_BOUND] * 3
    lo = np.concatenate([hand.limits[0], base_lo])[: nq + nb]
    hi = np.concatenate([hand.limits[1], np.negative(base_lo)])[: nq + nb]
    for name in locked:
        lo[hand.joint_names.index(name)] = hi[hand.joint_names.index(name)] = 0.0
    return _MarkerProblem(nq + nb, n, lo, hi, weighted, cost)


def _solve_frames(prob, X, Wv, z_init, opts, warm, progress=None):
    """One NLP per frame, each started from the previous solution unless ``warm``."""
    n = prob.n_markers
    z, P = ca.SX.sym("z", prob.nz), ca.SX.sym("P", 3 * n + n)
    nlp = {"x": z, "p": P, "f": prob.cost(z, ca.reshape(P[: 3 * n], 3, n), P[3 * n :].T)}
    solver = ca.nlpsol("marker_ik", "ipopt", nlp, opts)
    T = X.shape[0]
    Z, status = np.zeros((T, prob.nz)), []
    with checks.interrupt_guard() as interrupted:
        for k in range(T):
            x0 = z_init[k] if warm or k == 0 else Z[k - 1]
            sol = solver(x0=x0, p=np.concatenate([X[k].ravel(order="F"), Wv[k]]), lbx=prob.lower, ubx=prob.upper)
            interrupted()  # Ctrl-C inside IPOPT stops the loop instead of failing one frame
            status.append(solver.stats()["return_status"])
            Z[k] = np.asarray(sol["x"]).ravel()
            if progress is not None:
                progress(k + 1, T)
    return Z, status


def _smoothness_hessian(nz, T, c):
    """Exact Hessian of ``sum_k c_k / 2 |z_{k+1} - z_k|^2`` over the stacked (nz T) vector."""
    rows, cols, vals = [], [], []
    for k in range(T - 1):
        for i in range(nz):
            a, b = k * nz + i, (k + 1) * nz + i
            rows += [a, b, a, b]
            cols += [a, b, b, a]
            vals += [c[k], c[k], -c[k], -c[k]]
    return ca.MX(_triplet_dm(nz * T, rows, cols, vals))


def _solve_trajectory(prob, X, Wv, t, z_init, opts, smoothness, progress=None):
    """One NLP over all frames with a Gauss-Newton Hessian of the marker residuals."""
    T, n, nz = X.shape[0], prob.n_markers, prob.nz
    Zm = ca.MX.sym("Z", nz, T)
    Xp, Wp = ca.MX.sym("X", 3, n * T), ca.MX.sym("W", 1, n * T)
    cost = ca.sum2(prob.cost.map(T)(Zm, Xp, Wp))
    # Gauss-Newton Hessian 2 J^T J of the marker residuals (exact for the smoothness
    # term): the cost is a sum of squares, and this is 3-4x cheaper than AD's Hessian
    zs, Xs, Ws = ca.SX.sym("z", nz), ca.SX.sym("X", 3, n), ca.SX.sym("W", 1, n)
    Jr = ca.jacobian(prob.residual(zs, Xs, Ws), zs)
    gn = ca.Function("marker_gauss_newton", [zs, Xs, Ws], [2.0 * ca.mtimes(Jr.T, Jr)])
    H = ca.diagcat(*ca.horzsplit(gn.map(T)(Zm, Xp, Wp), nz))
    if smoothness and T > 1:
        h = np.diff(t)
        dz = Zm[:, 1:] - Zm[:, :-1]
        scale = RESIDUAL_SCALE**2 * smoothness  # the same mm scaling as the residuals
        cost = cost + scale * ca.sum2(ca.sum1(dz**2) / ca.DM(h).T)
        H = H + _smoothness_hessian(nz, T, 2.0 * scale / h)
    P = ca.vertcat(ca.vec(Xp), ca.vec(Wp))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 0, 1)
    hess = ca.Function("nlp_hess_l", [ca.vec(Zm), P, lam_f, lam_g], [lam_f * ca.triu(H)], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    solver, _callback = iterations.with_progress("marker_ik_trajectory", {"x": ca.vec(Zm), "p": P, "f": cost}, {**opts, "hess_lag": hess}, progress)
    p = np.concatenate([np.concatenate([X[k] for k in range(T)], axis=1).ravel(order="F"), Wv.ravel()])
    with checks.interrupt_guard() as interrupted:
        sol = solver(x0=z_init.ravel(), p=p, lbx=np.tile(prob.lower, T), ubx=np.tile(prob.upper, T))
        interrupted()
    return np.asarray(sol["x"]).reshape(T, nz), [solver.stats()["return_status"]] * T


def _base_correction(Z, nq):
    """``B_k`` (T, 4, 4) from the Cayley vectors and translations after the joint angles."""
    T = Z.shape[0]
    B = np.tile(np.eye(4), (T, 1, 1))
    c = ca.SX.sym("c", 3)
    rot = ca.Function("cayley", [c], [cayley(c)]).map(T)
    B[:, :3, :3] = np.asarray(rot(Z[:, nq : nq + 3].T).full()).reshape(3, T, 3).transpose(1, 0, 2)
    B[:, :3, 3] = Z[:, nq + 3 :]
    return B


def solve_optimal(hand, markers, X_bh, mask, t, weights=None, smoothness=1e-10, mode="trajectory", q0=None, tol=1e-10, max_iter=300, estimate_base=True, locked=(), progress=None):
    """Marker least squares over joint angles and, optionally, a correction of {BH}.

    ``min sum_k sum_i w_i m_ki |B_k X_hat_i(q_k) - X_ki|^2 + lambda sum_k |z_{k+1} - z_k|^2 / h_k``
    with ``z = (q, c, p)``, ``B_k = (R(c_k), p_k)`` a rigid correction of the cluster frame of
    Algorithm 2.1 (Cayley vector ``c``, translation ``p``) when ``estimate_base``: every
    marker fixed in the hand base (the clusters, MCP2, MCP3) then informs {BH}, not only the
    three of the BH cluster.

    Parameters
    ----------
    X_bh : numpy.ndarray, shape (T, n, 3)
        Measured markers in the cluster {BH}, m (NaN allowed where ``mask`` is 0).
    mask : numpy.ndarray of bool, shape (T, n)
    smoothness : float
        ``lambda``, m² s / rad² (trajectory mode).
    mode : {"trajectory", "frame"}
    estimate_base : bool
    locked : sequence of str
        Joints held at 0 (reduced models, :func:`hand_ocp.kinematics.compare_models`).
    progress : callable, optional
        ``progress(k, T)`` after each frame (frame mode), ``progress(i, None)`` after each IPOPT
        iteration (trajectory mode).

    Returns
    -------
    q : numpy.ndarray, shape (T, nq)
    status : list of str
    correction : numpy.ndarray, shape (T, 4, 4)
        ``B_k``: the estimated {BH} in the cluster {BH} (identity when not estimated).
    """
    T, n = mask.shape
    prob = _marker_problem(hand, markers, estimate_base, locked)
    w = np.ones(n) if weights is None else np.asarray(weights, float)
    X = np.nan_to_num(X_bh.transpose(0, 2, 1))  # (T, 3, n)
    Wv = (mask * w[None, :]).astype(float)
    ipopt = {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter}
    if q0 is not None:  # a warm start: do not push it away from the joint limits it sits on
        ipopt.update({"mu_init": 1e-4})
    opts = {"print_time": False, "ipopt": ipopt}
    z_init = np.zeros((T, prob.nz))
    if q0 is not None:
        z_init[:, : hand.nq] = np.asarray(q0, float)
    z_init = np.clip(z_init, prob.lower, prob.upper)
    if mode == "frame":  # small NLPs one after another: the adaptive barrier takes half the iterations
        frame_opts = {**opts, "ipopt": {**ipopt, "mu_strategy": "adaptive"}}
        Z, status = _solve_frames(prob, X, Wv, z_init, frame_opts, warm=q0 is not None, progress=progress)
    else:
        Z, status = _solve_trajectory(prob, X, Wv, t, z_init, opts, smoothness, progress)
    B = _base_correction(Z, hand.nq) if estimate_base else np.tile(np.eye(4), (T, 1, 1))
    return Z[:, : hand.nq], status, B
