"""OpenSim's path wrapping over a ``WrapSphere``: the great circle, as CasADi expressions.

OpenSim's ``WrapSphere::wrapLine`` wraps a segment that crosses the sphere twice, with neither
end inside, along the great circle through its ends: the plane through ``P``, ``S`` and the
centre. It is computed here as the shortest tangent-arc-tangent path among the planes that
contain ``P`` and ``S`` (:func:`sphere_segment`), which for a sphere is that plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from hand_ocp.frozen import readonly
from hand_ocp.opensim_ellipsoid import engagement_terms


def _unit(v):
    return v / ca.norm_2(v)


#: Gauss-Legendre nodes for the arc length along a great circle of a sphere.
ARC_NODES = 16
#: Newton steps on the plane's angle (from the starting plane; quadratic convergence).
PLANE_NEWTON_STEPS = 5


@dataclass(frozen=True)
class Sphere:
    """An OpenSim ``WrapSphere`` fixed in a link (quadrant ``all``).

    Attributes
    ----------
    name, body : str
    rotation : numpy.ndarray, shape (3, 3)
        link <- {W}.
    translation : numpy.ndarray, shape (3,)
        The centre in the link frame, m.
    radius : float
        m.
    """

    name: str
    body: str
    rotation: np.ndarray
    translation: np.ndarray
    radius: float

    def __post_init__(self):
        for key in ("rotation", "translation"):
            object.__setattr__(self, key, readonly(getattr(self, key)))

    @property
    def radii(self):
        return np.full(3, float(self.radius))

    def segment(self, P, S):
        """``(code, wrapped_length)`` of the segment P -> S given in {W}; see :func:`sphere_segment`."""
        return sphere_segment(P, S, self.radius)[:2]

    def wrap(self, P, S):
        """``(code, arc, r1, r2)`` of the segment P -> S in {W}, for a path with several wrap objects."""
        code, wrapped, r1, r2 = sphere_segment(P, S, self.radius)
        inside = ca.logic_or(ca.norm_2(P) < self.radius, ca.norm_2(S) < self.radius)
        return ca.if_else(inside, -1, code), wrapped - ca.norm_2(P - r1) - ca.norm_2(r2 - S), r1, r2

    def arc(self, P, S, samples):
        """(3, samples) points of the wrapped path's surface part, {W}: the great circle's arc."""
        return sphere_segment(P, S, self.radius, samples=samples)[1]


def _section_path(P, S, w, D, samples=0):
    """Length of the shortest path from P to S in the plane through P, S and direction ``w``,
    around the ellipsoid ``diag(D)`` on the ``w`` side: tangent, arc of the section, tangent,
    and its tangent points. With ``samples``, the ``(3, samples)`` points of the arc from the
    first tangent point to the second instead (for drawing).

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
    return ca.norm_2(P - T1) + arc + ca.norm_2(T2 - S), T1, T2


def _plane_search(D):
    """``(P, S, psi) -> (L, dL/dpsi, d2L/dpsi2, T1, T2)`` for the plane at angle psi (see :func:`sphere_segment`)."""
    P, S, b1, b2 = (ca.SX.sym(n, 3) for n in ("P", "S", "b1", "b2"))
    psi = ca.SX.sym("psi")
    L, T1, T2 = _section_path(P, S, ca.cos(psi) * b1 + ca.sin(psi) * b2, D)
    g = ca.gradient(L, psi)
    return ca.Function("section_path", [P, S, b1, b2, psi], [L, g, ca.gradient(g, psi), T1, T2])


def sphere_segment(P, S, radius, quadrant=None, samples=0):
    """The wrap of the segment ``P -> S`` over a sphere: the great-circle path.

    Engagement is OpenSim's ``WrapSphere``'s: the segment wraps when neither end is inside and
    it crosses the sphere twice. The path lies in the plane through ``P``, ``S`` and the centre:
    among the planes containing ``P`` and ``S`` it is the one whose section gives the shortest
    tangent-arc-tangent path, found by Newton steps on the plane's angle from the plane through
    the surface point outward of the chord's midpoint (the centre's plane, so no step moves it).
    With ``quadrant`` (``(axis, sign)``) that starting point is mirrored to the constrained side
    when it lies on the other, and the path goes round that side.

    Returns
    -------
    code : casadi.SX
        2 where the segment wraps, else 0.
    wrapped_length : casadi.SX
        m; with ``samples``, the (3, samples) points of the arc instead (for drawing).
    r1, r2 : casadi.SX, shape (3, 1)
        The tangent points, {W}, m (without ``samples``).
    """
    D = np.full(3, float(radius))
    Dm = ca.DM(D)
    inside, collinear, crosses, l_mid = engagement_terms(P, S, D)
    wraps = ca.logic_and(ca.logic_not(inside), ca.logic_and(ca.logic_not(collinear), crosses))
    d = _unit(S - P)
    mid = S + l_mid * (P - S)  # the chord's midpoint, inside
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
        _, g, H, _, _ = search(P, S, b1, b2, psi)
        step = ca.if_else(H > 0, g / H, 0.1 * ca.sign(g))
        psi = psi - ca.fmin(ca.fmax(step, -0.3), 0.3)
    if samples:
        return ca.if_else(wraps, 2, 0), _section_path(P, S, ca.cos(psi) * b1 + ca.sin(psi) * b2, D, samples)
    L, _, _, T1, T2 = search(P, S, b1, b2, psi)
    return ca.if_else(wraps, 2, 0), L, T1, T2
