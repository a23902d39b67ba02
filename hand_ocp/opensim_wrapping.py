"""OpenSim's path wrapping over a ``WrapCylinder``, as CasADi expressions.

An imported OpenSim model (:mod:`hand_ocp.osim`) must give the lengths OpenSim gives, so
its cylinders follow OpenSim 4.6's rules, not the exact geodesic of Garner & Pandy that
hand_ocp's own paths use (:mod:`hand_ocp.musculotendon_paths`). The rules, read from
OpenSim's ``WrapCylinder::wrapLine`` and ``GeometryPath::applyWrapObjects`` and written
here afresh on ``casadi.SX``:

In the cylinder frame {W} (axis ``z``, centred at the origin, radius ``r``, display length
``L``), for a straight segment from ``P`` to ``S``:

1. *Inside.* If ``P`` or ``S`` lies within ``r`` of the (infinite) axis, no wrap.
2. *Contact*: the closest points of the infinite line ``PS`` and the
   axis are nearer than ``r`` and the one on ``PS`` lies strictly between ``P`` and ``S``.
   Otherwise no wrap. (Unlike Garner-Pandy, an unconstrained cylinder wraps only a path it
   would otherwise cut.)
3. *Tangent candidates.* For each end, the two tangent points of its planar projection,
   at the end's own height ``z``; of the four pairs the one whose radial directions are
   most nearly parallel is taken (the short way round). A constrained cylinder (quadrant
   ``+x``, ``-y``, ...) picks the pair by OpenSim's table of which candidates lie on the
   active side, may wrap a segment that does not cut it, and may wrap the long way round.
4. *Height of the tangent points.* Each is slid along the surface line through it onto the
   plane through ``P``, ``S`` and the axis point at the height of ``P + t (S - P)``,
   ``t = rho_P / (rho_P + rho_S)`` (OpenSim's "apex" lies in that plane). A slid point is kept
   only if its height moves it towards the other end's axial foot, as OpenSim's test does.
5. If both tangent points lie beyond ``|z| > L / 2``: no wrap.
6. The surface path is the helix ``sqrt((r theta)^2 + (z_T - z_Q)^2)``, ``theta`` the
   signed angle between the tangent points' radial vectors; the segment's length is
   ``|PQ| + helix + |TS|``.

For a path with one wrap object (OpenSim's ``singleWrap``) the first segment in the wrap's
point range that cuts the object is wrapped, else the constrained wrap that lengthens the
path least; a path with several wrap objects, whose tangent points OpenSim refines
iteratively, is refused by :mod:`hand_ocp.osim` (not yet implemented).

The lengths are piecewise smooth; the moment arms ``-dl/dq`` are exact AD derivatives of
them. OpenSim's own ``computeMomentArm`` is not the derivative of its length where a path
wraps (up to 3.6e-2 m on arm26), so AD and OpenSim's moment arms differ there.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from hand_ocp.frozen import readonly

#: OpenSim's ``LINE_EPSILON`` of ``IntersectLineSegPlane``.
LINE_EPSILON = 1e-5


@dataclass(frozen=True)
class Cylinder:
    """An OpenSim ``WrapCylinder`` fixed in a link.

    Attributes
    ----------
    name : str
    body : str
        Link whose frame the pose is expressed in.
    rotation : numpy.ndarray, shape (3, 3)
        link <- {W}; the third column is the axis.
    translation : numpy.ndarray, shape (3,)
        {W}'s origin (the cylinder's centre) in the link frame, m.
    radius : float
        m, > 0.
    length : float
        m: OpenSim's display length; tangent points both beyond ``L/2`` mean no wrap.
    quadrant : tuple of (int, int) or None
        ``(axis, sign)`` of a constrained cylinder (``+x`` is ``(0, 1)``), None for ``all``.
    """

    name: str
    body: str
    rotation: np.ndarray
    translation: np.ndarray
    radius: float
    length: float
    quadrant: tuple = None

    def __post_init__(self):
        object.__setattr__(self, "rotation", readonly(self.rotation))
        object.__setattr__(self, "translation", readonly(self.translation))

    def segment(self, P, S):
        """``(code, wrapped_length)`` of the segment P -> S given in {W}; see :func:`cylinder_segment`."""
        return cylinder_segment(P, S, self.radius, self.length, self.quadrant)[:2]

    def arc(self, P, S, samples):
        """(3, samples) points of the wrapped path's surface part, {W}: the helix from Q to T."""
        return cylinder_segment(P, S, self.radius, self.length, self.quadrant, samples)[1]


@dataclass(frozen=True)
class PathWrap:
    """One ``PathWrap`` of a path: the wrap object and the range of bounding points it may wrap.

    ``start`` and ``end`` are 0-based indices into the path's points (OpenSim's 1-based
    ``range``, ``-1`` meaning the first or last point).
    """

    obstacle: object  # Cylinder or Ellipsoid
    start: int
    end: int


def parse_quadrant(text):
    """OpenSim's quadrant name: None for ``all``, else ``(axis, sign)`` (``-y`` is ``(1, -1)``)."""
    q = str(text).strip().lower()
    if q in ("all", "unassigned", ""):
        return None
    sign, axis = (-1, q[1:]) if q.startswith("-") else (1, q.lstrip("+"))
    if axis not in ("x", "y", "z"):
        raise ValueError(f"quadrant {text!r} is not all, x, -x, y, -y, z or -z")
    return "xyz".index(axis), sign


def quadrant_name(quadrant):
    """The inverse of :func:`parse_quadrant`."""
    return "all" if quadrant is None else ("-" if quadrant[1] < 0 else "+") + "xyz"[quadrant[0]]


def _unit(v):
    return v / ca.norm_2(v)


def _tangent_candidates(X, r):
    """The two tangent points of the planar projection of ``X`` at ``X``'s height, and rho."""
    rho = ca.sqrt(X[0] ** 2 + X[1] ** 2)
    vx, vy = X[0] / rho, X[1] / rho
    s = r / rho
    along, across = r * s, ca.sqrt(r**2 - (r * s) ** 2)
    base = ca.vertcat(along * vx, along * vy, X[2])
    side = ca.vertcat(-vy, vx, 0) * across
    return base + side, base - side, rho


def _pick(cond, a, b):
    return ca.if_else(cond, a, b)


def _det3(a, b, c):
    """Determinant of the 3x3 matrix with rows a, b, c."""
    return ca.dot(a, ca.cross(b, c))


def _slide(R, foot_other, foot_own, n, d):
    """Slide tangent point ``R`` along z onto the plane ``n . x + d = 0`` (step 4)."""
    e = ca.DM([0.0, 0.0, 1.0])
    lo = R - 10.0 * e
    dot = 20.0 * n[2]
    t = (-d - ca.dot(n, lo)) / dot
    hit = ca.logic_and(ca.fabs(dot) >= LINE_EPSILON, ca.logic_and(t >= -LINE_EPSILON, t <= 1 + LINE_EPSILON))
    Rp = lo + t * 20.0 * e
    keep = ca.logic_and(hit, (Rp[2] - foot_other) ** 2 < (foot_own - foot_other) ** 2)
    return ca.if_else(keep, Rp, R)


def _constrained_pair(P, S, r1a, r1b, r2a, r2b, contact, quadrant):
    """OpenSim's choice of tangent points on a cylinder constrained to one side (step 3').

    Returns ``(code, Q, T, long_wrap)``: code 2 where the segment cuts the cylinder,
    1 where it may wrap (OpenSim's ``wrapped``: the shortest such wrap of the path is taken),
    0 where it cannot.
    """
    axis, sign = quadrant

    def on(x):  # OpenSim's DSIGN(x) == sign, DSIGN(0) = +1
        return x >= 0 if sign > 0 else x < 0

    fP, fS = ca.vertcat(0, 0, P[2]), ca.vertcat(0, 0, S[2])
    near_side = ca.logic_or(on(P[axis]), on(S[axis]))
    straddles = ca.logic_and(on(P[axis]) != on(S[axis]), ca.logic_not(on(contact[1][axis])))
    code = ca.if_else(near_side, ca.if_else(contact[0], 2, ca.if_else(straddles, 1, 0)), 1)
    alpha = ca.acos(ca.dot(r1a - fP, r2b - fS) / (ca.norm_2(r1a - fP) * ca.norm_2(r2b - fS)))
    beta = ca.acos(ca.dot(r1b - fP, r2a - fS) / (ca.norm_2(r1b - fP) * ca.norm_2(r2a - fS)))
    a_on, b_on, a2_on = on(r1a[axis]), on(r1b[axis]), on(r2a[axis])
    # (r1b, r2a) or (r1a, r2b), by the table of WrapCylinder::wrapLine
    use_b = ca.if_else(ca.logic_and(a_on, b_on), a2_on, ca.if_else(a_on, 0, ca.if_else(b_on, 1, ca.if_else(a2_on, 1, ca.if_else(on(r2b[axis]), 0, alpha <= beta)))))
    Q, T = ca.if_else(use_b, r1b, r1a), ca.if_else(use_b, r2a, r2b)
    long_wrap = ca.dot((Q - fP) + (T - fS), (Q - P) + (T - S)) < 0
    return code, Q, T, long_wrap


def cylinder_segment(P, S, radius, length, quadrant=None, samples=0):
    """OpenSim's wrap of the segment ``P -> S`` over a cylinder.

    Parameters
    ----------
    P, S : casadi.SX, shape (3, 1)
        The segment's ends in the cylinder frame {W}, m.
    radius, length : float
        m.
    quadrant : tuple of (int, int) or None
        ``(axis, sign)`` of a constrained cylinder (OpenSim's ``+x`` is ``(0, 1)``).

    Returns
    -------
    code : casadi.SX
        2 where the segment cuts the cylinder (OpenSim's ``mandatoryWrap``), 1 where a
        constrained cylinder may wrap it (``wrapped``), 0 where it does not wrap.
    wrapped_length : casadi.SX
        ``|PQ| + helix + |TS|``, m (meaningful where ``code > 0``); with ``samples``, the
        (3, samples) points of the helix instead (for drawing).
    Q, T : casadi.SX, shape (3, 1)
        The tangent points, {W}, m.
    """
    r = float(radius)
    rho2P, rho2S = P[0] ** 2 + P[1] ** 2, S[0] ** 2 + S[1] ** 2
    outside = ca.logic_and(rho2P >= r**2, rho2S >= r**2)
    # closest points of the infinite lines P->S and the axis (steps 1-2)
    e = ca.DM([0.0, 0.0, 1.0])
    start = ca.DM([0.0, 0.0, -0.5 * length])
    mag = ca.norm_2(S - P)
    w = (S - P) / mag
    c = ca.cross(w, e)
    denom = ca.sumsqr(c)
    a0 = start - P
    s_line = _det3(a0, e, c) / denom  # along P->S, m
    t_axis = _det3(a0, w, c) / denom  # along the axis from -L/2, m
    near12, near00 = P + s_line * w, start + t_axis * e
    contact = ca.logic_and(ca.sumsqr(near12 - near00) < r**2, ca.logic_and(s_line > 0, s_line < mag))
    contact = ca.logic_and(contact, denom > 1e-24)
    # tangent candidates (step 3)
    r1a, r1b, rhoP = _tangent_candidates(P, r)
    r2a, r2b, rhoS = _tangent_candidates(S, r)
    fP, fS = ca.vertcat(0, 0, P[2]), ca.vertcat(0, 0, S[2])
    if quadrant is None:  # the short-way pair: the radial directions most nearly parallel
        na, nb, ma, mb = _unit(r1a - fP), _unit(r1b - fP), _unit(r2a - fS), _unit(r2b - fS)
        d1, d2, d3, d4 = ca.dot(na, ma), ca.dot(na, mb), ca.dot(nb, ma), ca.dot(nb, mb)
        first = ca.logic_and(d1 > d2, ca.logic_and(d1 > d3, d1 > d4))
        second = ca.logic_and(d2 > d3, d2 > d4)
        third = d3 > d4
        Q = _pick(first, r1a, _pick(second, r1a, _pick(third, r1b, r1b)))
        T = _pick(first, r2a, _pick(second, r2b, _pick(third, r2a, r2b)))
        code, long_wrap = ca.if_else(contact, 2, 0), 0
    else:
        code, Q, T, long_wrap = _constrained_pair(P, S, r1a, r1b, r2a, r2b, (contact, near12), quadrant)
    # the plane through P, S and OpenSim's apex (step 4). Either apex candidate lies in the
    # plane of P, S and the axis point at the apex's height, so it is that plane, whichever
    # candidate OpenSim's "far side" flag picks.
    t = rhoP / (rhoP + rhoS)
    axispt = ca.vertcat(0, 0, (P + t * (S - P))[2])
    n2 = _unit(ca.cross(_unit(P - axispt), _unit(S - axispt)))
    d = -ca.dot(P, n2)
    Q = _slide(Q, S[2], P[2], n2, d)
    T = _slide(T, P[2], S[2], n2, d)
    half = 0.5 * length
    beyond = ca.logic_and(ca.logic_or(Q[2] < -half, Q[2] > half), ca.logic_or(T[2] < -half, T[2] > half))
    # the helix (step 6), the long way round where OpenSim's long_wrap says so
    uQ, uT = ca.vertcat(Q[0], Q[1], 0), ca.vertcat(T[0], T[1], 0)
    theta = ca.atan2(ca.dot(ca.cross(uQ, uT), e), ca.dot(uQ, uT))
    theta = ca.if_else(long_wrap, 2 * np.pi - theta, theta)
    helix = ca.sqrt((r * theta) ** 2 + (T[2] - Q[2]) ** 2)
    wrapped_length = ca.norm_2(P - Q) + helix + ca.norm_2(T - S)
    if samples:  # the helix, for drawing: Q turned by s theta about z and raised by s (z_T - z_Q)
        sense = ca.if_else(long_wrap, -1, 1)
        turn = lambda a: ca.vertcat(ca.cos(a) * Q[0] - ca.sin(a) * Q[1], ca.sin(a) * Q[0] + ca.cos(a) * Q[1], 0)  # noqa: E731
        wrapped_length = ca.horzcat(*[turn(sense * (k / (samples - 1)) * theta) + ca.vertcat(0, 0, Q[2] + k / (samples - 1) * (T[2] - Q[2])) for k in range(samples)])
    code = ca.if_else(ca.logic_and(outside, ca.logic_not(beyond)), code, 0)
    return code, wrapped_length, Q, T


def in_wrap_frame(obstacle, placements, X):
    """World point ``X`` in the wrap object's frame {W}: ``R_W^T (R_b^T (X - p_b) - t_W)``."""
    p, R = placements[obstacle.body]
    return ca.mtimes(ca.DM(obstacle.rotation).T, ca.mtimes(R.T, X - p) - ca.DM(obstacle.translation))


def path_length(X, wrap):
    """Length of a path through world points ``X`` (list of SX (3, 1)) with at most one wrap.

    ``wrap`` is ``None`` or ``(PathWrap, placements)``. As OpenSim's ``applyWrapObjects``
    does for one wrap object: of the segments in the wrap's range, the first that must wrap
    (code 2) is wrapped; failing that, of those that may (code 1), the one whose wrap lengthens
    the path least.

    Returns
    -------
    length : casadi.SX
        m.
    flag : casadi.SX
        Index (1-based) of the wrapped segment, 0 when none wraps.
    """
    straight = [ca.norm_2(X[n + 1] - X[n]) for n in range(len(X) - 1)]
    total = sum(straight)
    if wrap is None:
        return total, ca.SX(0)
    pw, placements = wrap
    length, flag, best, done = total, ca.SX(0), ca.SX(np.inf), ca.SX(0)
    for n in range(pw.start, pw.end):
        P, S = (in_wrap_frame(pw.obstacle, placements, X[k]) for k in (n, n + 1))
        code, wrapped = pw.obstacle.segment(P, S)
        change = wrapped - straight[n]
        take = ca.logic_and(ca.logic_not(done), ca.logic_or(code == 2, ca.logic_and(code == 1, change < best)))
        length = ca.if_else(take, total + change, length)
        flag = ca.if_else(take, n + 1, flag)
        best = ca.if_else(take, change, best)
        done = ca.logic_or(done, code == 2)
    return length, flag


def path_polyline(X, on, wrap, samples):
    """Drawn points of a path (3, n_points + samples x wrap range): the active points, an
    inactive ``ConditionalPathPoint`` drawn at the point before it (a zero-length piece), and
    ``samples`` points of the wrap's surface path after each segment of its range (the wrapped
    one; collapsed onto the segment's start on the others). ``wrap``: None or
    ``(PathWrap, placements)``; ``on``: the points' indicators."""
    drawn = [X[0]]
    for k in range(1, len(X)):
        drawn.append(ca.if_else(on[k], X[k], drawn[-1]))
    if wrap is None:
        return ca.horzcat(*drawn)
    pw, placements = wrap
    flag = path_length(drawn, wrap)[1]
    p, R = placements[pw.obstacle.body]
    RW, tW = ca.DM(pw.obstacle.rotation), ca.DM(pw.obstacle.translation)
    cols = [drawn[0]]
    for n in range(len(drawn) - 1):
        if pw.start <= n < pw.end:
            P, S = (in_wrap_frame(pw.obstacle, placements, drawn[k]) for k in (n, n + 1))
            arc = ca.repmat(p, 1, samples) + ca.mtimes(R, ca.repmat(tW, 1, samples) + ca.mtimes(RW, pw.obstacle.arc(P, S, samples)))
            cols.append(ca.if_else(flag == n + 1, arc, ca.repmat(drawn[n], 1, samples)))
        cols.append(drawn[n + 1])
    return ca.horzcat(*cols)


def conditional_length(X, on):
    """Length of the polyline through the active points only (OpenSim's ``ConditionalPathPoint``).

    ``on[i]`` is 1 where point ``i`` is on the path. The segment ``i -> j`` (i < j) is present
    when both ends are on and every point between is off; summing the indicator times
    ``|X_j - X_i|`` over all pairs gives the length, smooth in q between switches.
    """
    total = 0
    for i in range(len(X)):
        off_between = ca.SX(1)
        for j in range(i + 1, len(X)):
            total += on[i] * on[j] * off_between * ca.norm_2(X[j] - X[i])
            off_between = off_between * (1 - on[j])
    return total


# -- ellipsoids -------------------------------------------------------------------------
#: Gauss-Legendre nodes for the arc length along a plane section of an ellipsoid.
ARC_NODES = 16
#: Newton steps on the plane's angle (from the starting plane; quadratic convergence).
PLANE_NEWTON_STEPS = 5


@dataclass(frozen=True)
class Ellipsoid:
    """An OpenSim ``WrapEllipsoid`` fixed in a link.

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
    """

    name: str
    body: str
    rotation: np.ndarray
    translation: np.ndarray
    radii: np.ndarray
    quadrant: tuple = None

    def __post_init__(self):
        for key in ("rotation", "translation", "radii"):
            object.__setattr__(self, key, readonly(getattr(self, key)))

    def segment(self, P, S):
        """``(code, wrapped_length)`` of the segment P -> S given in {W}; see :func:`ellipsoid_segment`."""
        return ellipsoid_segment(P, S, self.radii, self.quadrant)

    def arc(self, P, S, samples):
        """(3, samples) points of the wrapped path's surface part, {W}: the section's arc."""
        return ellipsoid_segment(P, S, self.radii, self.quadrant, samples)[1]


def _section_path(P, S, w, D, samples=0):
    """Length of the shortest path from P to S in the plane through P, S and direction ``w``,
    around the ellipsoid ``diag(D)`` on the ``w`` side: tangent, arc of the section, tangent.
    With ``samples``, the ``(3, samples)`` points of the arc from the first tangent point to the
    second instead (for drawing).

    In the coordinates ``y = x / D`` the ellipsoid is the unit sphere and the section a circle;
    affine maps keep tangency, so the tangent points are those of the circle, mapped back.
    """
    Dm = ca.DM(D)
    Pp, Sp, wp = P / Dm, S / Dm, w / Dm
    e1 = _unit(Sp - Pp)
    e2 = _unit(wp - ca.dot(wp, e1) * e1)
    n = ca.cross(e1, e2)
    h = ca.dot(n, Pp)
    y0 = h * n
    rho = ca.sqrt(ca.fmax(1 - h**2, 1e-12))

    def tangent_angle(X):
        x1, x2 = ca.dot(X - y0, e1), ca.dot(X - y0, e2)
        base, half = ca.atan2(x2, x1), ca.acos(ca.fmin(rho / ca.sqrt(x1**2 + x2**2), 1.0))
        return ca.if_else(ca.sin(base + half) > ca.sin(base - half), base + half, base - half)

    t1, t2 = tangent_angle(Pp), tangent_angle(Sp)
    span = ca.fmod(t1 - t2 + 4 * np.pi, 2 * np.pi)
    if samples:
        ts = [t1 - span * k / (samples - 1) for k in range(samples)]
        return ca.horzcat(*[Dm * (y0 + rho * (ca.cos(t) * e1 + ca.sin(t) * e2)) for t in ts])
    nodes, weights = np.polynomial.legendre.leggauss(ARC_NODES)
    arc = 0
    for x, wk in zip(nodes, weights):
        t = t2 + span * (1 + x) / 2
        arc += wk * span / 2 * rho * ca.norm_2(Dm * (-ca.sin(t) * e1 + ca.cos(t) * e2))
    T1 = Dm * (y0 + rho * (ca.cos(t1) * e1 + ca.sin(t1) * e2))
    T2 = Dm * (y0 + rho * (ca.cos(t2) * e1 + ca.sin(t2) * e2))
    return ca.norm_2(P - T1) + arc + ca.norm_2(T2 - S)


def _plane_search(D):
    """``(P, S, psi) -> (L, dL/dpsi, d2L/dpsi2)`` for the plane at angle psi (see :func:`ellipsoid_segment`)."""
    P, S, b1, b2 = (ca.SX.sym(n, 3) for n in ("P", "S", "b1", "b2"))
    psi = ca.SX.sym("psi")
    L = _section_path(P, S, ca.cos(psi) * b1 + ca.sin(psi) * b2, D)
    g = ca.gradient(L, psi)
    return ca.Function("section_path", [P, S, b1, b2, psi], [L, g, ca.gradient(g, psi)])


def ellipsoid_segment(P, S, radii, quadrant=None, samples=0):
    """The wrap of the segment ``P -> S`` over an ellipsoid, hand_ocp's algorithm.

    Engagement follows OpenSim's ``WrapEllipsoid``: the segment wraps when neither end is
    inside, the ends are not collinear with the centre, and the segment itself crosses the
    surface twice. The path then is the shortest *planar* path: among the planes containing
    ``P`` and ``S``, the one whose section gives the shortest tangent-arc-tangent path, found
    by Newton steps on the plane's angle from a start like OpenSim's: the plane through the
    surface point outward of the chord's midpoint, that point mirrored to the constrained
    side when it lies on the other (OpenSim's flip of ``c1``). OpenSim takes a plane through P, S and a point chosen
    by its "hybrid" fan/Frans rule and measures the section with 1 mm chords; the two agree
    to second order in the planes' angle (docs/osim.md gives the measured difference).

    Returns
    -------
    code : casadi.SX
        2 where the segment wraps (OpenSim's ``mandatoryWrap``), else 0.
    wrapped_length : casadi.SX
        m; with ``samples``, the (3, samples) points of the arc instead (for drawing).
    """
    D = np.asarray(radii, float)
    Dm = ca.DM(D)
    inside = ca.logic_or(ca.sumsqr(P / Dm) - 1 < -1e-4, ca.sumsqr(S / Dm) - 1 < -1e-4)
    collinear = ca.fabs(ca.dot(_unit(P), _unit(S)) - 1) < 1e-4
    f1, f2 = (P - S) / Dm, S / Dm
    aa, bb, cc = ca.sumsqr(f1), 2 * ca.dot(f1, f2), ca.sumsqr(f2) - 1
    disc = bb**2 - 4 * aa * cc
    root = ca.sqrt(ca.fmax(disc, 0))
    l1, l2 = (-bb + root) / (2 * aa), (-bb - root) / (2 * aa)
    crosses = ca.logic_and(disc >= 0, ca.logic_and(ca.logic_and(l1 > 0, l1 < 1), ca.logic_and(l2 > 0, l2 < 1)))
    wraps = ca.logic_and(ca.logic_not(inside), ca.logic_and(ca.logic_not(collinear), crosses))
    d = _unit(S - P)
    mid = S + (l1 + l2) / 2 * (P - S)  # the chord's midpoint, inside
    w0 = mid / Dm**2
    w0 = w0 - ca.dot(w0, d) * d  # the surface normal there, across the chord: lean outwards
    if quadrant is not None:  # OpenSim's flip: a surface point on the wrong side is mirrored
        axis, sign = quadrant
        a2, b2_, c2 = ca.sumsqr(w0 / Dm), 2 * ca.dot(mid / Dm, w0 / Dm), ca.sumsqr(mid / Dm) - 1
        c = mid + (-b2_ + ca.sqrt(ca.fmax(b2_**2 - 4 * a2 * c2, 0))) / (2 * a2) * w0
        flipped = ca.vertcat(*[-c[k] if k == axis else c[k] for k in range(3)])
        c = ca.if_else(sign * c[axis] < 0, flipped, c)
        w0 = (c - mid) - ca.dot(c - mid, d) * d
    b1 = _unit(w0)
    b2 = ca.cross(d, b1)
    search = _plane_search(tuple(D))
    psi = ca.SX(0)
    for _ in range(PLANE_NEWTON_STEPS):
        _, g, H = search(P, S, b1, b2, psi)
        step = ca.if_else(H > 0, g / H, 0.1 * ca.sign(g))
        psi = psi - ca.fmin(ca.fmax(step, -0.3), 0.3)
    if samples:
        return ca.if_else(wraps, 2, 0), _section_path(P, S, ca.cos(psi) * b1 + ca.sin(psi) * b2, D, samples)
    return ca.if_else(wraps, 2, 0), search(P, S, b1, b2, psi)[0]
