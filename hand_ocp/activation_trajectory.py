"""Trajectory mode of activation estimation: one sparse NLP over all frames (thesis Eq 3.31).

The problem, its coupling options (activation dynamics, smoothness) and the reuse of its
solver are described in :mod:`hand_ocp.activation_estimation`, which calls :func:`solve`.
"""

from __future__ import annotations

import hashlib
import time

import casadi as ca
import numpy as np

from hand_ocp import checks
from hand_ocp.names import IPOPT_SUCCESS, USABLE_CORES
from hand_ocp.symbolic import iterations

#: Threads that evaluate the frames of the trajectory NLP (one per core, at most 4).
THREADS = min(4, USABLE_CORES)


def nlp(prob, t, activation_dynamics, tau_act, tau_deact, smoothness):
    """The trajectory NLP (``x``, ``p``, ``f``, ``g``) and its constraint bounds; see the module notes."""
    T, n, nd = t.size, prob.n, prob.nd
    U = ca.MX.sym("U", n, T)
    R = ca.MX.sym("R", nd, T)
    Pm = ca.MX.sym("P", prob.n_params, T)
    # frames side by side, evaluated by one thread per core (with their Jacobian and Hessian):
    # 0.68 s against 0.86 s for 100 frames of the D2 grasp on 2 cores (bench_tasks)
    g = [ca.vec(prob.constraint.map(T, "thread", THREADS)(U, R, Pm))]
    lbg, ubg = [np.zeros(nd * T)], [np.zeros(nd * T)]
    variables = [ca.vec(U), ca.vec(R)]
    if activation_dynamics:
        if T < 2:
            raise ValueError("activation dynamics need at least 2 frames")
        E = ca.MX.sym("E", n, T)
        variables.append(ca.vec(E))
        h = np.diff(t)
        e_, u_ = ca.SX.sym("e", n), ca.SX.sym("u", n)
        blend = 0.5 + 0.5 * ca.tanh((e_ - u_) / 0.1)
        rate = ca.Function("activation_rate", [e_, u_], [(e_ - u_) / (tau_deact + (tau_act - tau_deact) * blend)])
        # backward Euler: u_{k+1} - u_k = h_k udot(e_{k+1}, u_{k+1})
        defect = U[:, 1:] - U[:, :-1] - ca.repmat(ca.DM(h).T, n, 1) * rate.map(T - 1)(E[:, 1:], U[:, 1:])
        g.append(ca.vec(defect))
        lbg.append(np.zeros(n * (T - 1)))
        ubg.append(np.zeros(n * (T - 1)))
        cost = ca.sum2(prob.cost.map(T)(E, R))
    else:
        cost = ca.sum2(prob.cost.map(T)(U, R))
    if smoothness:
        if T < 2:
            raise ValueError("the smoothness penalty needs at least 2 frames")
        h = ca.DM(np.diff(t)).T
        du = (U[:, 1:] - U[:, :-1]) / ca.repmat(h, n, 1)
        cost = cost + smoothness * ca.sum2(ca.sum1(du**2) * h)
    nlp = {"x": ca.vertcat(*variables), "p": ca.vec(Pm), "f": cost, "g": ca.vertcat(*g)}
    return nlp, np.concatenate(lbg), np.concatenate(ubg)


def _solver(prob, t, opts, activation_dynamics, tau_act, tau_deact, smoothness, progress, cached):
    """``(solver, lbg, ubg)`` of the trajectory NLP, built once per problem, frame count, time steps
    (when the dynamics or the smoothness use them) and options: a later trial of the same length
    builds nothing. ``progress`` is re-attached to a reused solver's iteration callback."""
    coupled = bool(activation_dynamics or smoothness)
    steps = hashlib.sha256(np.diff(t).tobytes()).hexdigest() if coupled else None
    key = ("trajectory solver", id(prob), t.size, steps, bool(activation_dynamics), tau_act, tau_deact, float(smoothness), repr(opts), progress is not None)

    def build():
        problem, lbg, ubg = nlp(prob, t, activation_dynamics, tau_act, tau_deact, smoothness)
        report = {"to": progress}
        solver, callback = iterations.with_progress("trajectory_static_optimisation", problem, opts, None if progress is None else lambda k, n: report["to"](k, n))
        return solver, callback, report, lbg, ubg

    solver, callback, report, lbg, ubg = cached(key, build)
    report["to"] = progress
    if callback is not None:
        callback.iteration = 0
    return solver, lbg, ubg


def solve(prob, t, P, opts, activation_dynamics, tau_act, tau_deact, smoothness, start, reserves=True, progress=None, cached=None):
    """The trajectory NLP solved once: ``(U (T, n), R (T, nd) scaled, E or None, status, success,
    iterations, timing)``; ``cached(key, build)`` keeps its solver (see :func:`_solver`)."""
    T, n, nd = t.size, prob.n, prob.nd
    cached = cached or (lambda key, build: build())
    solver, lbg, ubg = _solver(prob, t, opts, activation_dynamics, tau_act, tau_deact, smoothness, progress, cached)
    r_lo, r_hi = prob.reserve_box(reserves)
    lbx, ubx = [np.zeros(n * T), np.tile(r_lo, T)], [np.ones(n * T), np.tile(r_hi, T)]
    if activation_dynamics:
        lbx.append(np.zeros(n * T))
        ubx.append(np.ones(n * T))
    setup = time.perf_counter() - start
    x0 = [np.full(n * T, 0.01), np.zeros(nd * T)] + ([np.full(n * T, 0.01)] if activation_dynamics else [])
    if activation_dynamics or smoothness:
        # start the coupled problem from the uncoupled (per-frame) optimum
        U0, R0, *_ = solve(prob, t, P, opts, False, tau_act, tau_deact, 0.0, time.perf_counter(), reserves, progress, cached)
        x0 = [U0.ravel(), R0.ravel()] + ([U0.ravel()] if activation_dynamics else [])
    tic = time.perf_counter()
    with checks.interrupt_guard() as interrupted:
        sol = solver(x0=np.concatenate(x0), p=P.T.ravel(), lbx=np.concatenate(lbx), ubx=np.concatenate(ubx), lbg=lbg, ubg=ubg)
        interrupted()
    seconds = time.perf_counter() - tic
    stats = solver.stats()
    x = np.asarray(sol["x"]).ravel()
    Uv = x[: n * T].reshape(T, n)
    Rv = x[n * T : n * T + nd * T].reshape(T, nd)
    Ev = x[n * T + nd * T :].reshape(T, n) if activation_dynamics else None
    ok = stats["return_status"] in IPOPT_SUCCESS
    timing = {"setup": setup, "solve": seconds}
    return Uv, Rv, Ev, [stats["return_status"]] * T, np.full(T, ok), np.full(T, stats["iter_count"]), timing
