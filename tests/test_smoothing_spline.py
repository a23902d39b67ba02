"""The smoothing spline behind v and a: one rule, two implementations, checked against scipy's
independent cubic algorithm, closed forms and known sinusoids at any rate and length."""

import math

import numpy as np
import pytest
from scipy.interpolate import make_smoothing_spline

from hand_ocp import smoothing_spline as ss

W = 2 * math.pi  # 1 Hz, rad/s
AMPLITUDE = 0.5  # rad


def _sinusoid(rate, frames, phase=0.3):
    t = np.arange(frames) / rate
    q = AMPLITUDE * np.sin(W * t + phase) + 0.3
    return t, q, AMPLITUDE * W * np.cos(W * t + phase), -AMPLITUDE * W * W * np.sin(W * t + phase)


@pytest.mark.parametrize("log10_lambda", [-2.0, 0.0, 1.5, 3.0])
def test_a_fixed_cubic_smoothing_equals_scipys_make_smoothing_spline(log10_lambda):
    """With m = 2 the banded B-spline formulation must reproduce scipy's Reinsch-type algorithm
    (same objective, lam in sample units); measured 3e-13 of the peak, bound 1e-10."""
    rng = np.random.default_rng(3)
    t = np.arange(60) * 0.02
    y = np.sin(W * t) + 0.02 * rng.standard_normal(60)
    x = np.arange(60.0)
    ref = make_smoothing_spline(x, y, lam=10.0**log10_lambda)
    fit = ss.derivatives(t, y[:, None], log10_lambda=log10_lambda, order=2)
    for ours, theirs in ((fit.v[:, 0], ref.derivative(1)(x) / 0.02), (fit.a[:, 0], ref.derivative(2)(x) / 0.02**2)):
        assert np.abs(ours - theirs).max() < 1e-10 * np.abs(theirs).max()


def _joints(frames, order, seed_offset=0):
    rng = np.random.default_rng(frames + 10 * order + seed_offset)
    t = np.arange(frames) / 50.0
    return t, np.sin(np.outer(t, rng.uniform(0.5, 3.0, 3)) + rng.uniform(0, 6, 3)) + 0.01 * rng.standard_normal((frames, 3))


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("frames", [5, 7, 12, 40, 120])
@pytest.mark.parametrize("where", [0.0, 0.25, 0.5, 0.75, 1.0])
def test_at_a_given_smoothing_the_fast_path_equals_the_reference(order, frames, where):
    """Banded normal equations with corrections, all joints at once == dense QR per joint, at
    points across the clip's GCV grid: v and a within 1e-10 of ptp(q)/h and ptp(q)/h^2 (the
    largest derivatives the samples can carry; measured <= 2e-11; without the corrections the
    normal equations are 5e-4 of the peak off at lam = 1e10)."""
    t, q = _joints(frames, order)
    grid = ss.lambda_grid(frames, order)
    log10_lambda = float(grid[int(round(where * (grid.size - 1)))])
    h = t[1] - t[0]
    fit = ss.derivatives(t, q, log10_lambda=log10_lambda, order=order)
    for j in range(3):
        _, v, a = ss.gcv_choice_reference(t, q[:, j], order=order, log10_lambda=log10_lambda)
        scale = np.ptp(q[:, j])
        assert np.abs(fit.v[:, j] - v).max() < 1e-10 * scale / h
        assert np.abs(fit.a[:, j] - a).max() < 1e-10 * scale / h**2


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("frames", [40, 120])
def test_the_fast_path_chooses_the_reference_smoothing(order, frames):
    """GCV's choice (trace from the band of the inverse, scores of all joints at once) equals
    the dense rule's (hat matrix Q1 Q1^T) to 1e-5 decade (measured <= 8e-7), so v and a agree
    to 1e-6 of their peaks (measured <= 1.3e-7). Where V is flat (12 noisy frames) the choice
    itself is ill-conditioned: 0.2-0.4 decade apart, v and a 3e-8 apart."""
    t, q = _joints(frames, order)
    fit = ss.derivatives(t, q, order=order)
    for j in range(3):
        log_lam, v, a = ss.gcv_choice_reference(t, q[:, j], order=order)
        assert abs(fit.log10_lambda[j] - log_lam) < 1e-5
        assert np.abs(fit.v[:, j] - v).max() < 1e-6 * np.abs(v).max()
        assert np.abs(fit.a[:, j] - a).max() < 1e-6 * np.abs(a).max()


def test_the_effective_degrees_of_freedom_reach_their_closed_forms():
    """tr A -> T as lam -> 0 (interpolation; T - tr A = 2.7e-3 at lam = 1e-6 on 30 frames, and
    linear in lam) and -> m = 3 at the top of the clip's grid (a quadratic fit)."""
    t, q, _, _ = _sinusoid(100.0, 30)
    low = ss.derivatives(t, q[:, None], log10_lambda=-9.0).dof[0]
    high = ss.derivatives(t, q[:, None], log10_lambda=float(ss.lambda_grid(30)[-1])).dof[0]
    assert abs(low - 30) < 1e-4 and abs(high - 3) < 1e-3


RATES_AND_LENGTHS = [(rate, frames) for rate in (10.0, 30.0, 100.0, 1000.0, 10000.0) for frames in (5, 6, 8, 20, 200, 2000)]


@pytest.mark.parametrize("rate, frames", RATES_AND_LENGTHS)
def test_a_sinusoid_keeps_v_and_a_within_5_percent_at_any_rate_and_length(rate, frames):
    """Interior frames (all but the first and last two, which carry the natural end
    conditions): v and a within 5 % of their amplitudes, for three phases. Before: 10 Hz x 2000
    frames lost 95 % of a (GCV chose a near-linear fit), 1 kHz x 200 frames 100 % (seconds as
    the spline's unit), 5 frames 7-19 % (the cubic's a = 0 end conditions)."""
    for phase in (0.3, 1.2, 2.0):
        t, q, v, a = _sinusoid(rate, frames, phase)
        fit = ss.derivatives(t, q[:, None])
        inner = slice(2, -2)
        assert np.abs(fit.v[inner, 0] - v[inner]).max() < 0.05 * AMPLITUDE * W
        assert np.abs(fit.a[inner, 0] - a[inner]).max() < 0.05 * AMPLITUDE * W * W


@pytest.mark.parametrize("rate, frames", [(100.0, 200), (1000.0, 2000)])
def test_noisy_angles_keep_their_acceleration(rate, frames):
    """0.1 deg of white noise on a 1 Hz motion: v within 5 %, a within 10 % of their amplitudes
    over the middle 80 % (GCV's smoothing reaches further in than the end conditions). The
    cubic spline with GCV loses 12 % (100 Hz) and 94 % (1 kHz) of a on the same data."""
    rng = np.random.default_rng(7)
    t, q, v, a = _sinusoid(rate, frames)
    fit = ss.derivatives(t, (q + np.radians(0.1) * rng.standard_normal(frames))[:, None])
    inner = slice(frames // 10, -(frames // 10))
    assert fit.notes == ()
    assert np.abs(fit.v[inner, 0] - v[inner]).max() < 0.05 * AMPLITUDE * W
    assert np.abs(fit.a[inner, 0] - a[inner]).max() < 0.10 * AMPLITUDE * W * W


def test_data_that_cannot_support_the_derivatives_are_named():
    # 5 frames: GCV is not used (too few residual degrees of freedom), the spline interpolates
    t, q, _, _ = _sinusoid(100.0, 5)
    assert "too few to choose the smoothing" in ss.derivatives(t, q[:, None]).notes[0]
    # noise at 10 kHz asks for more smoothing than the spline holds at this rate
    rng = np.random.default_rng(2)
    t, q, _, _ = _sinusoid(10000.0, 4000)
    fit = ss.derivatives(t, (q + 0.002 * rng.standard_normal(4000))[:, None], names=["index_mcp_flex"])
    assert fit.notes and fit.notes[0].startswith("index_mcp_flex: the smoothing is at the top of its range")
    # 4 samples per period: the acceleration is not resolved (7 % off at interior frames)
    t = np.arange(40) / 4.0
    fit = ss.derivatives(t, np.sin(W * t + 0.4)[:, None])
    assert any("not resolved by the sampling" in n for n in fit.notes)
    # 2.5 samples per period: GCV takes the motion for noise, and says so
    t = np.arange(40) / 2.5
    assert "GCV found no motion above the noise" in ss.derivatives(t, np.sin(W * t + 0.4)[:, None]).notes[0]
    # a well-sampled clean motion has no note
    t, q, _, _ = _sinusoid(100.0, 100)
    assert ss.derivatives(t, q[:, None]).notes == ()


def test_inputs_that_give_no_derivatives_are_refused():
    t = np.arange(10) / 100.0
    with pytest.raises(ValueError, match="at least 5 frames"):
        ss.derivatives(t[:4], np.zeros((4, 1)))
    with pytest.raises(ValueError, match=r"non-finite values in column\(s\) \[1\]"):
        ss.derivatives(t, np.column_stack([t, np.where(t > 0.05, np.nan, t)]))
    with pytest.raises(ValueError, match="strictly increasing"):
        ss.derivatives(t[::-1], np.zeros((10, 1)))
    with pytest.raises(ValueError, match="log10_lambda must be finite"):
        ss.derivatives(t, t[:, None], log10_lambda=-np.inf)
    constant = ss.derivatives(t, np.column_stack([t, np.ones(10)]))
    assert np.all(constant.v[:, 1] == 0) and np.all(constant.a[:, 1] == 0) and np.isnan(constant.log10_lambda[1])
