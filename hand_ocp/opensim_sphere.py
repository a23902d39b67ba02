"""OpenSim's path wrapping over a ``WrapSphere``, as CasADi expressions.

The rules, read from OpenSim 4.6's ``WrapSphere::wrapLine`` and written here afresh on
``casadi.SX``. In the sphere frame {W} (centre at the origin, radius ``R``), for a straight
segment from ``P`` to ``S``:

1. *Engagement.* No wrap when an end is inside (``insideRadius``) or unless the segment crosses
   the sphere twice.
2. *Tangent candidates.* In the plane through ``P``, ``S`` and the centre, the two tangent
   points from each end.
3. *Unconstrained:* the pair whose radial directions are most nearly parallel (the short way),
   returned as ``wrapped``, not ``mandatoryWrap`` (on a path with several segments in range the
   least lengthening one is taken).
4. *Constrained* (quadrant ``+y``, ...): with an end on the active side, ``mandatoryWrap`` where
   the line's closest point to the centre is inside the sphere and its parameter ``tt``, in
   metres along the unit direction ``S -> P`` (OpenSim compares it with 0 and 1), lies between;
   else ``wrapped`` where the ends are on opposite sides and that closest point is on the
   inactive one; else no wrap. With an end off the active side, each end's tangent point is the
   one further along the mean direction from the ends to the centre, both swapped for the
   others when the path would then lean against the active axis, and the wrap goes the far way
   round when the tangent points' sum and the path's directions disagree.
5. *Surface length* ``R phi``, ``phi`` the angle between the tangent points; on the far side
   OpenSim takes ``phi - 2 pi``, a negative length: hand_ocp reproduces it, because the
   lengths must be OpenSim's (docs/osim.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from hand_ocp.frozen import readonly
from hand_ocp.opensim_ellipsoid import engagement_terms


def _unit(v):
    return v / ca.norm_2(v)


@dataclass(frozen=True)
class Sphere:
    """An OpenSim ``WrapSphere`` fixed in a link.

    Attributes
    ----------
    name, body : str
    rotation : numpy.ndarray, shape (3, 3)
        link <- {W}.
    translation : numpy.ndarray, shape (3,)
        The centre in the link frame, m.
    radius : float
        m.
    quadrant : tuple of (int, int) or None
        ``(axis, sign)`` of a constrained sphere (``+y`` is ``(1, 1)``), None for ``all``.
    """

    name: str
    body: str
    rotation: np.ndarray
    translation: np.ndarray
    radius: float
    quadrant: tuple = None

    def __post_init__(self):
        for key in ("rotation", "translation"):
            object.__setattr__(self, key, readonly(getattr(self, key)))

    @property
    def radii(self):
        return np.full(3, float(self.radius))

    def segment(self, P, S):
        """``(code, wrapped_length)`` of the segment P -> S given in {W}; see :func:`sphere_segment`."""
        return sphere_segment(P, S, self.radius, self.quadrant)[:2]

    def wrap(self, P, S):
        """``(code, arc, r1, r2)`` of the segment P -> S in {W}, for a path with several wrap objects."""
        code, wrapped, r1, r2 = sphere_segment(P, S, self.radius, self.quadrant)
        return code, wrapped - ca.norm_2(P - r1) - ca.norm_2(r2 - S), r1, r2

    def arc(self, P, S, samples):
        """(3, samples) points of the wrapped path's surface part, {W}: the great circle's arc
        (the far way round where OpenSim's length is that of the far side)."""
        return sphere_segment(P, S, self.radius, self.quadrant, samples)[1]

    def surface(self, P, S, r1, r2, samples):
        """(3, samples) points of the surface part of :meth:`wrap`'s result, {W}: :meth:`arc`
        (its ends are :meth:`wrap`'s tangent points ``r1``, ``r2``)."""
        return self.arc(P, S, samples)


def _tangents(X, n, R):
    """The two tangent points from ``X`` in the plane of normal ``n`` through the centre."""
    d = ca.norm_2(X)
    y = -X / d
    z = ca.cross(n, y)
    a = ca.asin(R / d)
    reach = d * ca.cos(a)
    return X + reach * (ca.cos(a) * y - ca.sin(a) * z), X + reach * (ca.cos(a) * y + ca.sin(a) * z)


def sphere_segment(P, S, radius, quadrant=None, samples=0):
    """OpenSim's wrap of the segment ``P -> S`` over a sphere (see the module docstring).

    Returns
    -------
    code : casadi.SX
        2 (``mandatoryWrap``), 1 (``wrapped``), 0 (no wrap) or -1 (an end inside).
    wrapped_length : casadi.SX
        ``|P r1| + R phi + |r2 S|``, m; with ``samples``, the (3, samples) points of the arc
        instead (for drawing).
    r1, r2 : casadi.SX, shape (3, 1)
        The tangent points, {W}, m.
    """
    R = float(radius)
    crosses = engagement_terms(P, S, np.full(3, R))[2]
    inside = ca.logic_or(ca.norm_2(P) < R, ca.norm_2(S) < R)
    d = _unit(P - S)
    n = _unit(ca.cross(d, _unit(S)))
    r1a, r1b = _tangents(P, n, R)
    r2a, r2b = _tangents(S, n, R)
    u1a, u1b, u2a, u2b = (_unit(x) for x in (r1a, r1b, r2a, r2b))
    j1, j2, j3, j4 = ca.dot(u1a, u2a), ca.dot(u1a, u2b), ca.dot(u1b, u2a), ca.dot(u1b, u2b)
    first, second, third = ca.logic_and(j1 > j2, ca.logic_and(j1 > j3, j1 > j4)), ca.logic_and(j2 > j3, j2 > j4), j3 > j4
    r1 = ca.if_else(ca.logic_or(first, second), r1a, r1b)
    r2 = ca.if_else(first, r2a, ca.if_else(second, r2b, ca.if_else(third, r2a, r2b)))
    code, far = ca.if_else(crosses, 1, 0), ca.SX(0)
    if quadrant is not None:
        axis, sign = quadrant

        def on(x):  # DSIGN(x) == sign, DSIGN(0) = +1
            return x >= 0 if sign > 0 else x < 0

        tt = ca.dot(P, d)  # OpenSim's closest-point parameter: metres along S -> P
        mm = P - tt * d
        either = ca.logic_or(on(P[axis]), on(S[axis]))
        mandatory = ca.logic_and(ca.sumsqr(mm) < R**2, ca.logic_and(tt > 0, tt < 1))
        maybe = ca.logic_and(on(P[axis]) != on(S[axis]), ca.logic_not(on(mm[axis])))
        code = ca.if_else(crosses, ca.if_else(either, ca.if_else(mandatory, 2, ca.if_else(maybe, 1, 0)), 1), 0)
        toward = _unit(-P - S)
        c1 = ca.if_else(ca.dot(u1a, toward) > ca.dot(u1b, toward), r1a, r1b)
        o1 = ca.if_else(ca.dot(u1a, toward) > ca.dot(u1b, toward), r1b, r1a)
        c2 = ca.if_else(ca.dot(u2a, toward) > ca.dot(u2b, toward), r2a, r2b)
        o2 = ca.if_else(ca.dot(u2a, toward) > ca.dot(u2b, toward), r2b, r2a)
        against = sign * ((c1 - P) + (c2 - S))[axis] < 0
        c1, c2 = ca.if_else(against, o1, c1), ca.if_else(against, o2, c2)
        constrained = ca.logic_not(ca.logic_and(on(P[axis]), on(S[axis])))
        r1, r2 = ca.if_else(constrained, c1, r1), ca.if_else(constrained, c2, r2)
        far = ca.logic_and(constrained, ca.dot(r1 + r2, (r1 - P) + (r2 - S)) < 0)
    phi = ca.acos(ca.fmin(ca.fmax(ca.dot(_unit(r1), _unit(r2)), -1), 1))
    phi = ca.if_else(far, phi - 2 * np.pi, phi)
    code = ca.if_else(inside, -1, code)
    if samples:
        axis3 = _unit(ca.cross(r1, r2))
        pts = []  # a turn by phi about r1 x r2: the far way round where phi < 0
        for k in range(samples):
            t = phi * k / (samples - 1)
            pts.append(ca.cos(t) * r1 + ca.sin(t) * ca.cross(axis3, r1) + (1 - ca.cos(t)) * ca.dot(axis3, r1) * axis3)
        return code, ca.horzcat(*pts), r1, r2
    return code, ca.norm_2(P - r1) + R * phi + ca.norm_2(r2 - S), r1, r2
