"""Joint velocities and accelerations from sampled angles: a quintic smoothing spline whose
smoothing is chosen by generalised cross-validation (GCV).

For each joint angle ``y_i = q(t_i)`` the spline ``f`` minimises::

    sum_i (y_i - f(x_i))^2  +  lam * integral f'''(x)^2 dx          (x = (t - t_0) / h)

over all functions: the minimiser is a natural spline of degree 5 with knots at the samples
(Woltring 1986's GCVSPL with ``m = 3``, the spline OpenSim's ``GCVSpline`` and its tools use for
coordinate derivatives). ``x`` is time in sample units (``h`` the median step), so that the
smoothing choice does not depend on the sampling rate. ``lam`` minimises the GCV score::

    V(lam) = n |(I - A(lam)) y|^2 / (n - tr A(lam))^2                  (Craven & Wahba 1979)

with ``A`` the hat matrix, on a grid of ``log10 lam`` (``LOG10_LAMBDA``, 0.5 decade) refined by
a parabola through the grid minimum and its neighbours. Why degree 5 and not 3: a natural cubic
spline forces ``f'' = 0`` at both ends, which costs short clips 7-19 % of their acceleration
(1 Hz sinusoid, 5 frames at 10-100 Hz, measured with ``scipy.interpolate.make_smoothing_spline``);
the quintic's natural end conditions act on ``f'''`` and ``f''''`` instead.

Two implementations of one rule:

* :func:`gcv_choice_reference` builds dense matrices for one joint (basis from
  ``scipy.interpolate.BSpline``, penalty by Gauss quadrature of its third derivatives) and
  solves the penalised least squares by QR, so the hat matrix is ``Q1 Q1^T`` with no normal
  equations. It defines the rule; use it for checks on short clips (O(T^3)).
* :func:`derivatives` is the fast path: one banded Cholesky factorisation per grid value shared
  by every joint (the matrices depend only on the time grid), the hat-matrix trace from the
  band of the inverse (Hutchinson & de Hoog 1985's recursion), all joints and all grid values
  solved at once: their columns side by side in each sparse product, and the banded solves and
  the recursion in one call of compiled C each (``hand_ocp/symbolic/banded.c``, compiled once
  per machine). Tested equal to the reference to 1e-10.

References
----------
Craven P., Wahba G. (1979) Smoothing noisy data with spline functions. Numer. Math. 31:377-403.
Hutchinson M. F., de Hoog F. R. (1985) Smoothing noisy data with spline functions. Numer. Math.
47:99-106.
Woltring H. J. (1986) A Fortran package for generalized, cross-validatory spline smoothing and
differentiation. Adv. Eng. Software 8:104-113.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from importlib import resources

import numpy as np
from scipy import sparse
from scipy.interpolate import BSpline
from scipy.linalg import cholesky_banded

from hand_ocp.symbolic import codegen

PENALTY_ORDER = 3  #: m, the penalised derivative: a quintic spline (degree 2m - 1)
#: GCV grid, log10 of lam in sample units. The top end keeps the banded solve accurate (its
#: condition number grows like lam); lam = 1e10 is a cut-off near 0.02 rad per sample, 34 Hz at
#: 10 kHz and 3.4 Hz at 1 kHz. A choice at the top end is reported.
LOG10_LAMBDA = np.arange(-6.0, 10.0 + 1e-9, 0.5)
#: A clip of T frames is searched up to lam = (T / pi)^(2m) x 10^CLIP_MARGIN: the cut-off then
#: has a period 10^(CLIP_MARGIN / 2m) times 2 T, the fit is the least-squares quadratic to within
#: rounding, and larger lam only worsens the condition number.
CLIP_MARGIN = 2.0


def lambda_grid(frames, order=PENALTY_ORDER):
    """The GCV grid for a clip (log10 lam, sample units), a prefix of ``LOG10_LAMBDA``."""
    top = min(LOG10_LAMBDA[-1], 2 * order * np.log10(frames / np.pi) + CLIP_MARGIN)
    return LOG10_LAMBDA[LOG10_LAMBDA <= top + 1e-9]
#: A spline acceleration that differs from the second difference of the fitted values by more
#: than this fraction of its peak (interior frames) is not resolved by the sampling. Measured on
#: clean sinusoids (12-200 frames, 7 phases): the gap is 13 % at 5 samples per period, where the
#: interior acceleration error reaches 5 %; 20 % and 7 % at 4 samples, 5 % and 2.7 % at 8.
UNRESOLVED = 0.12
MIN_FRAMES = 5
#: Below ``2 m`` frames GCV has too few residual degrees of freedom (T - m) to tell noise from
#: motion (on 5 frames of a clean 1 Hz sinusoid at 10 Hz it chose smoothing that cost 11 % of the
#: middle frame's acceleration; interpolation costs at most 3.2 %): the spline interpolates.


@dataclass(frozen=True)
class SplineDerivatives:
    """Velocities, accelerations and how they were obtained.

    Attributes
    ----------
    v : numpy.ndarray, shape (T, nq)
        First derivative, rad/s (input units per second).
    a : numpy.ndarray, shape (T, nq)
        Second derivative, rad/s².
    log10_lambda : numpy.ndarray, shape (nq,)
        Smoothing used per joint (sample units); NaN for a constant joint.
    dof : numpy.ndarray, shape (nq,)
        Effective degrees of freedom ``tr A`` (3 = a quadratic, T = interpolation).
    notes : tuple of str
        Why the data may not support the derivatives, one sentence per joint concerned.
    """

    v: np.ndarray
    a: np.ndarray
    log10_lambda: np.ndarray
    dof: np.ndarray
    notes: tuple


def _knots(x, degree):
    return np.concatenate([np.repeat(x[0], degree + 1), x[1:-1], np.repeat(x[-1], degree + 1)])


def _difference(knots, k):
    """Sparse map from degree-k B-spline coefficients to those of their derivative."""
    n = knots.size - k - 1
    scale = k / (knots[k + 1 : k + n] - knots[1:n])
    return sparse.diags([-scale, scale], [0, 1], shape=(n - 1, n), format="csr")


def _gauss_points(x):
    """3-point Gauss-Legendre nodes and weights per interval: exact for the squared m-th
    derivative of a spline of degree 2m - 1 up to m = 3 (a polynomial of degree 2m - 2)."""
    nodes, weights = np.polynomial.legendre.leggauss(3)
    mid, half = (x[1:] + x[:-1]) / 2, (x[1:] - x[:-1]) / 2
    return (mid[:, None] + half[:, None] * nodes).ravel(), (half[:, None] * weights).ravel()


def _lower_band(matrix, size, band):
    """LAPACK lower band storage ``ab[d, i] = M[i + d, i]`` of a sparse symmetric matrix."""
    ab = np.zeros((band + 1, size))
    for d in range(band + 1):
        ab[d, : size - d] = matrix.diagonal(-d)
    return ab


class _Grid:
    """Everything that depends on the time grid only: basis, normal matrix, penalty."""

    def __init__(self, x, order):
        self.order, self.degree = order, 2 * order - 1
        self.x, self.t = x, _knots(x, self.degree)
        self.size = x.size + self.degree - 1
        self.basis = BSpline.design_matrix(x, self.t, self.degree).tocsr()
        xg, wg = _gauss_points(x)
        chain = sparse.identity(self.size, format="csr")
        for i in range(order):  # coefficients of the order-th derivative
            knots = self.t[i : self.t.size - i]
            chain = _difference(knots, self.degree - i) @ chain
        phi = BSpline.design_matrix(xg, self.t[order:-order], self.degree - order).tocsr() @ chain
        self.root = (sparse.diags(np.sqrt(wg)) @ phi).tocsr()  # penalty = root^T root
        self.basis_t, self.root_t = self.basis.T.tocsr(), self.root.T.tocsr()  # transposed once, not per solve
        self.gram = _lower_band((self.basis.T @ self.basis).tocsr(), self.size, self.degree)
        self.penalty = _lower_band((self.root.T @ self.root).tocsr(), self.size, self.degree)

    def factor(self, lam):
        return cholesky_banded(self.gram + lam * self.penalty, lower=True, check_finite=False)

    def solve(self, factor, lam, y):
        """Coefficients for data ``y`` (T, k) at one smoothing (:func:`_solve_all`)."""
        return _solve_all(self, factor[None], np.array([lam]), y)[0]


def _kernels():
    """The batched banded kernels (``banded.c``), compiled once per machine."""
    if "lib" not in _KERNELS:
        lib = codegen.compiled_source("banded", resources.files("hand_ocp.symbolic").joinpath("banded.c").read_text())
        lib.hand_ocp_cho_solve_banded.argtypes = [ctypes.c_int] * 3 + [_DOUBLE, ctypes.c_int, _DOUBLE]
        lib.hand_ocp_band_of_inverse.argtypes = [ctypes.c_int] * 3 + [_DOUBLE, _DOUBLE]
        lib.hand_ocp_cho_solve_banded.restype = lib.hand_ocp_band_of_inverse.restype = None
        _KERNELS["lib"] = lib
    return _KERNELS["lib"]


_KERNELS = {}
_DOUBLE = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")


def _cho_solve(chol, rhs):
    """``rhs`` (n_lambda, N, k) overwritten by ``(L L^T)^-1 rhs`` for each factor (n_lambda, band + 1, N)."""
    _kernels().hand_ocp_cho_solve_banded(chol.shape[0], chol.shape[1] - 1, chol.shape[2], chol, rhs.shape[2], rhs)


def _solve_all(grid, chol, lam, y):
    """Coefficients (n_lambda, N, k) for data ``y`` (T, k) at every smoothing ``lam`` (n_lambda,)
    with its factor: the normal equations, then two corrections from the least-squares residual
    (Björck's corrected semi-normal equations). The normal matrix's condition number grows like
    lam; the corrections bring the derivatives to the QR solution's accuracy (measured 1e-10 of
    the peak up to lam = 1e10, against 5e-4 without them). All smoothing values share each sparse
    product (their columns side by side) and one call of the banded solve."""
    chol = np.ascontiguousarray(chol)
    n_lam, size, k = chol.shape[0], grid.size, y.shape[1]
    c = np.repeat((grid.basis_t @ y)[None], n_lam, axis=0)
    _cho_solve(chol, c)
    data, scale = np.tile(y, (1, n_lam)), np.repeat(lam, k)
    for _ in range(2):
        flat = c.transpose(1, 0, 2).reshape(size, n_lam * k)
        residual = grid.basis_t @ (data - grid.basis @ flat) - (grid.root_t @ (grid.root @ flat)) * scale
        step = np.ascontiguousarray(residual.reshape(size, n_lam, k).transpose(1, 0, 2))
        _cho_solve(chol, step)
        c += step
    return c


def _band_of_inverse(chol):
    """Band of ``(L L^T)^-1`` (as many off-diagonals as ``L``) for a batch of banded Cholesky
    factors.

    ``chol`` has shape (n_lambda, band + 1, N) in lower storage; the result ``S[:, d, i]`` is
    ``Sigma[i, i + d]``. Hutchinson & de Hoog's recursion, from the last row up (``banded.c``).
    """
    n_lam, rows, size = chol.shape
    sigma = np.zeros((n_lam, rows, size + rows - 1))
    _kernels().hand_ocp_band_of_inverse(n_lam, rows - 1, size, np.ascontiguousarray(chol), sigma)
    return sigma[:, :, :size]


def _trace(grid, sigma):
    """tr A = tr(M^-1 B^T B) from the band of M^-1, per grid value."""
    weights = np.vstack([grid.gram[:1], 2 * grid.gram[1:]])
    return np.einsum("ldi,di->l", sigma, weights)


def _refine(log_lam, score):
    """Parabolic vertex of log V around the grid minimum (in log10 lam); flags the top end."""
    k = int(np.argmin(score))
    if k == 0 or k == log_lam.size - 1:
        return float(log_lam[k]), k == log_lam.size - 1
    f0, f1, f2 = np.log(score[k - 1 : k + 2])
    curvature = f0 - 2 * f1 + f2
    step = log_lam[1] - log_lam[0]
    shift = 0.5 * (f0 - f2) / curvature if curvature > 0 else 0.0
    return float(log_lam[k] + step * np.clip(shift, -1.0, 1.0)), False


def _sample_units(t):
    t = np.asarray(t, dtype=float).ravel()
    if t.size < MIN_FRAMES:
        raise ValueError(f"v and a from a smoothing spline need at least {MIN_FRAMES} frames; pass v and a")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("t must be finite and strictly increasing")
    h = float(np.median(np.diff(t)))
    if not h >= 1e-6:
        raise ValueError(f"the time step {h:g} s is below 1 µs: v and a cannot be estimated from it (is the time column in seconds?)")
    return (t - t[0]) / h, h


def gcv_choice_reference(t, y, order=PENALTY_ORDER, log10_lambda=None):
    """The smoothing rule on one joint, with dense matrices (the definition; O(T^3)).

    Parameters
    ----------
    t : numpy.ndarray, shape (T,)
        s.
    y : numpy.ndarray, shape (T,)
        Samples of one joint angle.
    order : int
        m, the penalised derivative (3: quintic; 2: cubic, as ``make_smoothing_spline``).
    log10_lambda : float, optional
        Fix the smoothing instead of choosing it.

    Returns
    -------
    log10_lambda : float
        Sample units.
    v, a : numpy.ndarray, shape (T,)
        Derivatives of the spline at that smoothing, per second and per second squared.
    """
    x, h = _sample_units(t)
    degree = 2 * order - 1
    basis = BSpline(_knots(x, degree), np.eye(x.size + degree - 1), degree)
    b = basis(x)
    xg, wg = _gauss_points(x)
    root = np.sqrt(wg)[:, None] * basis.derivative(order)(xg)  # penalty = root^T root

    def fit(lam):
        """Least squares on [B; sqrt(lam) root] by QR: hat = Q1 Q1^T (Q1 the data rows of Q)."""
        q_, r_ = np.linalg.qr(np.vstack([b, np.sqrt(lam) * root]))
        q1 = q_[: x.size]
        return q1, np.linalg.solve(r_, q1.T @ y)

    log_lam = float(LOG10_LAMBDA[0]) if log10_lambda is None else float(log10_lambda)  # too few frames for GCV: interpolate
    if log10_lambda is None and x.size >= 2 * order:
        scores = []
        grid = lambda_grid(x.size, order)
        for value in grid:
            q1, _ = fit(10.0**value)
            residual = y - q1 @ (q1.T @ y)
            scores.append(x.size * residual @ residual / (x.size - np.sum(q1**2)) ** 2)
        log_lam, _ = _refine(grid, np.array(scores))
    c = fit(10.0**log_lam)[1]
    return log_lam, basis.derivative(1)(x) @ c / h, basis.derivative(2)(x) @ c / h**2


def _choose(grid, y):
    """GCV over the grid for every column of ``y`` at once: log10 lam and top-end flags."""
    values = lambda_grid(grid.x.size, grid.order)
    lam = 10.0**values
    chol = np.stack([grid.factor(value) for value in lam])
    trace = _trace(grid, _band_of_inverse(chol))
    n, k = grid.x.size, y.shape[1]
    coef = _solve_all(grid, chol, lam, y)
    fitted = (grid.basis @ coef.transpose(1, 0, 2).reshape(grid.size, values.size * k)).reshape(n, values.size, k)
    scores = n * np.sum((y[:, None, :] - fitted) ** 2, axis=0) / (n - trace[:, None]) ** 2
    chosen = [_refine(values, scores[:, j]) for j in range(k)]
    return np.array([c[0] for c in chosen]), np.array([c[1] for c in chosen], bool)


def _fit(grid, y, log_lam):
    """Spline coefficients and effective degrees of freedom, one factorisation per value."""
    coef, dof = np.zeros((grid.size, y.shape[1])), np.zeros(y.shape[1])
    values = np.unique(log_lam)
    factors = np.stack([grid.factor(10.0**value) for value in values])
    for factor, trace, value in zip(factors, _trace(grid, _band_of_inverse(factors)), values):
        cols = np.flatnonzero(log_lam == value)
        coef[:, cols] = grid.solve(factor, 10.0**value, y[:, cols])
        dof[cols] = trace
    return coef, dof


def derivatives(t, q, log10_lambda=None, names=None, order=PENALTY_ORDER):
    """First and second time derivatives of every column of ``q`` (fast path of the rule).

    Parameters
    ----------
    t : numpy.ndarray, shape (T,)
        s, strictly increasing, T >= 5, median step >= 1 µs.
    q : numpy.ndarray, shape (T, nq)
        Joint angles, rad (any unit: v and a come out in that unit per s and per s²).
    log10_lambda : float, optional
        Fix the smoothing (sample units) instead of choosing it by GCV; ``-inf`` is not
        accepted, use a low value such as -6 for near-interpolation. Clips shorter than
        ``2 order`` frames are interpolated (``LOG10_LAMBDA[0]``), with a note.
    names : sequence of str, optional
        Column names for the notes.
    order : int
        m, the penalised derivative: 3 (quintic, the default) or 2 (cubic, the spline of
        ``scipy.interpolate.make_smoothing_spline``, for comparison).

    Returns
    -------
    SplineDerivatives
        ``notes`` names the joints whose derivatives the data cannot support: a smoothing at
        the top of the grid (the noise asks for a cut-off below what the spline represents at
        this rate: low-pass filter or decimate first), or an acceleration the sampling does not
        resolve (it differs from the second difference of the fitted values by more than
        ``UNRESOLVED`` of its peak: fewer than about 5 samples per period of the motion), or a
        clip too short for GCV. The first and last two frames carry the spline's natural end
        conditions (third and fourth derivatives zero): a 1 Hz sinusoid at 10 Hz loses 6 % of its
        acceleration on the second frame and up to 40 % on the first; interior frames are
        within 2.4 % from 10 Hz to 10 kHz for any length >= 5.
    """
    x, h = _sample_units(t)
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != x.size:
        raise ValueError(f"q must have shape ({x.size}, nq), got {q.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(q), axis=0))
    if bad.size:
        raise ValueError(f"q has non-finite values in column(s) {bad.tolist()}: v and a cannot be estimated")
    if log10_lambda is not None and not np.isfinite(log10_lambda):
        raise ValueError(f"log10_lambda must be finite, got {log10_lambda!r}")
    names = [f"column {j}" for j in range(q.shape[1])] if names is None else list(names)
    moving = np.flatnonzero(np.ptp(q, axis=0) > 0)
    grid = _Grid(x, order)
    log_lam, dof, top = np.full(q.shape[1], np.nan), np.full(q.shape[1], np.nan), np.zeros(q.shape[1], bool)
    coef, notes = np.zeros((grid.size, q.shape[1])), []
    if moving.size:
        if log10_lambda is None and x.size < 2 * order:
            log10_lambda = float(LOG10_LAMBDA[0])
            notes.append(f"{x.size} frames are too few to choose the smoothing (GCV needs {2 * order}): the spline interpolates, so noise in q passes into v and a")
        if log10_lambda is None:
            log_lam[moving], top[moving] = _choose(grid, q[:, moving])
        else:
            log_lam[moving] = float(log10_lambda)
        coef[:, moving], dof[moving] = _fit(grid, q[:, moving], log_lam[moving])
    spline = BSpline(grid.t, coef, grid.degree)
    v, a = spline.derivative(1)(x) / h, spline.derivative(2)(x) / h**2
    notes += _notes(spline(x), a, h, top, moving, names, lambda_grid(x.size, order)[-1] < LOG10_LAMBDA[-1])
    return SplineDerivatives(v, a, log_lam, dof, tuple(notes))


#: log10 of the smoothing (sample units) that stands for interpolation in :func:`opensim_derivatives`.
OPENSIM_LOG10_LAMBDA = -12.0


def opensim_derivatives(t, q):
    """``(v, a)`` as OpenSim's Static Optimization makes them from sampled coordinates.

    OpenSim (``SimbodyEngine::formCompleteStorages``, then ``StaticOptimization``) fits
    ``GCVSplineSet(5, q)`` with error variance 0, an interpolating quintic natural spline, and
    takes ``u = dq/dt`` from it; then fits a second ``GCVSplineSet(5, ...)`` to the sampled
    ``u`` and takes ``udot`` from that one. Here both splines are this module's quintic
    (``m = 3``, the same penalty and natural end conditions) at ``log10 lambda = -12`` in sample
    units: it departs from the interpolating natural quintic by a part in 1e9 of the peak
    (the departure is linear in lambda; tests/test_osim.py checks it against SciPy's). Any low-pass filtering OpenSim's tool applies
    (``lowpass_cutoff_frequency_for_coordinates``) is the caller's to apply first.

    Parameters
    ----------
    t : numpy.ndarray, shape (T,)
        s, strictly increasing, T >= 5.
    q : numpy.ndarray, shape (T, nq)
        rad.

    Returns
    -------
    v, a : numpy.ndarray, shape (T, nq)
        rad/s and rad/s².
    """
    v = derivatives(t, q, log10_lambda=OPENSIM_LOG10_LAMBDA).v
    return v, derivatives(t, v, log10_lambda=OPENSIM_LOG10_LAMBDA).v


def _notes(fitted, a, h, top, moving, names, clip_limited):
    """Sentences naming the columns whose derivatives the data do not support."""
    why = ("GCV found no motion above the noise: the fit is the least-squares quadratic of the clip, v linear and a constant" if clip_limited
           else "the noise needs a lower cut-off than the spline can hold at this rate; low-pass filter or decimate the angles first")  # fmt: skip
    notes = [f"{names[j]}: the smoothing is at the top of its range ({why})" for j in np.flatnonzero(top)]
    second = (fitted[2:] - 2 * fitted[1:-1] + fitted[:-2]) / h**2  # frames 1 .. T-2
    inner = slice(1, -1)  # frames 2 .. T-3: the end conditions act on the first and last two
    for j in moving:
        spline_a = a[1:-1, j][inner]
        peak = np.abs(spline_a).max()
        gap = np.abs(spline_a - second[inner, j]).max()
        if peak > 0 and gap > UNRESOLVED * peak:
            notes.append(f"{names[j]}: the acceleration is not resolved by the sampling (spline and second difference differ by {100 * gap / peak:.0f} % of its peak; sample faster)")
    return notes
