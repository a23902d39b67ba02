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
path least (:func:`path_length`). On a path with several, OpenSim refines each cylinder's
tangent points (:func:`cylinder_wrap_fun`) and repeats rounds over the objects
(:mod:`hand_ocp.opensim_multiwrap`). Ellipsoids and spheres: :mod:`hand_ocp.opensim_ellipsoid`,
:mod:`hand_ocp.opensim_sphere`.

The lengths are piecewise smooth; the moment arms ``-dl/dq`` are exact AD derivatives of
them. OpenSim's own ``computeMomentArm`` is not the derivative of its length where a path
wraps (up to 3.6e-2 m on arm26), so AD and OpenSim's moment arms differ there.
"""

from __future__ import annotations

import functools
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

    def wrap(self, P, S):
        """``(code, arc, r1, r2)`` of the segment P -> S in {W}, for a path with several wrap
        objects (:func:`cylinder_wrap_fun`)."""
        return cylinder_wrap_fun(float(self.radius), float(self.length), self.quadrant)(P, S)

    def arc(self, P, S, samples):
        """(3, samples) points of the wrapped path's surface part, {W}: the helix from Q to T."""
        return cylinder_segment(P, S, self.radius, self.length, self.quadrant, samples)[1]

    def surface(self, P, S, r1, r2, samples):
        """(3, samples) points of the surface part of :meth:`wrap`'s result (tangent points
        ``r1``, ``r2``, {W}): the helix between them, the way round :meth:`wrap` measures it."""
        long_wrap = cylinder_segment(P, S, self.radius, self.length, self.quadrant, full=True)[4]
        return helix_points(r1, r2, long_wrap, samples)


@dataclass(frozen=True)
class PathWrap:
    """One ``PathWrap`` of a path: the wrap object and the range of bounding points it may wrap.

    ``start`` and ``end`` are 0-based indices into the path's points (OpenSim's 1-based
    ``range``, ``-1`` meaning the first or last point).
    """

    obstacle: object  # Cylinder, opensim_ellipsoid.Ellipsoid or opensim_sphere.Sphere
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


def cylinder_segment(P, S, radius, length, quadrant=None, samples=0, full=False):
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
    if samples:  # the helix, for drawing
        wrapped_length = helix_points(Q, T, long_wrap, samples)
    code = ca.if_else(ca.logic_and(outside, ca.logic_not(beyond)), code, 0)
    if full:  # for cylinder_wrap_fun: OpenSim's insideRadius and the long-way flag
        return ca.if_else(outside, code, -1), wrapped_length, Q, T, long_wrap
    return code, wrapped_length, Q, T


def helix_points(Q, T, long_wrap, samples):
    """(3, samples) points of the helix from ``Q`` to ``T`` on a cylinder about z of {W} (m):
    ``Q`` turned by ``k theta / (samples - 1)`` about z and raised by as much of ``z_T - z_Q``,
    ``k = 0 ... samples - 1``; ``theta`` the short way round (``atan2``), or the long way,
    turning the other sense, where ``long_wrap`` (OpenSim's long-wrap flag) is set."""
    e = ca.DM([0.0, 0.0, 1.0])
    uQ, uT = ca.vertcat(Q[0], Q[1], 0), ca.vertcat(T[0], T[1], 0)
    theta = ca.atan2(ca.dot(ca.cross(uQ, uT), e), ca.dot(uQ, uT))
    theta = ca.if_else(long_wrap, 2 * np.pi - theta, theta)
    sense = ca.if_else(long_wrap, -1, 1)
    turn = lambda a: ca.vertcat(ca.cos(a) * Q[0] - ca.sin(a) * Q[1], ca.sin(a) * Q[0] + ca.cos(a) * Q[1], 0)  # noqa: E731
    return ca.horzcat(*[turn(sense * (k / (samples - 1)) * theta) + ca.vertcat(0, 0, Q[2] + k / (samples - 1) * (T[2] - Q[2])) for k in range(samples)])


#: OpenSim's ``_make_spiral_path`` on a path with several wrap objects: surface pieces of
#: 2 mm, tangency to 0.1 degree, at most 100 restarts (``MAX_ITERATIONS``).
SPIRAL_SEGMENT, TANGENCY_THRESHOLD, MAX_ADJUSTMENTS = 0.002, 0.1 * np.pi / 180, 100
#: Restarts evaluated together (the later chunks only while the points still move).
CHUNK = 10


def _rotate_z(angle, X):
    return ca.vertcat(ca.cos(angle) * X[0] - ca.sin(angle) * X[1], ca.sin(angle) * X[0] + ca.cos(angle) * X[1], X[2])


def _adjust_tangent_point(pt, r1, w1):
    """OpenSim's ``_adjust_tangent_point``: ``(adjusted, r1')``; ``r1`` slid along the surface
    line through it when the lines ``pt -> r1`` and ``r1 -> w1`` differ in their angle to the
    axis by more than :data:`TANGENCY_THRESHOLD`."""
    alpha = ca.acos(ca.fmin(ca.fmax(_unit(r1 - pt)[2], -1), 1))
    omega = ca.acos(ca.fmin(ca.fmax(_unit(w1 - r1)[2], -1), 1))
    e = ca.DM([0.0, 0.0, 1.0])
    p1a, w1a = r1 + e * (pt - r1)[2], r1 + e * (w1 - r1)[2]
    v1, v2 = _unit(w1 - pt), _unit(w1a - p1a)
    c = ca.cross(v1, v2)
    denom = ca.sumsqr(c)
    t = _det3(p1a - pt, v1, c) / ca.fmax(denom, 1e-300)
    adjusted = ca.logic_and(ca.fabs(alpha - omega) > TANGENCY_THRESHOLD, denom > 2e-13)
    return adjusted, ca.if_else(adjusted, r1 + 1.5 * (p1a + t * v2 - r1), r1)


@functools.lru_cache(maxsize=None)
def cylinder_wrap_fun(radius, length, quadrant=None):
    """OpenSim's wrap of one segment over a ``WrapCylinder`` on a path with several wrap
    objects, a cached Function (never inlined).

    As :func:`cylinder_segment`, then OpenSim's ``_make_spiral_path`` with ``singleWrap``
    false: the helix is cut into ``max(1, floor(l / 2 mm))`` pieces and, while there are two or
    more and fewer than 100 restarts have been made, each tangent point is slid along its
    surface line (:func:`_adjust_tangent_point`) until the path's first and last pieces are
    tangent to the straight parts; the helix length is that of the last tangent points.

    Returns
    -------
    casadi.Function
        ``cylinder_wrap(P[3], S[3]) -> (code, arc, r1[3], r2[3])`` in {W} (m): code 2 where the
        segment cuts the cylinder, 1 where a constrained one may wrap it, -1 where an end is
        inside (OpenSim's ``insideRadius``), else 0; ``arc`` the helix length (m).
    """
    P, S = ca.SX.sym("P", 3), ca.SX.sym("S", 3)
    code, _, Q, T, long_wrap = cylinder_segment(P, S, radius, length, quadrant, full=True)
    q = "all" if quadrant is None else quadrant_name(quadrant)
    name = f"cylinder_wrap_{float(radius):.6g}_{float(length):.6g}_{q}".replace(".", "p").replace("-", "m").replace("+", "p")
    start = ca.Function(name + "_start", [P, S], [code, Q, T, ca.SX(0) + long_wrap])
    # the restarts in chunks, each evaluated only while the tangent points still move
    state = ca.SX.sym("state", 3 + 3 + 1 + 1 + 1)  # Q, T, long_wrap, going, arc
    Qs, Ts, lw, going, arc = state[0:3], state[3:6], state[6], state[7], state[8]
    r, sense = float(radius), ca.if_else(lw, -1, 1)
    e = ca.DM([0.0, 0.0, 1.0])

    def helix_of(Q, T):
        uQ, uT = ca.vertcat(Q[0], Q[1], 0), ca.vertcat(T[0], T[1], 0)
        theta = ca.atan2(ca.cross(uQ, uT)[2], ca.dot(uQ, uT))
        theta = ca.if_else(lw, 2 * np.pi - theta, theta)
        return theta, ca.sqrt((r * theta) ** 2 + (T[2] - Q[2]) ** 2)

    for _ in range(CHUNK):
        theta, helix = helix_of(Qs, Ts)
        axial = Ts[2] - Qs[2]
        arc = ca.if_else(going, helix, arc)
        pieces = ca.fmax(ca.floor(helix / SPIRAL_SEGMENT), 1)
        t = 1 / pieces
        moved1, Q1 = _adjust_tangent_point(P, Qs, _rotate_z(sense * t * theta, Qs) + e * (t * axial))
        moved2, T1 = _adjust_tangent_point(S, Ts, _rotate_z(sense * (1 - t) * theta, Q1) + e * ((1 - t) * axial))
        going = ca.logic_and(going, ca.logic_and(pieces >= 2, ca.logic_or(moved1, moved2)))
        Qs, Ts = ca.if_else(going, Q1, Qs), ca.if_else(going, T1, Ts)
    chunk = ca.Function(name + "_restarts", [P, S, state], [ca.vertcat(Qs, Ts, lw, going, arc)])
    Qs, Ts, lw, going, arc = state[0:3], state[3:6], state[6], state[7], state[8]
    final = ca.Function(name + "_final", [P, S, state], [ca.vertcat(Qs, Ts, lw, going, ca.if_else(going, helix_of(Qs, Ts)[1], arc))])
    keep = ca.Function(name + "_kept", [P, S, state], [state])
    step = ca.Function.conditional(name + "_step", [chunk], keep)
    Pm, Sm = ca.MX.sym("P", 3), ca.MX.sym("S", 3)
    code, Q, T, lw = start(Pm, Sm)
    X = ca.vertcat(Q, T, lw, code > 0, 0)
    for _ in range(MAX_ADJUSTMENTS // CHUNK):
        X = step(ca.if_else(X[7], 0, 1), Pm, Sm, X)  # case 0: restarts; else kept
    X = final(Pm, Sm, X)
    return ca.Function(name, [Pm, Sm], [code, X[8], X[0:3], X[3:6]], ["P", "S"], ["code", "arc", "r1", "r2"], {"never_inline": True})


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
