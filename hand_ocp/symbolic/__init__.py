"""Pinocchio's algorithms evaluated on ``casadi.SX``.

Two backends give the same four named ``casadi.Function`` objects:

``pinocchio.casadi``
    Pinocchio's own Python bindings for the CasADi scalar (conda-forge builds).
``compiled bridge``
    The PyPI ``pin`` wheel has no ``pinocchio.casadi`` module but ships Pinocchio's
    headers; a small C++ unit (``bridge.cpp``) instantiating the same templated
    algorithms on ``casadi::SX`` is compiled once against the installed ``pin`` and
    ``casadi`` wheels and writes the Functions with ``Function.save``.

Set ``HAND_OCP_BACKEND`` to ``bridge`` or ``pinocchio.casadi`` to force one.

Functions
---------
``rnea(q, v, a) -> tau``            inverse dynamics (RNEA), N·m
``mass_matrix(q) -> M``             joint-space inertia (CRBA), kg·m²
``gravity(q) -> g``                 generalised gravity, N·m
``body_placements(q) -> (p, R)``    world position (3, n_bodies), m, and rotations
                                    (3, 3 n_bodies) of every URDF link (BODY frame)
"""

from __future__ import annotations

import os

import casadi as ca
import numpy as np
import pinocchio as pin

from hand_ocp.symbolic import bridge

__all__ = ["backend_name", "load_functions", "BackendError"]

BackendError = bridge.BackendError


def _pinocchio_casadi():
    try:
        import pinocchio.casadi as cpin  # lazy and optional: only conda-forge builds of Pinocchio have it
    except ImportError:
        return None
    return cpin


def backend_name():
    """Name of the backend :func:`load_functions` uses on this installation."""
    forced = os.environ.get("HAND_OCP_BACKEND", "").strip()
    if forced:
        if forced not in ("bridge", "pinocchio.casadi"):
            raise BackendError(f"HAND_OCP_BACKEND must be 'bridge' or 'pinocchio.casadi', got {forced!r}")
        if forced == "pinocchio.casadi" and _pinocchio_casadi() is None:
            raise BackendError("HAND_OCP_BACKEND=pinocchio.casadi but pinocchio.casadi is not importable")
        return "compiled bridge" if forced == "bridge" else forced
    return "pinocchio.casadi" if _pinocchio_casadi() is not None else "compiled bridge"


def _from_pinocchio_casadi(model):
    cpin = _pinocchio_casadi()
    cmodel = cpin.Model(model)
    cdata = cmodel.createData()
    q, v, a = ca.SX.sym("q", model.nq), ca.SX.sym("v", model.nv), ca.SX.sym("a", model.nv)
    tau = cpin.rnea(cmodel, cdata, q, v, a)
    M = cpin.crba(cmodel, cdata, q)
    M = ca.triu(M) + ca.triu(M, False).T  # Pinocchio fills the upper triangle
    g = cpin.computeGeneralizedGravity(cmodel, cdata, q)
    cpin.forwardKinematics(cmodel, cdata, q)
    cpin.updateFramePlacements(cmodel, cdata)
    bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    p = ca.horzcat(*[cdata.oMf[i].translation for i in bodies])
    R = ca.horzcat(*[cdata.oMf[i].rotation for i in bodies])
    functions = {
        "rnea": ca.Function("rnea", [q, v, a], [tau], ["q", "v", "a"], ["tau"]),
        "mass_matrix": ca.Function("mass_matrix", [q], [M], ["q"], ["M"]),
        "gravity": ca.Function("gravity", [q], [g], ["q"], ["g"]),
        "body_placements": ca.Function("body_placements", [q], [p, R], ["q"], ["p", "R"]),
    }
    return functions, [model.frames[i].name for i in bodies]


def load_functions(urdf_text, model, gravity, progress=None):
    """Symbolic RNEA, CRBA, gravity and body placements of a URDF model.

    Parameters
    ----------
    urdf_text : str
        The URDF the numeric ``model`` was built from (the bridge parses it again).
    model : pinocchio.Model
        Numeric model (its ``gravity`` is overwritten by ``gravity`` for the symbolic one).
    gravity : array_like, shape (3,)
        Gravity in the base frame, m/s².
    progress : callable, optional
        Called with one-line status messages (compilation is slow the first time).

    Returns
    -------
    functions : dict of str -> casadi.Function
        ``rnea``, ``mass_matrix``, ``gravity``, ``body_placements``.
    body_names : list of str
        Link names in the column order of ``body_placements``.
    """
    name = backend_name()
    if name == "pinocchio.casadi":
        model = model.copy()
        model.gravity.linear = np.asarray(gravity, dtype=float)
        return _from_pinocchio_casadi(model)
    return bridge.load_functions(urdf_text, gravity, progress=progress)
