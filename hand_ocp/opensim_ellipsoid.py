"""OpenSim's path wrapping over a ``WrapEllipsoid``, as a cached ``casadi.Function``.

An imported OpenSim model (:mod:`hand_ocp.osim`) must give the lengths OpenSim gives. OpenSim's
ellipsoid path is not the shortest path over the ellipsoid: it is a path in one plane, the
plane chosen by a heuristic. The rules below were read from OpenSim 4.6's
``WrapEllipsoid::wrapLine``, ``findClosestPoint`` and ``CalcDistanceOnEllipsoid`` and are
written here afresh on ``casadi.SX``. In the ellipsoid frame {W} (centre at the origin,
semi-axes ``a``), for a straight segment from ``P`` to ``S``:

1. *Engagement.* No wrap when ``P`` or ``S`` is inside (``sum (x/a)^2 - 1 < -1e-4``, OpenSim's
   ``insideRadius``), when ``P`` and ``S`` are collinear with the centre, or unless the
   segment crosses the surface twice, at ``r1`` and ``r2``.
2. *A surface point c1 that fixes the plane* ("hybrid" method). The chord ``r1 r2`` is
   followed in two ways:

   - Frans: where the line crosses the coordinate plane of the axis most nearly parallel to it,
     the closest surface point in that plane's elliptical section;
   - the fan: ``c1`` from the mean of the 298 unit vectors from the chord points at
     ``i / 300`` (``i = 1 ... 298``) to their closest surface points.

   The two are blended by how parallel the chord is to that axis: Frans above 0.9, the fan
   below 0.7073, linear between, with Frans faded out near the chord's ends. A constrained
   ellipsoid (quadrant ``-y``, ...) mirrors ``c1`` onto its active side, pulled towards the
   dividing plane by the fan's weight. The "midpoint" method takes the closest point of the
   chord's midpoint.
3. *The plane* through ``P``, ``S`` and ``c1``. The tangent points from ``P`` and ``S`` to the
   plane's section, on ``c1``'s side, are OpenSim's: its damped Gauss-Newton search
   (``calcTangentPoint``) pass for pass, which stops at a squared residual of 1e-8 in its
   scaled units (:func:`_gn_tangent`).
4. *The surface path* is OpenSim's polyline: ``N = floor(|r1 - r2| / 1 mm)`` chords (at most
   499, none under 1 mm) between the points where rays from the plane's point on its most
   normal coordinate axis, at equal angles, meet the surface. A constrained ellipsoid whose
   first or last chord turns back goes the other way round.

A closest point to a point ``u`` is ``x_k = a_k^2 u_k / (t + a_k^2)`` with ``t`` a root of
``sum (a_k u_k / (t + a_k^2))^2 = 1``. Every one (the fan's blades, Frans', the blend's, the
flip's) is OpenSim's ``findClosestPoint``'s (:func:`_find_closest`): Newton steps on the
polynomial form from ``t = 0`` inside to ``|f| < 1e-9``, which near the centre can reach
another root than the closest point's, and which stops about 1e-10 m from its root: both are
in OpenSim's length and so in its derivative. The fan's blades and the tangent search's passes
are folded (``casadi.Function.fold``), so compiled code holds each once.

Not reproduced: OpenSim's special cases for points within 2e-13 of a coordinate plane (a set
of measure zero), and the "axial" method, which falls back on the previous evaluation's tangent
points (refused by :mod:`hand_ocp.osim`).

The lengths are piecewise smooth; the moment arms ``-dl/dq`` are exact AD derivatives of them.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from hand_ocp.frozen import readonly

#: OpenSim's ``NUM_FAN_SAMPLES``: fan blades at ``i / 300`` along the chord, ``i = 1 ... 298``.
FAN_SAMPLES = 300
#: OpenSim's ``MU_BLEND_MIN`` and ``MU_BLEND_MAX``: all fan below, all Frans above.
MU_BLEND_MIN, MU_BLEND_MAX = 0.7073, 0.9
#: OpenSim's ``SV_BOUNDARY_BLEND``: Frans fades out within this fraction of the chord's ends.
SV_BOUNDARY_BLEND = 0.3
#: OpenSim's ``desiredSegLength``, m, and its cap on the number of surface chords.
SEGMENT_LENGTH, MAX_SEGMENTS = 0.001, 499
#: OpenSim's ``findClosestPoint``: at most 64 Newton steps per fan blade.
BLADE_STEPS = 64
METHODS = ("hybrid", "midpoint")


def _unit(v):
    return v / ca.norm_2(v)


def _newton(u, a, axes):
    """OpenSim's ``findClosestPoint`` Newton iteration (in its scaled units), for the point
    ``u`` (list of 3 SX) and semi-axes ``a``, over the coordinates ``axes`` (all three, or the
    two of a section ``x_axis = u_axis``): steps on ``f(t) = prod P_k^2 - sum_k a_k^2 u_k^2
    prod_{j != k} P_j^2`` (``P_k = t + a_k^2``) from ``t = 0`` inside (``max a |u|`` outside),
    until ``|f| < 1e-9`` or :data:`BLADE_STEPS` steps. Returns ``(x, converged)``, ``x`` the
    list of 3 coordinates of the point (``u``'s on the other axis)."""
    a2 = [float(a[k]) ** 2 for k in axes]
    c = [a2[i] * u[k] ** 2 for i, k in enumerate(axes)]
    n = len(axes)
    inside = sum((u[k] / float(a[k])) ** 2 for k in axes) < 1
    t = ca.if_else(inside, 0, max(float(a[k]) for k in axes) * ca.sqrt(sum(u[k] ** 2 for k in axes)))
    done = ca.SX(0)
    for _ in range(BLADE_STEPS):
        P = [t + x for x in a2]
        others = [functools.reduce(lambda x, y: x * y, [P[j] for j in range(n) if j != i], ca.SX(1)) for i in range(n)]
        slopes = [sum(functools.reduce(lambda x, y: x * y, [P[j] for j in range(n) if j not in (i, m)], ca.SX(1)) for m in range(n) if m != i) for i in range(n)]
        whole = others[0] * P[0]
        f = whole**2 - sum(c[i] * others[i] ** 2 for i in range(n))
        done = ca.logic_or(done, ca.fabs(f) < 1e-9)
        fp = 2 * (whole * sum(others) - sum(c[i] * others[i] * slopes[i] for i in range(n)))
        t = ca.if_else(done, t, t - f / fp)
    x = [u[0], u[1], u[2]]
    for i, k in enumerate(axes):
        x[k] = a2[i] * u[k] / (t + a2[i])
    return x, done


def _find_closest(u, a, prev, axis=None):
    """OpenSim's ``findClosestPoint`` of ``u`` (SX (3, 1), m) on the ellipsoid of semi-axes ``a``
    (m), computed in its scaled units (``3 / sum(a)`` per m): :func:`_newton` over all three
    coordinates, ``prev`` (m) where it does not converge; with ``axis`` (OpenSim's
    ``specialCaseAxis``), in the section ``x_axis = u_axis``, the last iterate either way."""
    scale = 3.0 / float(np.sum(a))
    us, As = [u[k] * scale for k in range(3)], [float(x) * scale for x in a]
    if axis is not None:
        x, _ = _newton(us, As, [k for k in range(3) if k != axis])
        return ca.vertcat(*x) / scale
    x, done = _newton(us, As, [0, 1, 2])
    return ca.if_else(done, ca.vertcat(*x) / scale, prev)


def _blade_fun(a):
    """One fan blade as OpenSim's ``findClosestPoint`` takes it (semi-axes ``a`` in OpenSim's
    scaled units): Newton steps on ``f(t) = P^2 Q^2 R^2 - a^2 u^2 Q^2 R^2 - ...`` (``P = t + a^2``,
    ...) from ``t = 0`` inside the ellipsoid (``max a |u|`` outside), until ``|f| < 1e-9`` or
    :data:`BLADE_STEPS` steps; unconverged, the previous blade's point stands. From ``t = 0`` a
    point near the centre can reach another root than the closest point's, as OpenSim does.

    ``blade(state[6], x[3]) -> state'``: ``state`` the previous blade's point and the sum of
    the unit vectors so far; ``x`` this blade's chord point.
    """
    state, x = ca.SX.sym("state", 6), ca.SX.sym("x", 3)
    prev, total = state[:3], state[3:]
    found, done = _newton([x[k] for k in range(3)], a, [0, 1, 2])
    point = ca.if_else(done, ca.vertcat(*found), prev)
    return ca.Function("opensim_fan_blade", [state, x], [ca.vertcat(point, total + _unit(point - x))])


@functools.lru_cache(maxsize=None)
def _fan_fun(a):
    """The sum of OpenSim's 298 fan blades' unit vectors, chord point to closest point
    (:func:`_blade_fun`, folded over the blades): ``fan(r1[3], chord[3], c0[3]) -> total[3]``,
    scaled units; ``c0`` is OpenSim's point before the first blade (the closest point in the
    section where the chord crosses x = 0)."""
    r1, chord, c0 = (ca.MX.sym(k, 3) for k in ("r1", "chord", "c0"))
    fractions = ca.DM(np.arange(1, FAN_SAMPLES - 1)[None, :] / FAN_SAMPLES)
    X = ca.repmat(r1, 1, FAN_SAMPLES - 2) + ca.mtimes(chord, fractions)
    blades = _blade_fun(a).fold(FAN_SAMPLES - 2)
    out = blades(ca.vertcat(c0, ca.MX.zeros(3)), X)
    name = "opensim_fan_" + "_".join(f"{x:.6g}" for x in a).replace(".", "p")
    return ca.Function(name, [r1, chord, c0], [out[3:]], {"never_inline": True})


def _plane_point(P, S, a, method):
    """OpenSim's ``c1`` (step 2), before the constrained flip, and the fan's weight."""
    d = P - S
    f1, f2 = d / ca.DM(a), S / ca.DM(a)
    aa, bb, cc = ca.sumsqr(f1), 2 * ca.dot(f1, f2), ca.sumsqr(f2) - 1
    root = ca.sqrt(ca.fmax(bb**2 - 4 * aa * cc, 0))
    r1, r2 = S + (-bb + root) / (2 * aa) * d, S + (-bb - root) / (2 * aa) * d
    chord = r2 - r1
    mid = r1 + 0.5 * chord
    if method == "midpoint":
        return _find_closest(mid, a, ca.SX.zeros(3)), ca.SX(-1), r1, r2
    mu = [ca.fabs(x) for x in ca.vertsplit(_unit(d))]
    best = ca.if_else(mu[1] > mu[0], 1, 0)
    best = ca.if_else(mu[2] > ca.if_else(best == 1, mu[1], mu[0]), 2, best)

    def pick(values):
        return ca.if_else(best == 0, values[0], ca.if_else(best == 1, values[1], values[2]))

    safe = [ca.if_else(ca.fabs(chord[i]) > 0, chord[i], 1) for i in range(3)]
    t = [-r1[i] / safe[i] for i in range(3)]
    sv = [r1 + t[i] * chord for i in range(3)]
    candidates = [_find_closest(sv[i], a, None, axis=i) for i in range(3)]
    frans = pick(candidates)
    t_b, mu_b = pick(t), pick(mu)
    fade = ca.if_else(ca.logic_or(t_b < 0, t_b > 1), 0, ca.if_else(t_b < SV_BOUNDARY_BLEND, t_b / SV_BOUNDARY_BLEND, ca.if_else(t_b > 1 - SV_BOUNDARY_BLEND, (1 - t_b) / SV_BOUNDARY_BLEND, 1)))
    mu_b = ca.if_else(ca.logic_and(mu_b > MU_BLEND_MIN, fade < 1), MU_BLEND_MIN + fade * (mu_b - MU_BLEND_MIN), mu_b)
    # the fan, in OpenSim's scaled units (3 / sum(a) per m; the unit vectors do not change)
    scale = 3.0 / float(np.sum(a))
    total = _fan_fun(tuple(float(x) * scale for x in a))(r1 * scale, chord * scale, candidates[0] * scale)
    # a unit step in OpenSim's scaled units; where it stops short, OpenSim keeps c1 (0 when all fan), or the y candidate in a blend
    fan_start = mid + _unit(total) * (float(np.sum(a)) / 3)
    w = (mu_b - MU_BLEND_MIN) / (MU_BLEND_MAX - MU_BLEND_MIN)
    fan = _find_closest(fan_start, a, ca.SX.zeros(3))
    blended = _find_closest(w * frans + (1 - w) * _find_closest(fan_start, a, candidates[1]), a, frans)
    c1 = ca.if_else(mu_b >= MU_BLEND_MAX, frans, ca.if_else(mu_b <= MU_BLEND_MIN, fan, blended))
    weight = ca.if_else(mu_b >= MU_BLEND_MAX, -1, ca.if_else(mu_b <= MU_BLEND_MIN, 1, 1 - w))
    return c1, weight, r1, r2


def _flip(c1, weight, a, quadrant):
    """OpenSim's flip of ``c1`` onto the active side of a constrained ellipsoid: ``(c1, start)``,
    ``start`` where its tangent-point search begins (``c1`` mirrored, before the pull)."""
    axis, sign = quadrant
    on = c1[axis] >= 0 if sign > 0 else c1[axis] < 0  # DSIGN(x) == sign, DSIGN(0) = +1
    pulled = ca.vertcat(*[-c1[k] * (1 - ca.fmin(weight, 1)) if k == axis else c1[k] for k in range(3)])
    mirrored = ca.vertcat(*[-c1[k] if k == axis else c1[k] for k in range(3)])
    # all fan: pulled onto the dividing plane, where OpenSim's closest point keeps to that plane's section
    flipped = ca.if_else(weight >= 1, _find_closest(pulled, a, None, axis=axis), ca.if_else(weight > 0, _find_closest(pulled, a, pulled), mirrored))
    return ca.if_else(on, c1, flipped), ca.if_else(on, c1, mirrored)


def _tangent(X, y0, rho, e1, e2, a):
    """The tangent point from ``X`` to the plane's section on the ``e2`` side ({W}, m)."""
    Xp = X / ca.DM(a)
    x1, x2 = ca.dot(Xp - y0, e1), ca.dot(Xp - y0, e2)
    base = ca.atan2(x2, x1)
    half = ca.acos(ca.fmin(rho / ca.sqrt(x1**2 + x2**2), 1.0))
    theta = ca.if_else(ca.sin(base + half) > ca.sin(base - half), base + half, base - half)
    return ca.DM(a) * (y0 + rho * (ca.cos(theta) * e1 + ca.sin(theta) * e2))


#: OpenSim's ``calcTangentPoint``: it stops at this squared residual (its scaled units).
TANGENT_TINY = 1e-8
#: Passes of its search unrolled here: outer iterations, damping increases per iteration, step
#: doublings per iteration (measured maxima over arm26 and the test sweeps: see docs/osim.md).
GN_OUTER, GN_DAMPING, GN_DOUBLING = 10, 5, 9


def _gn_residual(p, r, d1, a2, vs, vs4):
    """``calcTangentPoint``'s four residuals: ``r`` in the plane, on the surface, the plane
    ``nr . x + d1 = 0`` tangent at ``r`` and through ``p``; and their sum of squares."""
    nr = 2 * r / a2
    e = [ca.dot(vs, r) + vs4, ca.sum1(r**2 / a2) - 1, ca.dot(nr, r) + d1, ca.dot(nr, p) + d1]
    return e, e[0] ** 2 + e[1] ** 2 + e[2] ** 2 + e[3] ** 2


@functools.lru_cache(maxsize=None)
def _gn_pass_fun(a):
    """One outer iteration of OpenSim's ``calcTangentPoint`` for scaled semi-axes ``a`` (tuple):
    ``z -> z'`` with ``z = (r[3], d1, e[4], ssq, ssqo, alpha, unfinished)`` and the constants
    ``c = (p[3], vs[3], vs4)``; a pass where ``ssq <= TANGENT_TINY`` leaves ``z`` as it is."""
    a2 = ca.DM(np.asarray(a, float) ** 2)
    z, c = ca.SX.sym("z", 12), ca.SX.sym("c", 7)
    r, d1, e, ssq, ssqo, alpha, unfinished = z[0:3], z[3], ca.vertsplit(z[4:8]), z[8], z[9], z[10], z[11]
    p, vs, vs4 = c[0:3], c[3:6], c[6]
    go = ssq > TANGENT_TINY
    D = ca.vertcat(ca.horzcat(vs, 2 * r / a2, 2 * (2 * r) / a2, 2 * p / a2), ca.DM([[0, 0, 1, 1]]))  # d e_j / d (r, d1)_i
    pr = p - r
    pcos = ca.dot(pr / ca.fmax(ca.norm_2(pr), 1e-300), _unit(p))  # the centre is the origin
    dd = ca.if_else(pcos > 0.1, 1 - pcos**100, 1)
    v = -ca.mtimes(D, ca.vertcat(*e))
    H = ca.mtimes(D, D.T)
    diag = ca.diag(H)
    vt = ca.SX.zeros(4)
    for _ in range(GN_DAMPING):  # while the step makes it worse, more damping (the steps add up)
        more = ca.logic_and(go, ssq >= ssqo)
        step = dd * ca.solve(H + ca.diag(diag * alpha), v) / 16.0
        e_try, ssq_try = _gn_residual(p, r + step[:3], d1 + step[3], a2, vs, vs4)
        r, d1, vt = ca.if_else(more, r + step[:3], r), ca.if_else(more, d1 + step[3], d1), ca.if_else(more, step, vt)
        e = [ca.if_else(more, x, y) for x, y in zip(e_try, e)]
        ssqo, ssq, alpha = ca.if_else(more, ssq, ssqo), ca.if_else(more, ssq_try, ssq), ca.if_else(more, 4 * alpha, alpha)
    unfinished = ca.logic_or(unfinished, ca.logic_and(go, ssq >= ssqo))
    alpha = ca.if_else(go, alpha / 8, alpha)
    fakt = ca.SX(0.5)
    for _ in range(GN_DOUBLING):  # while it gets better, the step doubled (added again)
        more = ca.logic_and(go, ssq <= ssqo)
        e_try, ssq_try = _gn_residual(p, r + vt[:3] * 2 * fakt, d1 + vt[3] * 2 * fakt, a2, vs, vs4)
        r, d1 = ca.if_else(more, r + vt[:3] * 2 * fakt, r), ca.if_else(more, d1 + vt[3] * 2 * fakt, d1)
        fakt = ca.if_else(more, 2 * fakt, fakt)
        e = [ca.if_else(more, x, y) for x, y in zip(e_try, e)]
        ssqo, ssq = ca.if_else(more, ssq, ssqo), ca.if_else(more, ssq_try, ssq)
    unfinished = ca.logic_or(unfinished, ca.logic_and(go, ssq <= ssqo))
    e_back, ssq_back = _gn_residual(p, r - vt[:3] * fakt, d1 - vt[3] * fakt, a2, vs, vs4)  # the last doubling undone
    r, d1 = ca.if_else(go, r - vt[:3] * fakt, r), ca.if_else(go, d1 - vt[3] * fakt, d1)
    e = [ca.if_else(go, x, y) for x, y in zip(e_back, e)]
    ssq = ca.if_else(go, ssq_back, ssq)
    ssqo = ca.if_else(go, ssq_back, ssqo)
    out = ca.vertcat(r, d1, *e, ssq, ssqo, alpha, unfinished)
    return ca.Function("opensim_tangent_pass", [z, c], [out], ["z", "c"], ["z_next"])


def _gn_tangent(p, start, a, vs, vs4):
    """OpenSim's ``calcTangentPoint``, pass for pass (MX): the tangent point from ``p`` to the
    plane's section, by its damped Gauss-Newton search from ``start`` (all in its scaled units):
    :data:`GN_OUTER` passes of :func:`_gn_pass_fun`, folded, so compiled code holds the pass
    once. Returns ``(r, unfinished)``; ``unfinished`` is 1 where the search would go on."""
    a2 = ca.DM(np.asarray(a, float) ** 2)
    d1 = -ca.dot(2 * start / a2, start)
    e, ssq = _gn_residual(p, start, d1, a2, vs, vs4)
    z0 = ca.vertcat(start, d1, *e, ssq, ssq, 0.01, 0)
    c = ca.vertcat(p, vs, vs4)
    z = _gn_pass_fun(tuple(float(x) for x in a)).fold(GN_OUTER)(z0, ca.repmat(c, 1, GN_OUTER))
    return z[0:3], ca.logic_or(z[11], z[8] > TANGENT_TINY)


def _ray_points(r1, r2, a, vs, vs4, far, n_points):
    """``a0`` and the points at angles ``k * phi / N`` of OpenSim's surface polyline
    (``CalcDistanceOnEllipsoid``): ``(a0, ar1, vsy, phi)`` and a function of the angle."""
    av = [ca.fabs(vs[k]) for k in range(3)]
    imax = ca.if_else(av[1] > av[0], 1, 0)
    imax = ca.if_else(av[2] > ca.if_else(imax == 1, av[1], av[0]), 2, imax)
    vs_i = ca.if_else(imax == 0, vs[0], ca.if_else(imax == 1, vs[1], vs[2]))
    mu = -vs4 / vs_i
    a0 = ca.vertcat(*[ca.if_else(imax == k, mu, 0) for k in range(3)])
    ar1, ar2 = _unit(r1 - a0), _unit(r2 - a0)
    phi0 = ca.acos(ca.fmin(ca.fmax(ca.dot(ar1, ar2), -1), 1))
    phi = ca.if_else(far, -(2 * np.pi - phi0), phi0)
    vsy = ca.cross(_unit(ca.cross(ar1, ar2)), ar1)
    f2 = a0 / ca.DM(a)

    def at(angle):
        r = ca.cos(angle) * ar1 + ca.sin(angle) * vsy
        f1 = r / ca.DM(a)
        aa, bb, cc = ca.sumsqr(f1), 2 * ca.dot(f1, f2), ca.sumsqr(f2) - 1
        return a0 + (-bb + ca.sqrt(ca.fmax(bb**2 - 4 * aa * cc, 0))) / (2 * aa) * r

    return phi, at


def _polyline(r1, r2, a, vs, vs4, far, n, n_max):
    """OpenSim's surface length from ``r1`` to ``r2`` with ``n`` chords (SX, 1 <= n <= n_max),
    and its first and last interior points (for the wrong-way test)."""
    phi, at = _ray_points(r1, r2, a, vs, vs4, far, n_max)
    points = [at(k * phi / n) for k in range(1, n_max)]
    length, previous = 0, r1
    first, last = r2, r1
    for k in range(1, n_max + 1):
        here = r2 if k == n_max else ca.if_else(k == n, r2, points[k - 1])
        length += ca.if_else(k <= n, ca.norm_2(here - previous), 0)
        previous = ca.if_else(k <= n, here, previous)
        if k < n_max:
            first = points[0] if k == 1 else first
            last = ca.if_else(k == n - 1, points[k - 1], last)
    return length, first, last


def engagement_terms(P, S, radii):
    """OpenSim's tests before an ellipsoid (or sphere) wrap: ``(inside, collinear, crosses,
    l_mid)``: an end inside (``sum (x/a)^2 - 1 < -1e-4``), the ends collinear with the centre,
    the segment crossing the surface twice (at ``S + l (P - S)``, ``0 < l < 1``), and the
    midpoint parameter of those two crossings."""
    A = ca.DM(np.asarray(radii, float))
    inside = ca.logic_or(ca.sumsqr(P / A) - 1 < -1e-4, ca.sumsqr(S / A) - 1 < -1e-4)
    collinear = ca.fabs(ca.dot(_unit(P), _unit(S)) - 1) < 1e-4
    f1, f2 = (P - S) / A, S / A
    aa, bb, cc = ca.sumsqr(f1), 2 * ca.dot(f1, f2), ca.sumsqr(f2) - 1
    disc = bb**2 - 4 * aa * cc
    root = ca.sqrt(ca.fmax(disc, 0))
    l1, l2 = (-bb + root) / (2 * aa), (-bb - root) / (2 * aa)
    crosses = ca.logic_and(disc >= 0, ca.logic_and(ca.logic_and(l1 > 0, l1 < 1), ca.logic_and(l2 > 0, l2 < 1)))
    return inside, collinear, crosses, (l1 + l2) / 2


def max_segments(radii):
    """The most surface chords a path over this ellipsoid can have (``|r1 - r2| <= 2 max a``)."""
    return int(min(MAX_SEGMENTS, np.floor(2 * float(np.max(radii)) / SEGMENT_LENGTH) + 1))


@functools.lru_cache(maxsize=None)
def ellipsoid_segment_fun(radii, quadrant=None, method="hybrid"):
    """OpenSim's wrap of one straight segment over a ``WrapEllipsoid``, a cached Function.

    Parameters
    ----------
    radii : tuple of float
        Semi-axes along x, y, z of {W}, m (OpenSim's ``dimensions``).
    quadrant : tuple of (int, int) or None
        ``(axis, sign)`` of a constrained ellipsoid (``-y`` is ``(1, -1)``), None for ``all``.
    method : {"hybrid", "midpoint"}
        OpenSim's ``PathWrap`` method.

    Returns
    -------
    casadi.Function
        ``ellipsoid_segment(P[3], S[3]) -> (code, wrapped_length, r1[3], r2[3], arc, plane[5])``, with
        ``P``, ``S`` the segment's ends in {W} (m); ``plane`` is ``(vs[3], vs4, far_side)``, the
        plane ``vs . x + vs4 = 0`` and the far-side flag, for drawing. ``code``: 2 where the segment wraps
        (OpenSim's ``mandatoryWrap``), -1 where an end is inside (``insideRadius``), else 0.
        ``wrapped_length = |P r1| + arc + |r2 S|`` (m), ``r1``, ``r2`` the tangent points in {W}
        (m) and ``arc`` the surface length (m), meaningful where ``code == 2``. It is never
        inlined: a path evaluates it as one call node per segment.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    a = np.asarray(radii, float)
    A = ca.DM(a)
    P, S = ca.SX.sym("P", 3), ca.SX.sym("S", 3)
    p1e, p2e = ca.sumsqr(P / A) - 1, ca.sumsqr(S / A) - 1
    inside, collinear, crosses, _ = engagement_terms(P, S, a)
    code = ca.if_else(inside, -1, ca.if_else(ca.logic_and(ca.logic_not(collinear), crosses), 2, 0))
    name = "ellipsoid_segment_" + "_".join(f"{x:.6g}" for x in a).replace(".", "p").replace("-", "m") + ("" if quadrant is None else f"_{'xyz'[quadrant[0]]}{'p' if quadrant[1] > 0 else 'm'}") + f"_{method}"
    engagement = ca.Function(name + "_code", [P, S], [code])
    c1, weight, _, _ = _plane_point(P, S, a, method)
    start = c1
    if quadrant is not None:
        c1, start = _flip(c1, weight, a, quadrant)
    vs = _unit(ca.cross(P - S, P - c1))
    vs4 = -ca.dot(vs, c1)
    plane_fun = ca.Function(name + "_plane", [P, S], [vs, vs4, start])
    # the tangent points by OpenSim's own search, in its scaled units (3 / sum(a) per m), in MX
    f = 3.0 / float(np.sum(a))
    Pm, Sm = ca.MX.sym("P", 3), ca.MX.sym("S", 3)
    vs_m, vs4_m, start_m = plane_fun(Pm, Sm)
    t1, open1 = _gn_tangent(f * Pm, f * start_m, f * a, vs_m, f * vs4_m)
    t2, open2 = _gn_tangent(f * Sm, f * start_m, f * a, vs_m, f * vs4_m)
    R1, R2, U1, U2 = ca.SX.sym("r1", 3), ca.SX.sym("r2", 3), ca.SX.sym("u1"), ca.SX.sym("u2")
    vs, vs4 = ca.SX.sym("vs", 3), ca.SX.sym("vs4")  # the rest takes the plane as given (the fan is evaluated once)
    r1 = ca.if_else(ca.fabs(p1e) < 1e-4, P, R1 / f)
    r2 = ca.if_else(ca.fabs(p2e) < 1e-4, S, R2 / f)
    unfinished = ca.logic_or(ca.logic_and(ca.fabs(p1e) >= 1e-4, U1), ca.logic_and(ca.fabs(p2e) >= 1e-4, U2))
    chord = ca.norm_2(r1 - r2)
    n_max = max_segments(a)
    count = ca.fmin(ca.fmax(ca.floor(chord / SEGMENT_LENGTH), 1), n_max)
    near, first, last = _polyline(r1, r2, a, vs, vs4, 0, count, n_max)
    arc, far_side = near, ca.SX(0)
    if quadrant is not None:  # a wrong-way wrap goes round the far side (OpenSim's far_side_wrap)
        wrong = ca.logic_or(ca.dot(_unit(P - r1), _unit(first - r1)) > 0, ca.dot(_unit(S - r2), _unit(last - r2)) > 0)
        far_side = ca.logic_and(count >= 2, wrong)
        arc = ca.if_else(far_side, _polyline(r1, r2, a, vs, vs4, 1, count, n_max)[0], near)
    arc = ca.if_else(chord < SEGMENT_LENGTH, chord, arc)
    wrapped = ca.norm_2(P - r1) + arc + ca.norm_2(r2 - S)
    wrapped = ca.if_else(unfinished, np.nan, wrapped)  # never a plausible number: NaN where the search is cut short
    # the plane, tangent points and surface path are evaluated only where the segment wraps
    tail = ca.Function(name + "_tail", [P, S, R1, R2, U1, U2, vs, vs4], [ca.vertcat(wrapped, r1, r2, arc, vs, vs4, far_side)])
    path = ca.Function(name + "_path", [Pm, Sm], [tail(Pm, Sm, t1, t2, open1, open2, vs_m, vs4_m)])
    none = ca.Function(name + "_none", [Pm, Sm], [ca.MX.zeros(13)])
    switch = ca.Function.conditional(name + "_switch", [path], none)
    c = engagement(Pm, Sm)
    out = switch(ca.if_else(c == 2, 0, 1), Pm, Sm)
    outputs = [c, out[0], out[1:4], out[4:7], out[7], out[8:13]]
    return ca.Function(name, [Pm, Sm], outputs, ["P", "S"], ["code", "wrapped_length", "r1", "r2", "arc", "plane"], {"never_inline": True})


def ellipsoid_arc(P, S, radii, quadrant=None, method="hybrid", samples=2):
    """(3, samples) points of the wrapped path's surface part in {W} (m), for drawing: the
    polyline's rays at ``samples`` equal angles from ``r1`` to ``r2``, in the segment's plane and
    on its side (the far side where OpenSim's path goes round it)."""
    a = np.asarray(radii, float)
    _, _, r1, r2, _, plane = ellipsoid_segment_fun(tuple(a), quadrant, method)(P, S)
    phi, at = _ray_points(r1, r2, a, plane[0:3], plane[3], plane[4], samples)
    return ca.horzcat(r1, *[at(k * phi / (samples - 1)) for k in range(1, samples - 1)], r2)


@dataclass(frozen=True)
class Ellipsoid:
    """An OpenSim ``WrapEllipsoid`` fixed in a link, wrapped by OpenSim's rules
    (:mod:`hand_ocp.opensim_ellipsoid`).

    Attributes
    ----------
    name, body : str
    rotation : numpy.ndarray, shape (3, 3)
        link <- {W}, {W} the ellipsoid's principal axes.
    translation : numpy.ndarray, shape (3,)
        The centre in the link frame, m.
    radii : numpy.ndarray, shape (3,)
        Semi-axes along x, y, z of {W}, m (OpenSim's ``dimensions``).
    quadrant : tuple of (int, int) or None
        ``(axis, sign)`` of a constrained wrap (``-y`` is ``(1, -1)``): the path passes on
        that side; None for ``all``.
    method : {"hybrid", "midpoint"}
        The ``PathWrap``'s method.
    """

    name: str
    body: str
    rotation: np.ndarray
    translation: np.ndarray
    radii: np.ndarray
    quadrant: tuple = None
    method: str = "hybrid"

    def __post_init__(self):
        for key in ("rotation", "translation", "radii"):
            object.__setattr__(self, key, readonly(getattr(self, key)))
        if self.method not in METHODS:
            raise ValueError(f"wrap method must be one of {METHODS}, got {self.method!r}")

    def _fun(self):
        return ellipsoid_segment_fun(tuple(float(x) for x in self.radii), self.quadrant, self.method)

    def segment(self, P, S):
        """``(code, wrapped_length)`` of the segment P -> S given in {W} (code 2: wraps)."""
        code, wrapped = self._fun()(P, S)[:2]
        return ca.if_else(code == 2, 2, 0), wrapped

    def wrap(self, P, S):
        """``(code, arc, r1, r2)`` of the segment P -> S in {W}, for a path with several wrap objects."""
        code, _, r1, r2, arc, _ = self._fun()(P, S)
        return code, arc, r1, r2

    def arc(self, P, S, samples):
        """(3, samples) points of the wrapped path's surface part, {W}."""
        return ellipsoid_arc(P, S, self.radii, self.quadrant, self.method, samples)

    def surface(self, P, S, r1, r2, samples):
        """(3, samples) points of the surface part of :meth:`wrap`'s result, {W}: :meth:`arc`
        (its ends are :meth:`wrap`'s tangent points ``r1``, ``r2``)."""
        return self.arc(P, S, samples)
