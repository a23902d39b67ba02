"""Model 3, musculotendon kinematics: paths, Garner-Pandy wrapping, lengths, moment arms.

Thesis §3.2.1 (Algorithms 3.1-3.2, Eqs 3.1-3.16). A path is an ordered list of bounding
points fixed in URDF links; each segment between two consecutive points is a straight line
(Algorithm 3.1 line 19) or wraps over a single cylinder (Algorithm 3.2, Garner & Pandy
2000). The length is a ``casadi.SX`` expression of ``q`` built on Pinocchio's forward
kinematics, so the moment arms ``J = -dl/dq`` (Eq 3.13) and their derivatives are exact
automatic derivatives, through the wrapping.

Single-cylinder obstacle set (one formulation, both senses)
    In the cylinder frame {O} (z along the cylinder axis, radius ``r``, signed as in Eqs
    3.4-3.5: with ``r > 0`` the path travels clockwise about +z from P to S, i.e. Q is the
    tangent point reached from P' by turning clockwise; ``r < 0`` the other way; Fig 3.18),
    with planar distances
    ``rho_P, rho_S`` of the bounding points P and S from the axis:

    * tangent angles ``alpha = acos(|r| / rho)`` (the tangent points Q, T of Eqs 3.3-3.5);
    * ``Delta``: the angle from P' to S' swept in the direction of travel, in [0, 2 pi);
    * wrap angle ``phi = Delta - alpha_P - alpha_S`` = the arc Q'T' (Algorithm 3.2 line 20);
    * wrapping iff ``phi > 0`` and both points lie outside the cylinder; otherwise the
      straight length ``|PS|`` (Eq 3.8). Eq 3.6 / Algorithm 3.2 line 18 also require
      ``phi <= pi``; past that the printed rule switches to the straight line *through* the
      cylinder and the length jumps (3.00 -> 7.36 in a unit example). hand_ocp keeps wrapping
      past ``pi`` (the length and its derivatives stay continuous there) and flags it: a wrap
      of more than half a turn means the cylinder's sense is probably wrong;
    * wrapped: the planar path ``L = sqrt(rho_P^2 - r^2) + |r| phi + sqrt(rho_S^2 - r^2)``
      and z varying in proportion to the planar arc length (Eq 3.11, the helix of
      Algorithm 3.2 lines 22-24), so ``l = sqrt(L^2 + (z_S - z_P)^2)`` (Eqs 3.9-3.12).

    The two branches are joined with ``casadi.if_else``; at wrap onset (``phi = 0``) the
    lengths and their first derivatives agree (the tangent line is the straight line).

Wrap flags (:func:`wrap_length`, ``Hand.wrapping_fun``)
    ``0`` the straight line clears the cylinder; ``1`` wrapped, ``0 < phi <= pi``; ``2``
    wrapped beyond half a turn, ``phi > pi`` (suspect sense); ``-1`` a bounding point lies
    inside the cylinder: the path cannot be computed and the straight length is returned.
    A point inside its cylinder at the rest posture is refused when a model is loaded
    (:func:`points_inside_obstacles`); ``Hand.wrapping(q)`` warns about ``-1`` and ``2``.
    The only discontinuity left is ``Delta -> 2 pi`` (a wrap of a full turn), flagged ``2``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pinocchio as pin

from hand_ocp import opensim_functions, opensim_multiwrap, opensim_wrapping
from hand_ocp.frozen import FrozenDict, freeze, readonly


@dataclass(frozen=True)
class Obstacle:
    """A wrapping cylinder fixed in a link.

    Attributes
    ----------
    body : str
        URDF link the cylinder is fixed in.
    centre : numpy.ndarray, shape (3,)
        A point of the cylinder axis in ``body``, m.
    axis : numpy.ndarray, shape (3,)
        Unit axis direction in ``body``.
    radius : float
        Signed radius, m: the sign selects the wrapping sense about ``axis`` (Fig 3.18).
    """

    body: str
    centre: np.ndarray
    axis: np.ndarray
    radius: float

    def frame(self):
        """Rotation body <- {O} whose third column is the axis."""
        z = np.asarray(self.axis, float) / np.linalg.norm(self.axis)
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        return np.column_stack([x, np.cross(z, x), z])


    def __post_init__(self):
        object.__setattr__(self, "centre", readonly(self.centre))
        object.__setattr__(self, "axis", readonly(self.axis))
        object.__setattr__(self, "radius", float(self.radius))


#: Highest power of the joint angle a moving point's coordinates may use.
MAX_MOVING_DEGREE = 6


@dataclass(frozen=True)
class Point:
    """A bounding point of a path: fixed in a link, or moving with one joint angle.

    Attributes
    ----------
    body : str
        URDF link whose frame the point is expressed in.
    position : numpy.ndarray, shape (3,)
        In the link frame, m (at ``theta = 0`` for a moving point).
    coordinate : str or None
        A moving point's joint (OpenSim's ``MovingPathPoint``): its position in ``body`` is
        ``position + sum_k coefficients[k - 1] theta^k``, ``theta`` the joint's angle (rad).
        Its moment arm about that joint then includes the point's motion (``J = -dl/dq`` by
        AD through the polynomial).
    coefficients : numpy.ndarray, shape (K, 3)
        m / rad^k, k = 1 .. K <= ``MAX_MOVING_DEGREE``; empty for a fixed point.
    active : tuple of (str, float, float) or None
        ``(joint, lo, hi)`` of OpenSim's ``ConditionalPathPoint``: the point is on the path only
        while ``lo - 1e-5 <= theta <= hi + 1e-5`` (rad), as OpenSim has it; None: always.
    functions : tuple of 3 specs, or ()
        OpenSim's ``MovingPathPoint``: the x, y, z of the point in its OpenSim body are these
        :func:`hand_ocp.opensim_functions.function_expr` specs of ``theta``; in the link frame
        the point is ``position + rotation @ (fx, fy, fz)`` (the body's frame in the link's).
    rotation : numpy.ndarray, shape (3, 3) or None
        Link <- OpenSim body, for ``functions``.
    """

    body: str
    position: np.ndarray
    coordinate: str = None
    coefficients: np.ndarray = ()
    active: tuple = None
    functions: tuple = ()
    rotation: np.ndarray = None

    def __post_init__(self):
        object.__setattr__(self, "position", readonly(self.position))
        object.__setattr__(self, "functions", tuple(self.functions))
        if self.functions:
            if self.coordinate is None or len(self.functions) != 3 or len(self.coefficients):
                raise ValueError("a function-driven moving point needs a coordinate and x, y, z functions, and no polynomial coefficients")
            object.__setattr__(self, "rotation", readonly(np.eye(3) if self.rotation is None else self.rotation))
            object.__setattr__(self, "coefficients", readonly(np.zeros((0, 3))))
            return
        coefficients = np.asarray(self.coefficients, float).reshape(-1, 3)
        if (self.coordinate is None) != (coefficients.shape[0] == 0):
            raise ValueError("a moving point needs both a coordinate and its coefficients (a fixed point neither)")
        if coefficients.shape[0] > MAX_MOVING_DEGREE:
            raise ValueError(f"a moving point's polynomial has degree {coefficients.shape[0]} > {MAX_MOVING_DEGREE}")
        object.__setattr__(self, "coefficients", readonly(coefficients))

    def local(self, theta=0.0):
        """Position in ``body`` at the joint angle ``theta`` (float or SX), m."""
        if self.coordinate is None:
            return self.position
        if self.functions:
            numeric = not isinstance(theta, (ca.SX, ca.MX))
            X = ca.DM(theta) if numeric else theta
            out = ca.DM(self.position) + ca.mtimes(ca.DM(self.rotation), ca.vertcat(*[opensim_functions.function_expr(f, X) for f in self.functions]))
            return np.array(out).ravel() if numeric else out
        out, power = ca.DM(self.position) if isinstance(theta, (ca.SX, ca.MX)) else np.array(self.position, float), 1.0
        for row in self.coefficients:
            power = power * theta
            out = out + power * (ca.DM(row) if isinstance(theta, (ca.SX, ca.MX)) else row)
        return out


@dataclass(frozen=True)
class MusclePath:
    """One musculotendon path (one of the 47 of Table 3.2).

    Attributes
    ----------
    name : str
        Path name (e.g. ``FDP2``).
    muscle : str
        The muscle (one of the 27) the path belongs to.
    role : str or None
        ``flexor``, ``extensor`` or ``intrinsic`` (used for documentation and sign checks);
        None where the source has no such notion (an imported OpenSim muscle).
    points : tuple of Point
    obstacles : FrozenDict of int -> Obstacle
        Keyed by segment index ``n`` (the segment from ``points[n]`` to ``points[n + 1]``).
    hill : FrozenDict or None
        Hill parameters from the muscle file (``max_isometric_force`` N = S PCSA,
        ``optimal_fiber_length`` m, ``pcsa`` m², ``source``; an imported OpenSim muscle
        has ``tendon_slack_length`` m, ``pennation_angle`` rad, ``max_contraction_velocity``
        l_m,o/s instead of ``pcsa``).
    wraps : tuple of opensim_wrapping.PathWrap
        OpenSim wrap objects of an imported path (at most one; then ``obstacles`` is empty):
        its length follows OpenSim's rules (:mod:`hand_ocp.opensim_wrapping`).

    Every field is immutable (the lengths and moment arms of a model are cached graphs of it).
    """

    name: str
    muscle: str
    role: str
    points: tuple
    obstacles: FrozenDict = field(default_factory=FrozenDict)
    hill: FrozenDict = None  # max_isometric_force [N], optimal_fiber_length [m], pcsa [m²], source
    wraps: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "points", tuple(self.points))
        object.__setattr__(self, "wraps", tuple(self.wraps))
        if self.wraps and self.obstacles:
            raise ValueError(f"path {self.name}: OpenSim wrap objects and Garner-Pandy obstacles cannot share a path")
        object.__setattr__(self, "obstacles", FrozenDict(self.obstacles))
        if self.hill is not None:
            object.__setattr__(self, "hill", freeze(dict(self.hill)))


def _planar_angle(a, b):
    """Signed angle from planar vector a to b, in (-pi, pi]."""
    return ca.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])


def wrap_length(P, S, radius):
    """Length of the path P -> S over a cylinder along z through the origin (Algorithm 3.2).

    Parameters
    ----------
    P, S : casadi.SX or numpy.ndarray, shape (3,)
        Bounding points in the cylinder frame {O}, m.
    radius : float
        Signed radius, m (``> 0``: clockwise about +z from P to S, Eqs 3.4-3.5).

    Returns
    -------
    length : casadi.SX
        m, ``l_PQTS`` when wrapping, ``l_PS`` otherwise.
    flag : casadi.SX
        Wrap flag: 1 wrapped (``0 < phi <= pi``), 2 wrapped beyond half a turn, 0 clear,
        -1 a bounding point inside the cylinder (see the module notes).

    Examples
    --------
    Points at distance 2 on either side of a unit cylinder: two tangents of length sqrt(3)
    and the arc between the tangent points, pi - 2 acos(1/2) = pi/3.

    >>> import math
    >>> length, wraps = wrap_length(np.array([2.0, 0.0, 0.0]), np.array([-2.0, 0.0, 0.0]), 1.0)
    >>> abs(float(length) - (2 * math.sqrt(3) + math.pi / 3)) < 1e-14, int(wraps)
    (True, 1)
    """
    w = _wrap_terms(P, S, radius)
    straight = ca.norm_2(w["P"] - w["S"])
    phi = w["phi"]
    flag = ca.if_else(w["outside"], ca.if_else(phi > 0, ca.if_else(phi > math.pi, 2, 1), 0), -1)
    return ca.if_else(w["wrapping"], w["length"], straight), flag


def _wrap_terms(P, S, radius):
    """The quantities of Algorithm 3.2 shared by :func:`wrap_length` and :func:`wrap_polyline` (SX)."""
    P, S = ca.SX(P) if not isinstance(P, ca.SX) else P, ca.SX(S) if not isinstance(S, ca.SX) else S
    R = abs(float(radius))
    sense = -1.0 if radius > 0 else 1.0  # direction of travel about +z (Eqs 3.4-3.5)
    rho_P = ca.sqrt(P[0] ** 2 + P[1] ** 2)
    rho_S = ca.sqrt(S[0] ** 2 + S[1] ** 2)
    outside = ca.logic_and(rho_P > R, rho_S > R)
    # guarded values so the unused branch stays finite
    rho_Pg, rho_Sg = ca.fmax(rho_P, R * (1 + 1e-12)), ca.fmax(rho_S, R * (1 + 1e-12))
    alpha_P, alpha_S = ca.acos(R / rho_Pg), ca.acos(R / rho_Sg)
    delta = sense * _planar_angle(P, S)
    delta = ca.if_else(delta < 0, delta + 2 * math.pi, delta)
    phi = delta - alpha_P - alpha_S
    l_pq, l_ts = ca.sqrt(rho_Pg**2 - R**2), ca.sqrt(rho_Sg**2 - R**2)
    planar = l_pq + R * ca.fmax(phi, 0) + l_ts
    return {
        "P": P, "S": S, "R": R, "sense": sense, "outside": outside, "alpha_P": alpha_P, "phi": phi, "l_pq": l_pq, "l_ts": l_ts,
        "planar": planar, "wrapping": ca.logic_and(outside, phi > 0), "length": ca.sqrt(planar**2 + (S[2] - P[2]) ** 2),
    }  # fmt: skip


def wrap_polyline(P, S, radius, samples):
    """Points of the path P -> S over a cylinder, for drawing: the tangent points Q, T and the helix between.

    Parameters
    ----------
    P, S : casadi.SX, shape (3,)
        Bounding points in the cylinder frame {O}, m.
    radius : float
        Signed radius, m (as :func:`wrap_length`).
    samples : int
        Points on the arc, Q and T included (>= 2).

    Returns
    -------
    casadi.SX, shape (3, samples)
        In {O}, m. Wrapped: ``samples`` points of the helix Q -> T at equal angle steps (z
        linear in the arc angle, Eq 3.11), so that ``|PQ| + arc + |TS|`` is the length of
        :func:`wrap_length`; the chords of ``n = samples - 1`` pieces fall short of the helix by at
        most ``|r| phi^3 / (24 n^2)``. Not wrapped: equally spaced points of the straight line
        P -> S (the polyline length is then ``|PS|`` exactly).
    """
    if samples < 2:
        raise ValueError("an arc needs at least 2 samples (its tangent points)")
    w = _wrap_terms(P, S, radius)
    P, S, R, sense = w["P"], w["S"], w["R"], w["sense"]
    span = ca.fmax(w["planar"], 1e-300)
    zq = P[2] + (S[2] - P[2]) * w["l_pq"] / span  # Eq 3.11a
    zt = S[2] - (S[2] - P[2]) * w["l_ts"] / span  # Eq 3.11b
    th_q = ca.atan2(P[1], P[0]) + sense * w["alpha_P"]
    cols = []
    for k in range(samples):
        s = k / (samples - 1)
        th = th_q + sense * s * ca.fmax(w["phi"], 0)
        helix = ca.vertcat(R * ca.cos(th), R * ca.sin(th), zq + s * (zt - zq))
        cols.append(ca.if_else(w["wrapping"], helix, P + s * (S - P)))
    return ca.horzcat(*cols)


def tangent_points(P, S, radius):
    """Numeric obstacle via-points Q and T in {O} (for checks and plots), m.

    Q' and T' are the tangent points of Eqs 3.3-3.5 on the side of the wrapping sense; their
    z-components follow Eq 3.11.

    Returns
    -------
    Q, T : numpy.ndarray, shape (3,), or None
        None when the path does not wrap.
    wrapping : bool
    """
    P, S = np.asarray(P, float), np.asarray(S, float)
    length, flag = (float(x) for x in ca.evalf(ca.vertcat(*wrap_length(ca.DM(P), ca.DM(S), radius))).full().ravel())
    if flag < 1:
        return None, None, False
    R, sense = abs(radius), -math.copysign(1.0, radius)
    rho_P, rho_S = math.hypot(P[0], P[1]), math.hypot(S[0], S[1])
    a_P, a_S = math.acos(R / rho_P), math.acos(R / rho_S)
    th_Q = math.atan2(P[1], P[0]) + sense * a_P
    th_T = math.atan2(S[1], S[0]) - sense * a_S
    l_pq, l_ts = math.sqrt(rho_P**2 - R**2), math.sqrt(rho_S**2 - R**2)
    planar = math.sqrt(max(length**2 - (S[2] - P[2]) ** 2, 0.0))
    zq = P[2] + (S[2] - P[2]) * l_pq / planar  # Eq 3.11a
    zt = S[2] - (S[2] - P[2]) * l_ts / planar  # Eq 3.11b
    return (
        np.array([R * math.cos(th_Q), R * math.sin(th_Q), zq]),
        np.array([R * math.cos(th_T), R * math.sin(th_T), zt]),
        True,
    )


# -- building expressions -----------------------------------------------------------------
def point_in_world(point, placements, angle=None):
    """World position of a bounding point: ``p_body + R_body @ local`` (SX, m).

    ``angle(name)`` gives a joint's angle (SX) for moving points.
    """
    p, R = placements[point.body]
    if point.coordinate is None:
        return p + ca.mtimes(R, ca.DM(point.position))
    if angle is None:
        raise ValueError(f"point on {point.body} moves with {point.coordinate}: its joint angle is needed")
    return p + ca.mtimes(R, point.local(angle(point.coordinate)))


def _in_obstacle_frame(obstacle, placements, *points):
    """World points expressed in the cylinder frame {O} (Eq 3.2)."""
    p, R = placements[obstacle.body]
    RO, centre = ca.DM(obstacle.frame()), ca.DM(obstacle.centre)
    return [ca.mtimes(RO.T, ca.mtimes(R.T, X - p) - centre) for X in points]


def segment_length(A, B, obstacle, placements):
    """Length of one segment between world points A and B (Algorithm 3.1 lines 15-19), m."""
    if obstacle is None:
        return ca.norm_2(A - B)
    return wrap_length(*_in_obstacle_frame(obstacle, placements, A, B), obstacle.radius)[0]


def check_coordinates(paths, joint_names):
    """``paths``, or a ValueError naming the first moving point whose joint the model lacks."""
    for path in paths:
        for pt in path.points:
            if pt.coordinate is not None and pt.coordinate not in joint_names:
                raise ValueError(f"path {path.name}: a point moves with '{pt.coordinate}', which is not a joint of this model")
            if pt.active is not None and pt.active[0] not in joint_names:
                raise ValueError(f"path {path.name}: a point is on the path by the angle of '{pt.active[0]}', which is not a joint of this model")
    return paths


def _within(theta, lo, hi):
    return ca.logic_and(theta >= lo - 1e-5, theta <= hi + 1e-5)


def _active_flags(path, angle):
    """SX 1/0 per point: on the path (always, or a ConditionalPathPoint within its range)."""
    return [ca.SX(1) if pt.active is None else _within(angle(pt.active[0]), *pt.active[1:]) for pt in path.points]


def path_length(path, placements, angle=None):
    """Musculotendon length ``l_mt,i(q)`` of one path (Eq 3.1), SX, m (``angle``: see
    :func:`point_in_world`)."""
    X = [point_in_world(pt, placements, angle) for pt in path.points]
    if any(pt.active is not None for pt in path.points):
        on = _active_flags(path, angle)
        return opensim_wrapping.conditional_length(X, on)
    if len(path.wraps) > 1:
        return opensim_multiwrap.path_length(X, path.wraps, placements)
    if path.wraps:
        return opensim_wrapping.path_length(X, (path.wraps[0], placements))[0]
    return sum(segment_length(X[n], X[n + 1], path.obstacles.get(n), placements) for n in range(len(X) - 1))


def wrapping_flags(path, placements, angle=None):
    """SX vector of the wrap flag of each obstacle of ``path``, in segment order (see the module notes)."""
    X = [point_in_world(pt, placements, angle) for pt in path.points]
    flags = [wrap_length(*_in_obstacle_frame(ob, placements, X[n], X[n + 1]), ob.radius)[1] for n, ob in sorted(path.obstacles.items())]
    return ca.vertcat(*flags)


def path_polyline(path, placements, angle=None, samples=12):
    """World points of one path for drawing: its bounding points with each obstacle's arc between.

    Built from the same terms as :func:`path_length` (Algorithm 3.2), so the length of the
    polyline is ``l_mt`` up to the chord error of the arcs (see :func:`wrap_polyline`).

    Returns
    -------
    casadi.SX, shape (3, n_points + samples n_obstacles)
        m, in the base frame, in path order. A path over several OpenSim wrap objects:
        (3, samples (n_points + 2 n_wraps)), its points and each wrap's surface part as
        OpenSim draws them (:func:`hand_ocp.opensim_multiwrap.path_points`).
    """
    X = [point_in_world(pt, placements, angle) for pt in path.points]
    if len(path.wraps) > 1:
        return opensim_multiwrap.path_points(X, path.wraps, placements, samples)
    if path.wraps or any(pt.active is not None for pt in path.points):
        on = _active_flags(path, angle)
        return opensim_wrapping.path_polyline(X, on, (path.wraps[0], placements) if path.wraps else None, samples)
    cols = [X[0]]
    for n in range(len(X) - 1):
        ob = path.obstacles.get(n)
        if ob is not None:
            p, R = placements[ob.body]
            RO, centre = ca.DM(ob.frame()), ca.DM(ob.centre)
            arc = wrap_polyline(*_in_obstacle_frame(ob, placements, X[n], X[n + 1]), ob.radius, samples)
            cols.append(ca.repmat(p, 1, samples) + ca.mtimes(R, ca.repmat(centre, 1, samples) + ca.mtimes(RO, arc)))
        cols.append(X[n + 1])
    return ca.horzcat(*cols)


#: Wrap flags that a numeric evaluation warns about, and what they mean.
SUSPECT_FLAGS = {-1: "a bounding point lies inside the cylinder (straight length returned)", 2: "wraps beyond half a turn (check the cylinder's sense)"}


def warn_about_flags(flags, obstacle_names):
    """RuntimeWarning naming the obstacles whose flag (..., n_obstacles) is -1 or 2 anywhere."""
    for code, what in SUSPECT_FLAGS.items():
        hit = np.nonzero((np.asarray(flags) == code).reshape(-1, len(obstacle_names)).any(axis=0))[0]
        if hit.size:
            warnings.warn(f"{', '.join(obstacle_names[k] for k in hit[:6])}: {what}", RuntimeWarning, stacklevel=3)


def numeric_placements(model, q):
    """``{link: (position (3,), rotation (3, 3))}`` of every BODY frame of a Pinocchio model at ``q``, m."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    return {f.name: (data.oMf[i].translation.copy(), data.oMf[i].rotation.copy()) for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}


def points_inside_obstacles(path, placements):
    """Bounding points that lie inside their segment's cylinder at the given placements.

    Parameters
    ----------
    path : MusclePath
    placements : dict of str -> (numpy.ndarray (3,), numpy.ndarray (3, 3))
        Numeric link placements (position, rotation) in the base frame, m.

    Returns
    -------
    list of (segment, point index, distance from the axis m, radius m)
    """
    out = []
    for n, ob in sorted(path.obstacles.items()):
        p, R = placements[ob.body]
        RO = ob.frame()
        for i in (n, n + 1):
            pb, Rb = placements[path.points[i].body]
            X = pb + Rb @ path.points[i].position
            local = RO.T @ (R.T @ (X - p) - ob.centre)
            rho = float(np.hypot(local[0], local[1]))
            if rho <= abs(ob.radius):
                out.append((n, i, rho, abs(ob.radius)))
    return out


def joints_between(model, body_a, body_b):
    """Pinocchio joint ids (> 0) on the kinematic path between two links.

    A path segment from a point on ``body_a`` to one on ``body_b`` crosses exactly these
    joints (the symmetric difference of the two links' supports).
    """
    joint = lambda name: model.frames[model.getFrameId(name)].parentJoint  # noqa: E731
    between = set(model.supports[joint(body_a)]) ^ set(model.supports[joint(body_b)])
    return sorted(j for j in between if j > 0)


def on_chain(model, link, a, b):
    """Whether ``link`` is ``a``, ``b`` or a link moved by a joint between them."""
    return link in (a, b) or model.frames[model.getFrameId(link)].parentJoint in joints_between(model, a, b)


def crossed_joints(model, path):
    """Names of the joints a path crosses (between the links of consecutive points, and the
    joints its moving points follow)."""
    out = {model.getJointId(pt.coordinate) for pt in path.points if pt.coordinate is not None}
    bodies = [pt.body for pt in path.points]
    for a, b in zip(bodies[:-1], bodies[1:]):
        out |= set(joints_between(model, a, b))
    return [model.names[j] for j in sorted(out)]


def length_rate(J, v):
    """Musculotendon length change rates ``ldot_mt = -J v`` (Eq 3.16), m/s.

    Parameters
    ----------
    J : numpy.ndarray, shape (n_paths, nq) or (T, n_paths, nq)
        Moment arms, m.
    v : numpy.ndarray, shape (nq,) or (T, nq)
        Joint velocities, rad/s.

    Examples
    --------
    >>> length_rate(np.array([[0.01, 0.0]]), np.array([2.0, 5.0]))
    array([-0.02])
    """
    return -np.einsum("...ij,...j->...i", J, v)


def moment_arms_fd(length_fun, q, delta=1e-5, scheme="forward"):
    """Finite-difference moment arms ``-dl/dq`` of a length Function (baselines, Eq 3.15).

    Parameters
    ----------
    length_fun : casadi.Function
        ``q (nq,) -> l_mt (n_paths,)``, m.
    q : numpy.ndarray, shape (nq,) or (T, nq)
        rad.
    delta : float
        Step, rad.
    scheme : {"forward", "central"}

    Returns
    -------
    numpy.ndarray, shape (n_paths, nq) or (T, n_paths, nq)
        m.
    """
    if scheme not in ("forward", "central"):
        raise ValueError(f"scheme must be 'forward' or 'central', got {scheme!r}")
    if not delta > 0:
        raise ValueError(f"delta must be positive, got {delta}")
    if q.ndim == 2:
        return np.stack([moment_arms_fd(length_fun, qk, delta, scheme) for qk in q])
    nq = q.shape[0]
    E = np.eye(nq) * delta
    lower = q[:, None] - E if scheme == "central" else q[:, None]
    out = np.asarray(length_fun.map(lower.shape[1] + nq, "serial")(np.column_stack([q[:, None] + E, lower])).full())
    return -(out[:, :nq] - out[:, nq:]) / (delta * (2 if scheme == "central" else 1))


def similarity(model, measured):
    """Similarity coefficient ``s`` of Eq 3.18 (Ma'touq et al. 2019) between two curves.

    Parameters
    ----------
    model, measured : array_like, shape (N,)
        Moment-arm magnitudes over the same joint angles.

    Returns
    -------
    float
        ``s = 1 - (1 - rho) sqrt(c12)``, ``c12 = sigma1/(|mu1|+sigma1) * sigma2/(|mu2|+sigma2)``;
        ``rho`` is Pearson's correlation (taken as 0 when a curve is constant).

    Examples
    --------
    Blind to scale: a curve and three times it are "identical".

    >>> a = np.array([1.0, 2.0, 3.0])
    >>> similarity(a, 3 * a)
    1.0
    """
    a, b = np.asarray(model, float), np.asarray(measured, float)
    if a.shape != b.shape or a.ndim != 1 or a.size < 2:
        raise ValueError("similarity needs two 1-D curves of the same length (>= 2 samples)")
    s1, s2 = a.std(), b.std()
    c12 = (s1 / (abs(a.mean()) + s1) if s1 > 0 else 0.0) * (s2 / (abs(b.mean()) + s2) if s2 > 0 else 0.0)
    rho = float(np.corrcoef(a, b)[0, 1]) if s1 > 0 and s2 > 0 else 0.0
    return 1.0 - (1.0 - rho) * math.sqrt(c12)
