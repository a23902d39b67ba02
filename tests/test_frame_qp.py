"""The compiled active-set frame solver (hand_ocp.symbolic.frame_qp) against IPOPT, a closed form
and its own optimality conditions, all recomputed from the Hand's public methods."""

import math
import warnings

import numpy as np
import pytest

from hand_ocp import activation_estimation, io, musculotendon_dynamics, smoothing_spline
from hand_ocp.names import ACTIVE_SET_SUCCESS, IPOPT_SUCCESS
from hand_ocp.reports import motions, postures
from hand_ocp.symbolic import frame_qp
from hand_ocp.symbolic.evaluate import CHUNK, evaluate

#: The issue's agreement bound between the new solver and IPOPT, in u.
AGREE = 1e-6
W_R = 1e6  # the default reserve weight, per (N·m)^2


@pytest.fixture(scope="module")
def grasp(hand):
    """80 frames (0.8 s) of the realistic D2 grasp file, with v and a fixed once for every solver."""
    t, q, _ = io.read_motion(postures.TASK_FOLDER / "d2_grasp_release.mot", hand.joint_names)
    t, q = t[:80], q[:80]
    fit = smoothing_spline.derivatives(t, q)
    return t, q, fit.v, fit.a


def _estimate(hand, grasp, **options):
    t, q, v, a = grasp
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the grasp needs small reserves: reported, not checked here
        return hand.estimate_activations(t, q, v, a, diagnose=False, **options)


def _phi(hand, grasp, res, u):
    """Per frame: sum u^2 + W_r sum (tau - J^T F(u))^2, the frame problem with its reserves
    eliminated, from public methods only (joint_torque, moment_arms, muscle_force)."""
    _, q, v, a = grasp
    dof = [hand.joint_names.index(d) for d in res.dof_names]
    tau = hand.joint_torque(q, v, a)[:, dof]
    F = hand.muscle_force(np.clip(u, 0.0, 1.0), q, v)
    reserve = tau - np.einsum("tij,ti->tj", hand.moment_arms(q)[:, :, dof], F)
    return np.sum(u**2, axis=1) + W_R * np.sum(reserve**2, axis=1)


def test_active_set_equals_ipopt_and_its_objective_is_never_higher(hand, grasp):
    fast = _estimate(hand, grasp, solver="active-set")
    ref = _estimate(hand, grasp, solver="ipopt", tol=1e-12)
    assert set(fast.status) == {ACTIVE_SET_SUCCESS} and set(ref.status) <= IPOPT_SUCCESS
    assert np.abs(fast.u - ref.u).max() <= AGREE
    assert np.abs(fast.reserve - ref.reserve).max() <= 1e-9  # N·m
    # strictly convex: the minimiser has the lowest objective; both are recomputed the same way, so
    # only rounding (1e-12 of phi ~ 1e2) may put the exact answer above IPOPT's
    phi_fast, phi_ref = _phi(hand, grasp, fast, fast.u), _phi(hand, grasp, ref, ref.u)
    assert np.all(phi_fast <= phi_ref + 1e-12 * phi_ref), (phi_fast - phi_ref).max()
    assert np.abs(fast.tau_mt + fast.reserve - fast.tau).max() < 1e-10  # the reserves close the balance exactly


def test_the_answer_meets_the_optimality_conditions_by_central_differences(hand, grasp):
    """At two frames: the projected gradient of phi (central differences, step 1e-6 in u) vanishes
    on the free paths relative to the curvature, and has the sign of a minimum at the bounds."""
    fast = _estimate(hand, grasp, solver="active-set")
    step = 1e-6
    for k in (10, 60):
        one = tuple(x[k : k + 1] for x in grasp)
        u = fast.u[k : k + 1].copy()
        part = [hand.path_names.index(p) for p in fast.paths]
        base = _phi(hand, one, fast, u)[0]
        for i in part:
            up, down = u.copy(), u.copy()
            up[0, i] += step
            down[0, i] -= step
            f_up, f_down = _phi(hand, one, fast, up)[0], _phi(hand, one, fast, down)[0]
            g = (f_up - f_down) / (2 * step)
            curvature = (f_up - 2 * base + f_down) / step**2  # >= 2 (the u^2 term)
            if 1e-6 < u[0, i] < 1 - 1e-6:
                # rounding of phi (1e-14 x 1e2) over 2 step gives 1e-6 in g; relative to H_ii >= 2 that is 5e-7 in u
                assert abs(g) / curvature < 1e-6, (k, hand.path_names[i], g, curvature)
            elif u[0, i] <= 1e-6:
                assert g > -1e-6 * curvature, (k, hand.path_names[i], g)
            else:
                assert g < 1e-6 * curvature, (k, hand.path_names[i], g)


def test_an_ideal_actuator_on_one_dof_has_the_closed_form_answer(hand):
    """min sum u^2 + W_r r^2 s.t. sum_i a_i u_i + r = tau (a_i = J_i F_max,i), with the
    antagonists (a_i tau <= 0) at u = 0: u_i = a_i tau / (sum_{a tau > 0} a^2 + 1/W_r) and
    r = tau / W_r / (...), at 40 and 80 degrees (extension and flexion torque demanded)."""
    t = np.linspace(0.0, 0.04, 5)
    j = hand.joint_names.index("index_mcp_flex")
    signs = set()
    for degrees in (40, 80):
        q = np.zeros((5, hand.nq))
        q[:, j] = math.radians(degrees)
        z = np.zeros_like(q)
        res = hand.estimate_activations(t, q, z, z, dofs=["index_mcp_flex"], model="ideal", solver="active-set", reserve_warning=1.0)
        tau = hand.joint_torque(q[0], z[0], z[0])[j]
        signs.add(np.sign(tau))
        a = hand.moment_arms(q[0])[:, j] * hand.hill_parameters.max_isometric_force
        agonists = a * tau > 0
        denom = np.sum(a[agonists] ** 2) + 1.0 / W_R
        expected = np.where(agonists, a * tau / denom, 0.0)
        assert 0 < expected.max() < 1.0  # the closed form holds: no path at its upper bound
        if set(res.status) == {ACTIVE_SET_SUCCESS}:
            # forward error of a solve with the Hessian's condition number kappa = 1 + W_r sum a^2
            # (its extreme eigenvalues on the agonists, 2 and 2 kappa): kappa eps max|u|
            bound = (1.0 + W_R * np.sum(a[agonists] ** 2)) * np.finfo(float).eps * expected.max()
            reserve_bound = 1e-15  # N·m
        else:
            # the frames the compiled solver did not converge are IPOPT's (tol 1e-10), whose
            # interior point leaves a path at a bound within sqrt(s_c tol / 2), s_c <= 100
            assert set(res.status) <= IPOPT_SUCCESS, (degrees, res.status)
            bound = math.sqrt(100 * 1e-10 / 2)
            reserve_bound = bound * np.sum(np.abs(a))  # N·m: the reserve closes tau - a . u
        assert np.abs(res.u[0] - expected).max() < bound, (degrees, bound, res.status)
        assert abs(res.reserve[0, 0] - tau / W_R / denom) < reserve_bound, degrees
    assert signs == {-1.0, 1.0}


def test_frames_do_not_depend_on_the_order_they_are_solved_in(hand, grasp):
    """Warm starts only shorten the work: the frames solved backwards give the same answer."""
    t, q, v, a = grasp
    fast = _estimate(hand, grasp, solver="active-set")
    back = _estimate(hand, (t, q[::-1].copy(), v[::-1].copy(), a[::-1].copy()), solver="active-set")
    assert np.abs(back.u[::-1] - fast.u).max() < 1e-9


def test_frames_it_does_not_converge_go_to_ipopt(hand, grasp, monkeypatch):
    """With one SQP iteration allowed, most frames are not converged: IPOPT solves those, the
    statuses say which solver answered, and the answer is the same problem's."""
    fast = _estimate(hand, grasp, solver="active-set")
    solve = frame_qp.FrameSolver.solve
    monkeypatch.setattr(frame_qp.FrameSolver, "solve", lambda self, *args, **kw: solve(self, *args, **{**kw, "max_sqp": 1}))
    mixed = _estimate(hand, grasp, solver="active-set")
    redone = [s for s in mixed.status if s != ACTIVE_SET_SUCCESS]
    assert redone and set(redone) <= IPOPT_SUCCESS and mixed.success.all()
    assert np.abs(mixed.u - fast.u).max() < 1e-4  # IPOPT's tol 1e-10 leaves u within 7e-5 (test_activation_estimation)


def test_the_solver_is_used_only_where_it_applies(hand, grasp):
    cubic = _estimate(hand, grasp, exponent=3)  # "auto": IPOPT
    assert set(cubic.status) <= IPOPT_SUCCESS
    with pytest.raises(ValueError, match="cannot solve this problem: the cost exponent is 3"):
        _estimate(hand, grasp, exponent=3, solver="active-set")
    with pytest.raises(ValueError, match="the reserves are fixed or bounded"):
        _estimate(hand, grasp, solver="active-set", reserve_bounds={"index_mcp_flex": (-0.1, 0.1)})
    with pytest.raises(ValueError, match="solver must be"):
        _estimate(hand, grasp, mode="trajectory", solver="active-set")
    with pytest.raises(ValueError, match="solver must be"):
        _estimate(hand, grasp, solver="qp")


def test_a_frame_with_bad_data_is_reported_and_the_next_ones_still_converge(hand, grasp):
    """NaN in one frame's torque: that frame is not converged and its outputs are NaN (never a
    plausible number), the solver restarts cold for the next frame, which converges; wrong
    shapes are refused."""
    fast = _estimate(hand, grasp, solver="active-set")
    part = [hand.path_names.index(p) for p in fast.paths]
    dof = [hand.joint_names.index(d) for d in fast.dof_names]
    _, q, v, a = grasp
    solver = frame_qp.FrameSolver(musculotendon_dynamics.force_derivatives_fun(hand.hill_parameters.subset(part)))
    J = hand.moment_arms(q)[:, part][:, :, dof]
    l = hand.musculotendon_length(q)[:, part]
    ld = np.einsum("tij,tj->ti", -hand.moment_arms(q), v)[:, part]
    tau = hand.joint_torque(q, v, a)[:, dof]
    tau[30, 2] = np.nan
    out = solver.solve(l, ld, J, tau, np.ones(len(part)), np.full(len(dof), 1e-3))
    assert out["status"][30] != frame_qp.CONVERGED
    assert np.isnan(out["u"][30]).all() and np.isnan(out["r"][30]).all() and np.isnan(out["F"][30]).all()
    assert np.all(out["status"][31:] == frame_qp.CONVERGED)
    ok = np.flatnonzero(out["status"] == frame_qp.CONVERGED)
    assert np.abs(out["u"][ok] - fast.u[ok][:, part]).max() < 1e-9
    with pytest.raises(ValueError, match="do not fit"):
        solver.solve(l[:, :-1], ld, J, tau, np.ones(len(part)), np.full(len(dof), 1e-3))
    with pytest.raises(ValueError, match="must be positive"):
        solver.solve(l, ld, J, tau, np.zeros(len(part)), np.full(len(dof), 1e-3))
    with pytest.raises(ValueError, match="u0 must be"):
        solver.solve(l, ld, J, tau, np.ones(len(part)), np.full(len(dof), 1e-3), u0=np.zeros(3))


def test_a_long_trial_solved_in_threads_gives_the_single_thread_answer(hand, monkeypatch):
    """2400 frames (24 s of the grasp at 100 Hz) cut into two blocks solved in two threads: each
    block's first frame starts cold, and every frame still reaches the same unique optimum."""
    model = hand.pinocchio_model
    t = np.arange(2400) / 100.0
    q, v, a = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    runs = {}
    for threads in (1, 2):
        monkeypatch.setattr(activation_estimation, "ACTIVE_SET_THREADS", threads)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            runs[threads] = hand.estimate_activations(t, q, v, a, diagnose=False)
        assert set(runs[threads].status) == {ACTIVE_SET_SUCCESS}
    assert np.abs(runs[1].u - runs[2].u).max() < 1e-9


def test_long_trajectories_are_evaluated_chunk_by_chunk_exactly(hand):
    """300 states (two chunks of 128 and a padded third) through the batched path equal the
    same Function called state by state."""
    rng = np.random.default_rng(7)
    lo, hi = hand.limits
    q = rng.uniform(lo, hi, size=(300, hand.nq))
    assert 2 * CHUNK < 300 < 3 * CHUNK
    fun = hand.lengths_and_moment_arms_fun()
    lengths, J = evaluate(fun, q)
    assert lengths.shape == (300, hand.n_paths) and J.shape == (300, hand.n_paths, hand.nq)
    for k in (0, 127, 128, 255, 256, 299):
        l_k, J_k = (np.asarray(x.full()) for x in fun(q[k]))
        assert np.array_equal(lengths[k], l_k.ravel()) and np.array_equal(J[k], J_k), k
