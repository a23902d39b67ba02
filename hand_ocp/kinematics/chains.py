"""Batched numpy forward kinematics of a hand's D-H chains, and the plane geometry of the
thesis method (Eqs 2.10, 2.17-2.26): rotations, in-plane angles, law-of-cosines centres.

Every function works on T frames at once: rotations (T, 3, 3), points (T, 3).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

def rotation(axis, angle):
    """Rodrigues: rotations by ``angle`` (T,) about the unit ``axis`` (3,), shape (T, 3, 3)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def apply(R, p, x):
    """``R x + p`` per frame: R (T, 3, 3), p (T, 3), x (3,) or (T, 3)."""
    return np.einsum("tij,tj->ti", R, np.broadcast_to(x, p.shape)) + p


def local(R, p, X):
    """``R^T (X - p)`` per frame: a point in frame coordinates."""
    return np.einsum("tji,tj->ti", R, X - p)


class Chains:
    """Joint placements and axes of a hand model, for batched forward kinematics in numpy.

    The joint frames of the generated URDF are the D-H frames of Table 2.4, so
    ``oMi[j] = oMi[parent] P_j Rot(axis_j, q_j) Trans_z(d_j)``, where ``d_j`` is the fitted D-H
    offset of Fig 2.6 (zero in the model). A test checks this against Pinocchio.
    """

    def __init__(self, hand):
        model = hand.pinocchio_model
        self.model = model
        data = model.createData()
        q0 = np.zeros(model.nq)
        pin.computeJointJacobians(model, data, q0)
        self.parent = list(model.parents)
        self.P = [(np.array(M.rotation), np.array(M.translation)) for M in model.jointPlacements]
        self.axis = [None] + [np.array(pin.getJointJacobian(model, data, j, pin.LOCAL)[3:, model.joints[j].idx_v]) for j in range(1, model.njoints)]
        self.iq = [None] + [model.joints[j].idx_q for j in range(1, model.njoints)]
        self.frames = {f.name: (f.parentJoint, np.array(f.placement.rotation), np.array(f.placement.translation)) for f in model.frames if f.type == pin.FrameType.BODY}
        self.id = {model.names[j]: j for j in range(1, model.njoints)}
        self.child = {}  # joint -> its (single) child joint in a digit chain
        for j in range(1, model.njoints):
            self.child.setdefault(self.parent[j], j)

    def fk(self, q, dz=None):
        """Placements ``oMi`` of every joint (index 0 = the base), lists of (T,3,3), (T,3)."""
        T = q.shape[0]
        R = [np.broadcast_to(np.eye(3), (T, 3, 3))]
        p = [np.zeros((T, 3))]
        for j in range(1, len(self.parent)):
            PR, Pp = self.P[j]
            Ra, pa = R[self.parent[j]], p[self.parent[j]]
            Rj = Ra @ PR @ rotation(self.axis[j], q[:, self.iq[j]])
            pj = apply(Ra, pa, Pp)
            if dz is not None and j in dz:
                pj = pj + Rj[:, :, 2] * dz[j][:, None]
            R.append(Rj)
            p.append(pj)
        return R, p

    def point(self, fk, body, c):
        """World (base-frame) position of the body-fixed point ``c`` (3,), shape (T, 3)."""
        j, FR, Fp = self.frames[body]
        R, p = fk
        return apply(R[j], p[j], FR @ c + Fp)

    def pre(self, fk, j, origin=None):
        """Frame of joint ``j`` before its rotation (D-H frame {k-1}): (R, p)."""
        R, p = fk
        a = self.parent[j]
        PR, Pp = self.P[j]
        return R[a] @ PR, (apply(R[a], p[a], Pp) if origin is None else origin)

    def set_angle(self, fk, j, qj):
        """Place joint ``j`` (and nothing below it) at angle ``qj`` (T,) in ``fk``."""
        R, p = fk
        FR, Fp = self.pre(fk, j)
        R[j] = FR @ rotation(self.axis[j], qj)
        p[j] = Fp


def fe_plane_angle(FR, Fp, axis, e1, points):
    """Ab/Ad angle that puts ``points`` in the F/E plane through the Ab/Ad axis (Eq 2.10a).

    The plane contains the Ab/Ad axis ``axis`` (frame F coordinates) through F's origin; its
    in-plane distal direction is ``cos(psi) e1 + sin(psi) (axis x e1)``. With one point this
    is Eq 2.10a, ``atan2(Y, X)``; with several it is their principal direction (least-squares
    plane), which stays defined near 90° MCP flexion where the PIP marker alone lies on the
    axis. Returns ``psi`` in (-pi/2, pi/2] and the in-plane spread (m², 0 = degenerate).
    """
    e2 = np.cross(axis, e1)
    Sxx = Syy = Sxy = seen = 0.0
    for X in points:  # a missing point (NaN) is left out; none seen gives NaN
        P = local(FR, Fp, X)
        ok = np.isfinite(P).all(axis=1)
        x, y = np.where(ok, P @ e1, 0.0), np.where(ok, P @ e2, 0.0)
        Sxx, Syy, Sxy, seen = Sxx + x * x, Syy + y * y, Sxy + x * y, seen + ok
    psi = np.where(seen > 0, 0.5 * np.arctan2(2.0 * Sxy, Sxx - Syy), np.nan)
    return psi, np.where(seen > 0, np.hypot(Sxx - Syy, 2.0 * Sxy), np.nan)


def joint_angle(FR, Fp, axis, c, target):
    """Angle about ``axis`` (F coordinates) taking the reference vector ``c`` to ``target``
    (a base-frame point), the skeletal/surface step of Eqs 2.10b-2.13: ``atan2`` of the
    components perpendicular to the axis. ``c`` is where the target sits at zero angle."""
    P = local(FR, Fp, target)
    P = P - np.outer(P @ axis, axis)
    c = c - (c @ axis) * axis
    return np.arctan2(np.cross(c, P) @ axis, P @ c)


def circle_point(A, rA, B, rB, origin, normal, side):
    """Centre of rotation by the law of cosines (Eqs 2.17-2.26) in the F/E plane.

    ``x`` with ``|x - A| = rA`` and ``|x - B| = rB`` on the ``side`` (+1/-1) of the line
    A -> B with respect to the plane normal: the angle at A is
    ``arccos((rA² + |AB|² - rB²) / (2 rA |AB|))`` and ``x = A + rA R(side alpha) e_AB``.
    A and B are projected on the plane through ``origin`` first ("L projected on the 2-D plane", Eq 2.19).
    Returns ``x`` and a boolean mask of frames where the triangle does not close (the
    cosine was clipped to [-1, 1]: the markers disagree with ``|h|`` and the bone lengths).
    """
    A = A - np.sum((A - origin) * normal, axis=1, keepdims=True) * normal
    d = B - A
    d = d - np.sum(d * normal, axis=1, keepdims=True) * normal
    D = np.linalg.norm(d, axis=1)
    e = d / D[:, None]
    cos_a = (rA**2 + D**2 - rB**2) / (2.0 * rA * D)
    bad = np.abs(cos_a) > 1.0
    cos_a = np.clip(cos_a, -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a**2)
    return A + rA * (cos_a[:, None] * e + side * sin_a[:, None] * np.cross(normal, e)), bad
