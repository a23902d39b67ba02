"""Models 4-5: Hill curves (Fig 3.26), tendon slack (Eq 3.28), static optimisation (Eq 3.31)."""

import math
import warnings

import casadi as ca
import numpy as np
import pytest

from hand_ocp import musculotendon_dynamics as md
from hand_ocp.reports import motions, validation


def _f(expr_fn, *args):
    return float(ca.evalf(expr_fn(*[ca.SX(a) for a in args])))


def test_force_length_curves_at_named_points():
    # Eq 3.23: plateau, the four knots, the sigmoid tails
    assert _f(md.active_force_length, 1.0) == pytest.approx(1.0)
    assert _f(md.active_force_length, 0.545) == pytest.approx(4.436 * 0.545 - 2.0674)  # = 0.35 (sigmoid midpoint)
    assert _f(md.active_force_length, 0.5449999) == pytest.approx(0.35, abs=1e-5)
    assert _f(md.active_force_length, 0.8) == pytest.approx(0.8697 * 0.8 + 0.1574)
    assert _f(md.active_force_length, 1.2) == pytest.approx(-1.9056 * 1.2 + 2.965)
    assert _f(md.active_force_length, 1.3999999) == pytest.approx(0.297, abs=1e-3)
    assert _f(md.active_force_length, 1.4) == pytest.approx(0.3)  # 0.6 - 0.6 / 2
    assert _f(md.active_force_length, 0.5) == pytest.approx(0.7 / (1 + math.exp(23.3 * 0.045)))
    # Eq 3.27 (k_pe = 5, eps = 0.6): zero below l_m,o, F_max at 1 + eps
    assert _f(md.passive_force_length, 0.9) == 0.0
    assert _f(md.passive_force_length, 1.0) == 0.0
    assert _f(md.passive_force_length, 1.6) == pytest.approx(1.0)
    # Eq 3.25-3.26: isometric ~1, zero at the maximum shortening velocity, eccentric plateau 1.33
    l_mo = 0.07
    assert _f(md.force_velocity, 1.0, 0.0, l_mo) == pytest.approx(0.1433 / (0.1074 + math.exp(-1.3 * math.sinh(1.64))))
    assert _f(md.force_velocity, 1.0, -5 * l_mo, l_mo) == pytest.approx(0.1433 / (0.1074 + math.exp(-1.3 * math.sinh(-2.8 + 1.64))))
    assert _f(md.force_velocity, 1.0, -5 * l_mo, l_mo) < 0.03
    assert _f(md.force_velocity, 0.0, 10.0, l_mo) == pytest.approx(0.1433 / 0.1074, rel=1e-6)
    # slower muscles at low activation (Eq 3.26): same shortening speed, less force
    assert _f(md.force_velocity, 0.1, -0.1, l_mo) < _f(md.force_velocity, 1.0, -0.1, l_mo)


def test_fig_3_26_is_plotted(tmp_path):
    from hand_ocp.reports import figures as plots

    fig = plots.hill_curves()
    path = plots.save(fig, tmp_path / "fig3_26.png")
    assert path.stat().st_size > 10_000


def test_tendon_slack_gives_unit_length_at_rest(hand):
    np.testing.assert_allclose(hand.normalised_muscle_length(hand.rest_posture), 1.0, atol=1e-12)
    hp = hand.hill_parameters
    assert hp.max_isometric_force.shape == (47,) and np.all(hp.max_isometric_force > 0)


def test_operating_range_of_every_path(hand):
    r = validation.operating_range(hand)
    assert np.all(r["single_min"] >= 0.5) and np.all(r["single_max"] <= 1.7), "Eq 3.29 over single-DoF sweeps"


def test_muscle_force_matches_eq_3_21(hand):
    rng = np.random.default_rng(31)
    q = rng.uniform(hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit)
    v = rng.normal(0, 1, hand.nq)
    u = rng.uniform(0, 1, hand.n_paths)
    F = hand.muscle_force(u, q, v)
    hp = hand.hill_parameters
    l_m = hand.musculotendon_length(q) - hp.tendon_slack_length
    ld = hand.musculotendon_velocity(q, v)
    for i in (0, 8, 25, 40):
        x = l_m[i] / hp.optimal_fiber_length[i]
        ref = hp.max_isometric_force[i] * (
            u[i] * _f(md.active_force_length, x) * _f(md.force_velocity, u[i], ld[i], hp.optimal_fiber_length[i]) + _f(md.passive_force_length, x)
        )
        assert F[i] == pytest.approx(ref, rel=1e-12)
    assert np.allclose(hand.muscle_force(u, q, v, model="ideal"), u * hp.max_isometric_force)


def _hold(hand, degrees):
    t = np.linspace(0.0, 0.04, 5)
    q = np.zeros((5, hand.nq))
    q[:, hand.joint_names.index("index_mcp_flex")] = math.radians(degrees)
    z = np.zeros_like(q)
    return hand.estimate_activations(t, q, z, z, dofs=["index_mcp_flex"], reserves=False)


def test_holding_the_index_mcp_flexed_uses_flexors_and_extended_uses_extensors(hand):
    names = hand.path_names
    for degrees, agonists, antagonists in ((80, ("FDS2", "FDP2"), ("EDC2", "EIP")), (-10, ("EDC2", "EIP"), ("FDS2", "FDP2"))):
        res = _hold(hand, degrees)
        assert res.success.all()
        F = res.F_mt[0]
        assert sum(F[names.index(n)] for n in agonists) > sum(F[names.index(n)] for n in antagonists), degrees
        assert np.abs(res.tau_mt - res.tau).max() <= 1e-6  # N·m, no reserve
        assert np.all(res.reserve == 0)
        assert set(res.paths) == {"FDS2", "FDP2", "EDC2", "EIP", "DI1-T", "DI1-I", "PI1", "LU1"}
        other = [i for i, n in enumerate(names) if n not in res.paths]
        assert np.all(res.u[:, other] == 0)


@pytest.fixture(scope="module")
def thesis_scenario(hand):
    t = np.linspace(0, np.pi, 80)
    q, v, a = motions.sinusoid(hand.joint_names, t, {"index_mcp_flex": (math.radians(45), math.radians(45))}, 2.0)
    return t, q, v, a


def test_frame_and_trajectory_modes_agree(hand, thesis_scenario):
    t, q, v, a = thesis_scenario
    frame = hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flex"])
    traj = hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flex"], mode="trajectory")
    assert frame.success.all() and traj.success.all()
    assert np.abs(frame.u - traj.u).max() < 1e-4


def test_coupling_options_change_the_trajectory(hand, thesis_scenario):
    t, q, v, a = thesis_scenario
    base = hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flex"], mode="trajectory")
    smooth = hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flex"], mode="trajectory", smoothness=1.0)
    dyn = hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flex"], mode="trajectory", activation_dynamics=True)
    assert smooth.success.all() and dyn.success.all()
    roughness = lambda u: (np.diff(u, axis=0) ** 2).sum()  # noqa: E731  what the penalty weighs
    assert roughness(smooth.u) < 0.9 * roughness(base.u)
    assert dyn.e is not None and np.abs(dyn.e - dyn.u).max() > 1e-4  # activation lags excitation
    assert np.abs(dyn.tau_mt + dyn.reserve - dyn.tau).max() < 1e-8
    with pytest.raises(ValueError, match="use mode='trajectory'"):
        hand.estimate_activations(t, q, v, a, smoothness=1.0)


def test_full_hand_grasp_both_modes(hand):
    model = hand.pinocchio_model
    t = np.linspace(0, 2, 201)  # 2 s at 100 Hz
    q, v, a = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # reserves are reported, checked below
        frame = hand.estimate_activations(t, q, v, a)
        traj = hand.estimate_activations(t, q, v, a, mode="trajectory")
    for res in (frame, traj):
        assert res.success.all(), set(res.status)
        assert res.u.shape == (201, 47) and res.reserve.shape == (201, 25)
        assert "thumb_ip_ps" not in res.dof_names  # passive DoF: driven by contact
        assert np.abs(res.tau_mt + res.reserve - res.tau).max() < 1e-6
        assert res.u.min() >= 0 and res.u.max() <= 1
    assert np.abs(frame.u - traj.u).max() < 1e-3
    assert len(frame.timing["per_frame"]) == 201


def test_infeasible_demand_reports_reserves(hand, thesis_scenario):
    t, q, v, a = thesis_scenario
    with pytest.warns(RuntimeWarning, match=r"reserve actuators above 0.001 N·m in \d+ frame\(s\).*index_mcp_flex.*exceeds"):
        res = hand.estimate_activations(t, q, v, 1e5 * a, dofs=["index_mcp_flex"], model="ideal")  # ~8 N·m demanded
    assert np.abs(res.reserve).max() > 0.01
    assert res.success.all()
    assert res.warnings and "exceeds what the muscles can supply" in res.warnings[0]


def test_bad_motions_are_refused(hand, thesis_scenario):
    t, q, v, a = thesis_scenario
    bad = q.copy()
    bad[3, 7] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        hand.estimate_activations(t, bad, v, a)
    with pytest.raises(ValueError, match="strictly increasing"):
        hand.estimate_activations(t[::-1], q, v, a)
    with pytest.raises(ValueError, match="unknown DoF"):
        hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flx"])
    with pytest.raises(ValueError, match="both v and a"):
        hand.estimate_activations(t, q, v)


def test_spline_derivatives(hand, thesis_scenario):
    t, q, v, a = thesis_scenario
    from hand_ocp.activation_estimation import derivatives_from_spline

    vs, as_ = derivatives_from_spline(t, q)
    j = hand.joint_names.index("index_mcp_flex")
    inner = slice(5, -5)
    assert np.abs(vs[inner, j] - v[inner, j]).max() < 0.02 * np.abs(v[:, j]).max()
    assert np.abs(as_[inner, j] - a[inner, j]).max() < 0.1 * np.abs(a[:, j]).max()
