"""OpenSim's functions of one coordinate as CasADi expressions: ``Constant``, ``LinearFunction``,
``PolynomialFunction``, ``SimmSpline`` (its Forsythe-Malcolm-Moler cubic, ported) and
``MultiplierFunction``. Used for the joint angles of an imported ``CustomJoint`` or coupler
(:mod:`hand_ocp.coordinate_map`) and for a ``MovingPathPoint``'s location
(:mod:`hand_ocp.musculotendon_paths`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np


#: OpenSim's ``TINY_NUMBER``: the smallest knot spacing its SimmSpline divides by.
TINY_NUMBER = 1e-7


def simm_spline_coefficients(x, y):
    """``(b, c, d)`` of OpenSim's ``SimmSpline`` through ``(x, y)``.

    The interpolating cubic of Forsythe, Malcolm & Moler (1977): on ``[x_k, x_k+1]``,
    ``y_k + dx (b_k + dx (c_k + dx d_k))``, with end conditions that match the third
    derivative of the cubic through the first (last) four points; two points give the line.
    """
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = x.size
    if n < 2 or y.shape != x.shape:
        raise ValueError(f"a spline needs at least 2 (x, y) points of equal count, got {x.size} and {y.size}")
    if n == 2:
        slope = (y[1] - y[0]) / max(TINY_NUMBER, x[1] - x[0])
        return np.full(2, slope), np.zeros(2), np.zeros(2)
    h = np.maximum(TINY_NUMBER, np.diff(x))
    diag, rhs = np.zeros(n), np.zeros(n)
    slopes = np.diff(y) / h
    diag[1:-1] = 2 * (h[:-1] + h[1:])
    rhs[1:-1] = slopes[1:] - slopes[:-1]
    diag[0], diag[-1] = -h[0], -h[-1]
    if n > 3:  # third derivative from the divided differences of the end four points
        rhs[0] = (rhs[2] / max(TINY_NUMBER, x[3] - x[1]) - rhs[1] / max(TINY_NUMBER, x[2] - x[0])) * h[0] ** 2 / max(TINY_NUMBER, x[3] - x[0])
        rhs[-1] = -(rhs[-2] / max(TINY_NUMBER, x[-1] - x[-3]) - rhs[-3] / max(TINY_NUMBER, x[-2] - x[-4])) * h[-1] ** 2 / max(TINY_NUMBER, x[-1] - x[-4])
    off = np.append(h, 0.0)  # the symmetric tridiagonal system's off-diagonal
    for i in range(1, n):  # forward elimination
        t = off[i - 1] / diag[i - 1]
        diag[i] -= t * off[i - 1]
        rhs[i] -= t * rhs[i - 1]
    sigma = np.zeros(n)
    sigma[-1] = rhs[-1] / diag[-1]
    for i in range(n - 2, -1, -1):
        sigma[i] = (rhs[i] - off[i] * sigma[i + 1]) / diag[i]
    b = np.empty(n)
    b[:-1] = slopes - h * (sigma[1:] + 2 * sigma[:-1])
    b[-1] = slopes[-1] + h[-1] * (sigma[-2] + 2 * sigma[-1])
    d = np.append(np.diff(sigma) / h, 0.0)
    d[-1] = d[-2]
    return b, 3 * sigma, d


def function_expr(spec, X):
    """OpenSim function ``spec`` of ``X`` (SX): ``("constant", c)``, ``("linear", k, b)``,
    ``("polynomial", coefficients highest power first)``, ``("spline", x, y)`` (SimmSpline,
    extrapolated linearly outside its knots as OpenSim does) or ``("multiplier", s, spec)``."""
    kind = spec[0]
    if kind == "constant":
        return spec[1] + 0 * X  # the type of X (SX or DM)
    if kind == "linear":
        return spec[1] * X + spec[2]
    if kind == "polynomial":
        out = 0 * X
        for c in spec[1]:
            out = out * X + c
        return out
    if kind == "multiplier":
        return spec[1] * function_expr(spec[2], X)
    if kind != "spline":
        raise ValueError(f"unknown function {kind!r}")
    x, y = np.asarray(spec[1], float), np.asarray(spec[2], float)
    b, c, d = simm_spline_coefficients(x, y)
    value = y[-1] + (X - x[-1]) * b[-1]  # beyond the last knot
    for k in range(x.size - 2, -1, -1):
        dx = X - x[k]
        value = ca.if_else(X <= x[k + 1], y[k] + dx * (b[k] + dx * (c[k] + dx * d[k])), value)
    return ca.if_else(X < x[0], y[0] + (X - x[0]) * b[0], value)
