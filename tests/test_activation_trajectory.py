"""Trajectory mode (activation_trajectory): its derivative functions, its blocks, their progress."""

import warnings

import casadi as ca
import numpy as np
import pytest

from hand_ocp import activation_trajectory, io
from hand_ocp.reports import postures


@pytest.fixture(scope="module")
def grasp(hand):
    t, q, _missing = io.read_motion(postures.TASK_FOLDER / "d2_grasp_release.mot", hand.joint_names)
    return t, q


def _run(hand, t, q, monkeypatch=None, seen=None, **options):
    """Trajectory mode on (t, q); with ``seen``, the problem, times and parameters it solved."""
    if seen is not None:
        real = activation_trajectory.solve

        def spy(prob, t_, P, *args, **kwargs):
            seen.update(prob=prob, t=t_, P=P)
            return real(prob, t_, P, *args, **kwargs)

        monkeypatch.setattr(activation_trajectory, "solve", spy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # reserves are reported; not the subject here
        return hand.estimate_activations(t, q, mode="trajectory", diagnose=False, **options)


@pytest.mark.parametrize("smoothness", [0.0, 0.3])
def test_the_trajectory_derivatives_equal_casadis_own_ad_of_the_nlp(hand, grasp, monkeypatch, smoothness):
    """The block-diagonal ``jac_g`` and ``hess_lag`` given to IPOPT equal CasADi's AD of the NLP's
    own ``g`` and Lagrangian (MX, all frames at once) at a seeded random point of 7 real frames of
    the D2 grasp, with a smoothness penalty or without: entries to 1e-9 of the largest (the
    jacobian's are moment arm x force, N·m; both are sums of the same products, so round-off)."""
    seen = {}
    t, q = grasp
    _run(hand, t[40:47], q[40:47], monkeypatch, seen)
    prob, tt, P = seen["prob"], seen["t"], seen["P"]
    problem, _lbg, _ubg, derivatives = activation_trajectory.nlp(prob, tt, False, 0.015, 0.06, smoothness)
    x, p, g, f = problem["x"], problem["p"], problem["g"], problem["f"]
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.numel())
    reference_jac = ca.Function("reference_jac_g", [x, p], [g, ca.jacobian(g, x)])
    reference_hess = ca.Function("reference_hess", [x, p, lam_f, lam_g], [ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])])
    rng = np.random.default_rng(11)
    T, n, nd = tt.size, prob.n, prob.nd
    z = np.hstack([rng.uniform(0.0, 1.0, (T, n)), rng.normal(0.0, 1.0, (T, nd))]).ravel()
    lam = rng.normal(0.0, 1.0, nd * T)
    pv = P.T.ravel()
    g_mine, jac_mine = (np.asarray(m.full()) for m in derivatives["jac_g"](z, pv))
    g_ref, jac_ref = (np.asarray(m.full()) for m in reference_jac(z, pv))
    assert np.abs(g_mine - g_ref).max() <= 1e-12 * max(1.0, np.abs(g_ref).max())
    assert np.abs(jac_mine - jac_ref).max() <= 1e-9 * np.abs(jac_ref).max()
    hess_mine = np.asarray(derivatives["hess_lag"](z, pv, 0.7, lam).full())
    hess_ref = np.asarray(reference_hess(z, pv, 0.7, lam).full())
    assert np.abs(hess_ref).max() > 0 and np.abs(hess_mine - hess_ref).max() <= 1e-9 * np.abs(hess_ref).max()


def test_blocks_cover_the_trial_with_full_blocks():
    B = activation_trajectory.BLOCK
    assert activation_trajectory._blocks(7) == [0] and activation_trajectory._blocks(B) == [0]
    assert activation_trajectory._blocks(2 * B) == [0, B]
    assert activation_trajectory._blocks(2 * B + 11) == [0, B, B + 11]  # the last one overlaps


def test_the_blocks_give_the_optimum_of_the_whole_nlp_and_count_progress_over_all_of_them(hand, grasp, monkeypatch):
    """61 frames of the D2 grasp (three blocks, the last overlapping the second): the blocks'
    answer equals one NLP over all 61 frames (BLOCK raised) to 1e-6 in u and 1e-9 N·m in the
    reserves at IPOPT tol 1e-12 (the problem is strictly convex: one optimum; the tolerance is
    IPOPT's barrier residue near the bounds, see docs/static_optimisation.md); each block's
    frames carry its status and iteration count; progress counts IPOPT iterations 0, 1, 2, ...
    over all blocks (each reports its iterations 0..N)."""
    t, q = grasp
    seen = []
    blocks = _run(hand, t[:61], q[:61], tol=1e-12, progress=lambda k, n: seen.append((k, n)))
    monkeypatch.setattr(activation_trajectory, "BLOCK", 1000)
    whole = _run(hand, t[:61], q[:61], tol=1e-12)
    assert blocks.success.all() and whole.success.all()
    assert np.abs(blocks.u - whole.u).max() <= 1e-6
    assert np.abs(blocks.reserve - whole.reserve).max() <= 1e-9
    assert len(set(whole.iterations)) == 1
    B = 25
    firsts = [blocks.iterations[0], blocks.iterations[B], blocks.iterations[2 * B + 10]]
    assert np.array_equal(blocks.iterations[:B], np.full(B, firsts[0])) and np.array_equal(blocks.iterations[B : 2 * B], np.full(B, firsts[1]))
    assert [k for k, _ in seen] == list(range(len(seen))) and all(n is None for _, n in seen)
    assert len(seen) == sum(k + 1 for k in firsts)


def test_the_warm_started_smoothness_nlp_gives_the_cold_starts_answer(hand, grasp, monkeypatch):
    """The smoothness-penalised NLP warm-started at the uncoupled optimum (WARM_START) reaches
    the optimum of a cold start: 1e-6 in u and 1e-9 N·m in the reserves at IPOPT tol 1e-12 (the
    problem is strictly convex; measured 7e-9 on 200 frames), in fewer iterations."""
    t, q = grasp
    warm = _run(hand, t[30:91], q[30:91], smoothness=1e-3, tol=1e-12)
    monkeypatch.setattr(activation_trajectory, "WARM_START", {})
    cold = _run(hand, t[30:91], q[30:91], smoothness=1e-3, tol=1e-12)
    assert warm.success.all() and cold.success.all()
    assert np.abs(warm.u - cold.u).max() <= 1e-6 and np.abs(warm.reserve - cold.reserve).max() <= 1e-9
    assert warm.iterations[0] < cold.iterations[0]
