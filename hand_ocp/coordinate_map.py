"""Generalised coordinates that are not the kinematic tree's joint angles.

An OpenSim model's generalised coordinates are its *independent* coordinates; the angles of
the tree's joints may be functions of them (a ``SimmSpline`` of a coordinate in a
``CustomJoint``, a ``CoordinateCouplerConstraint``). A :class:`CoordinateMap` holds
``theta = theta(q)`` as a ``casadi.Function`` on SX; :func:`mapped_functions` turns the tree's
functions of ``theta`` into functions of ``q`` by the chain rule and virtual work:

* ``theta_dot = J v`` and ``theta_ddot = J a + (dJ/dt) v``, ``J = d theta / d q``;
* ``tau_q = J^T tau_theta(theta, theta_dot, theta_ddot)`` (the torques that do the same work);
* ``M_q = J^T M_theta J`` and ``g_q = J^T g_theta``; the placements are those at ``theta(q)``.

So lengths, moment arms ``-dl/dq`` and the torque balance are exact total derivatives in q.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from hand_ocp.frozen import readonly


@dataclass(frozen=True)
class CoordinateMap:
    """``theta(q)``: the tree's joint angles (rad or m) from the generalised coordinates.

    Attributes
    ----------
    names : tuple of str
        The generalised coordinates, in the order of ``q``.
    lower, upper : numpy.ndarray, shape (nq,)
        Their ranges (rad or m).
    theta : casadi.Function
        ``q (nq,) -> theta (n_theta,)`` on SX, in the tree's joint order.
    """

    names: tuple
    lower: np.ndarray
    upper: np.ndarray
    theta: ca.Function

    def __post_init__(self):
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "lower", readonly(self.lower))
        object.__setattr__(self, "upper", readonly(self.upper))
        if self.theta.size1_in(0) != len(self.names):
            raise ValueError(f"theta takes {self.theta.size1_in(0)} inputs, the map has {len(self.names)} coordinates")


def mapped_functions(functions, cmap):
    """The tree's ``rnea``, ``mass_matrix``, ``gravity``, ``body_placements`` as functions of q.

    Parameters
    ----------
    functions : dict of str -> casadi.Function
        Of ``theta`` (``symbolic.load_functions``).
    cmap : CoordinateMap

    Returns
    -------
    dict of str -> casadi.Function
        The same names, of ``q`` (and ``v``, ``a``: rad/s, rad/s²), torques in the q directions.
    """
    n = len(cmap.names)
    q, v, a = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    theta = cmap.theta(q)
    J = ca.jacobian(theta, q)
    theta_dot = ca.mtimes(J, v)
    theta_ddot = ca.mtimes(J, a) + ca.mtimes(ca.jacobian(theta_dot, q), v)
    tau = ca.mtimes(J.T, functions["rnea"](theta, theta_dot, theta_ddot))
    M = ca.mtimes([J.T, functions["mass_matrix"](theta), J])
    g = ca.mtimes(J.T, functions["gravity"](theta))
    p, R = functions["body_placements"](theta)
    return {
        "rnea": ca.Function("rnea", [q, v, a], [tau], ["q", "v", "a"], ["tau"]),
        "mass_matrix": ca.Function("mass_matrix", [q], [M], ["q"], ["M"]),
        "gravity": ca.Function("gravity", [q], [g], ["q"], ["g"]),
        "body_placements": ca.Function("body_placements", [q], [p, R], ["q"], ["p", "R"]),
    }
