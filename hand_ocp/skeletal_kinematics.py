"""Model 1, skeletal kinematics: markers -> joint angles (thesis §2.2.1 B-D).

Two estimators share one marker set (Fig 2.7), one {BH} per frame from the BH cluster
(Algorithm 2.1) and one error measure ``E_i = |X_i - X_hat_i|`` (Eq 2.28):

``method="thesis"``, the surface-to-skeleton mapping of the thesis (Algorithm 2.2)
    Surface inverse kinematics ``Q = f^-1(X)`` (Eqs 2.8-2.13, Appendix A.1-A.2); centres of
    rotation ``x_i = X_i - h_i`` with ``h_i`` from the law of cosines (Eqs 2.17-2.26), given
    only the marker distances ``|h_i|`` and the bone lengths; skeletal inverse kinematics
    ``q = g^-1(x)``; the forward path ``X_hat_i = x_hat_i + h_i`` (Eq 2.27) with the D-H
    offsets ``d_k(q_k)`` fitted by polynomial regression (Fig 2.6). Closed form and
    vectorised over frames. See :func:`thesis_inverse` for the geometry and its choices.
``method="optimal"``
    Weighted marker least squares with joint limits, per frame or over the whole trajectory
    with a smoothness term, missing markers simply absent, solved with IPOPT on exact
    derivatives of Pinocchio's forward kinematics and warm-started from the thesis method.

Marker placement (Fig 2.7; ``h_i`` of Eq 2.16)
    Each joint marker sits on the skin over the head of the joint's proximal bone: the joint
    centre plus the bone's Table 2.5 radius toward the dorsal side (the cylinder surface of
    Eq 2.30), fixed in the proximal bone. ``Tip<n>`` sits dorsally at the end of the distal
    phalanx (the nail). ``CMC1`` is on the base of the first metacarpal. The BH cluster
    (BH0, BHx, BHy) is an L-frame 30 mm long, 20 mm dorsal of the third metacarpal's
    mid-shaft and parallel to {BH}; the BT cluster (BT0, BTx, BTy) sits 15 mm dorsal of {BT}.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

FINGER_NUMBER = {"thumb": 1, "index": 2, "middle": 3, "ring": 4, "little": 5}
_SEG_LINK = {"MC": "metacarpal", "PP": "proximal", "MP": "medial", "DP": "distal"}
CLUSTER_SIZE = 0.030  # m
BH_CLUSTER_HEIGHT = 0.020  # m
BT_CLUSTER_HEIGHT = 0.015  # m


@dataclass(frozen=True)
class Marker:
    """A marker fixed in a link: ``position`` in the link frame, m."""

    name: str
    body: str
    position: np.ndarray


@dataclass
class MarkerData:
    """Marker trajectories.

    Attributes
    ----------
    names : list of str
    positions : numpy.ndarray, shape (T, n_markers, 3)
        m, in the world (laboratory) frame; NaN where a marker is missing.
    rate : float
        Hz.
    """

    names: list
    positions: np.ndarray
    rate: float

    @property
    def t(self):
        return np.arange(self.positions.shape[0]) / self.rate


@dataclass
class KinematicsResult:
    """Joint angles from markers.

    Attributes
    ----------
    t : numpy.ndarray, shape (T,)
    q : numpy.ndarray, shape (T, nq)
        rad.
    marker_names : list of str
    marker_error : numpy.ndarray, shape (T, n_markers)
        ``E_i = |X_i - X_hat_i|`` (Eq 2.28), m; NaN where the marker was missing.
    reconstructed : numpy.ndarray, shape (T, n_markers, 3)
        Model marker positions ``X_hat_i`` in {BH}, m (also where the measurement was missing;
        NaN where the thesis method has no angles for the marker's bone).
    base_pose : numpy.ndarray, shape (T, 4, 4)
        ``W_T_BH``: from the BH cluster (Algorithm 2.1), refined by the optimal method when ``estimate_base``.
    status : list of str
        Per frame: IPOPT's return status (optimal) or ``"ok"`` / ``"gap: <markers>"`` (thesis).
    timing : dict
        s.
    method : str
    centres_of_rotation : dict of str -> numpy.ndarray (T, 3)
        Thesis method: the estimated centres ``x_i`` in {BH}, m, keyed by marker.
    surface_q : numpy.ndarray, shape (T, nq)
        Thesis method: surface joint configuration ``Q`` (Eq 2.4d), rad.
    gaps : dict of str -> list of (start, stop)
        Frames where each marker is missing.
    singular : dict of str -> numpy.ndarray
        Thesis method: frames where an equation of the method is singular or does not close,
        and how it was handled.
    dh_offsets : dict of str -> numpy.ndarray
        Thesis method: coefficients of the fitted ``d_k(q_k)`` polynomials (Fig 2.6), m.
    out_of_range : dict of str -> numpy.ndarray
        Thesis method: frames where a joint's estimate lies more than 1 mrad outside its range
        of motion (the closed form has no limits; the optimal method enforces them).
    """

    t: np.ndarray
    q: np.ndarray
    marker_names: list
    marker_error: np.ndarray
    reconstructed: np.ndarray
    base_pose: np.ndarray
    status: list
    timing: dict = field(default_factory=dict)
    method: str = "optimal"
    centres_of_rotation: dict = field(default_factory=dict)
    surface_q: np.ndarray = None
    gaps: dict = field(default_factory=dict)
    singular: dict = field(default_factory=dict)
    dh_offsets: dict = field(default_factory=dict)
    out_of_range: dict = field(default_factory=dict)

    @property
    def converged(self):
        """Per frame, bool: the thesis method produced angles (no gap), or IPOPT converged.

        IPOPT's ``Search_Direction_Becomes_Too_Small`` counts as converged: it is what IPOPT
        returns at a zero-residual fit (noise-free markers), where no step can lower the
        cost; ``status`` keeps IPOPT's own words.
        """
        good = {"ok", "Solve_Succeeded", "Solved_To_Acceptable_Level", "Search_Direction_Becomes_Too_Small"}
        return np.array([s in good for s in self.status])


def default_marker_set(hand, thickness=None, skin_offset=0.0):
    """The Fig 2.7 marker set on a generated hand (right or left), list of :class:`Marker`.

    Parameters
    ----------
    thickness : dict of str -> float, optional
        Distance from the joint centre (or the end of the distal phalanx, for ``Tip<n>``)
        to the skin under the marker, m, per marker; default the bone's Table 2.5 radius.
    skin_offset : float
        Skin to marker centre, m (e.g. 0.003 for the thesis' 6 mm markers), added to every
        joint, tip and CMC1 marker. The thesis method's ``|h_i|`` is thickness + skin offset.
    """
    thickness = {} if thickness is None else dict(thickness)
    roles = {f"{j}{n}" for n in (2, 3, 4, 5) for j in ("MCP", "PIP", "DIP", "Tip")} | {"CMC1", "MCP1", "IP1", "Tip1"}
    stray = sorted(set(thickness) - roles)
    if stray:
        raise ValueError(f"thickness given for {stray}, which are not joint, tip or CMC1 markers")
    if not (np.isfinite(skin_offset) and 0.0 <= skin_offset < 0.02):
        raise ValueError(f"skin_offset must be in [0, 20) mm, got {skin_offset * 1e3:g} mm")
    import pinocchio as pin

    model = hand.pinocchio_model
    data = model.createData()
    q0 = np.zeros(model.nq)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)
    T = {f.name: data.oMf[i] for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}
    seg = hand.geometry.segments
    dorsal_bh = np.array([0.0, 0.0, 1.0])
    markers = []

    def fixed(name, body, p_bh):
        oMf = T[body]
        markers.append(Marker(name, body, oMf.rotation.T @ (np.asarray(p_bh) - oMf.translation)))

    for digit in ("index", "middle", "ring", "little"):
        n = FINGER_NUMBER[digit]
        joints = {
            "MCP": (f"{digit}_metacarpal", f"{digit}_mcp_abd_link", "MC"),
            "PIP": (f"{digit}_proximal", f"{digit}_medial", "PP"),
            "DIP": (f"{digit}_medial", f"{digit}_distal", "MP"),
            "Tip": (f"{digit}_distal", f"{digit}_tip", "DP"),
        }
        for label, (body, frame, s) in joints.items():
            r = thickness.get(f"{label}{n}", seg[(digit, s)].radius) + skin_offset
            fixed(f"{label}{n}", body, T[frame].translation + r * dorsal_bh)
    # thumb: dorsal is the extension side, -z of {BT} (flexion moves the thumb toward +z)
    R_bt = T["thumb_base"].rotation
    dorsal_thumb = -R_bt[:, 2]
    for label, (body, frame, s) in {
        "MCP": ("thumb_metacarpal", "thumb_mcp_abd_link", "MC"),
        "IP": ("thumb_proximal", "thumb_ip_ps_link", "PP"),
        "Tip": ("thumb_distal", "thumb_tip", "DP"),
    }.items():
        r = thickness.get(f"{label}1", seg[("thumb", s)].radius) + skin_offset
        fixed(f"{label}1", body, T[frame].translation + r * dorsal_thumb)
    base = T["thumb_base"].translation + 0.15 * seg[("thumb", "MC")].length * R_bt[:, 0]
    fixed("CMC1", "thumb_metacarpal", base + (thickness.get("CMC1", seg[("thumb", "MC")].radius) + skin_offset) * dorsal_thumb)
    # clusters
    bh0 = np.array([0.5 * seg[("middle", "MC")].length, 0.0, BH_CLUSTER_HEIGHT])
    for name, offset in (("BH0", 0), ("BHx", np.array([CLUSTER_SIZE, 0, 0])), ("BHy", np.array([0, CLUSTER_SIZE, 0]))):
        fixed(name, "hand_base", bh0 + offset)
    bt0 = T["thumb_base"].translation + BT_CLUSTER_HEIGHT * dorsal_thumb
    for name, offset in (("BT0", 0), ("BTx", CLUSTER_SIZE * R_bt[:, 0]), ("BTy", CLUSTER_SIZE * R_bt[:, 1])):
        fixed(name, "thumb_base", bt0 + offset)
    return markers


def base_pose_from_cluster(X0, Xx, Xy, bh0_in_bh):
    """``W_T_BH`` from the BH cluster (Algorithm 2.1 lines 4-7), per frame.

    ``e_y`` is orthogonalised against ``e_x`` (Gram-Schmidt) so the rotation stays orthonormal
    with noisy markers; the cluster sits at ``bh0_in_bh`` in {BH}, parallel to it.

    Parameters
    ----------
    X0, Xx, Xy : numpy.ndarray, shape (T, 3)
        BH0, BHx, BHy in the world, m.
    """
    ex = Xx - X0
    ex /= np.linalg.norm(ex, axis=1, keepdims=True)
    ey = Xy - X0
    ey -= np.sum(ey * ex, axis=1, keepdims=True) * ex
    ey /= np.linalg.norm(ey, axis=1, keepdims=True)
    ez = np.cross(ex, ey)
    T = np.zeros((X0.shape[0], 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2] = ex, ey, ez
    T[:, :3, 3] = X0 - np.einsum("tij,j->ti", T[:, :3, :3], bh0_in_bh)
    T[:, 3, 3] = 1.0
    return T


def _triplet_dm(n, rows, cols, vals):
    """An n x n sparse DM from triplets (duplicates summed)."""
    import scipy.sparse

    M = scipy.sparse.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsc()
    M.sum_duplicates()
    return ca.DM(ca.Sparsity(n, n, M.indptr.tolist(), M.indices.tolist()), M.data.tolist())


def _cayley(c):
    """Rotation matrix of the Cayley vector ``c`` (CasADi), smooth and exactly orthogonal."""
    C = ca.skew(c)
    return ca.SX.eye(3) + 2.0 / (1.0 + ca.dot(c, c)) * (C + ca.mtimes(C, C))


def solve_optimal(hand, markers, X_bh, mask, t, weights=None, smoothness=1e-10, mode="trajectory", q0=None, tol=1e-10, max_iter=300, estimate_base=True, locked=()):
    """Marker least squares over joint angles and, optionally, a correction of {BH}.

    ``min sum_k sum_i w_i m_ki |B_k X_hat_i(q_k) - X_ki|^2 + lambda sum_k |z_{k+1} - z_k|^2 / h_k``
    with ``z = (q, c, p)``, ``B_k = (R(c_k), p_k)`` a rigid correction of the cluster frame of
    Algorithm 2.1 (Cayley vector ``c``, translation ``p``) when ``estimate_base``: every
    marker fixed in the hand base (the clusters, MCP2, MCP3) then informs {BH}, not only the
    three of the BH cluster.

    Parameters
    ----------
    X_bh : numpy.ndarray, shape (T, n, 3)
        Measured markers in the cluster {BH}, m (NaN allowed where ``mask`` is 0).
    mask : numpy.ndarray of bool, shape (T, n)
    smoothness : float
        ``lambda``, m² s / rad² (trajectory mode).
    mode : {"trajectory", "frame"}
    estimate_base : bool
    locked : sequence of str
        Joints held at 0 (reduced models, :func:`compare_models`).

    Returns
    -------
    q : numpy.ndarray, shape (T, nq)
    status : list of str
    correction : numpy.ndarray, shape (T, 4, 4)
        ``B_k``: the estimated {BH} in the cluster {BH} (identity when not estimated).
    """
    T, n = mask.shape
    nq = hand.nq
    nb = 6 if estimate_base else 0
    w = np.ones(n) if weights is None else np.asarray(weights, float)
    zs = ca.SX.sym("z", nq + nb)
    X_hat = hand.marker_positions_fun(markers)(zs[:nq])
    if estimate_base:
        X_hat = ca.mtimes(_cayley(zs[nq : nq + 3]), X_hat) + ca.repmat(zs[nq + 3 :], 1, n)
    Xm, Wm = ca.SX.sym("X", 3, n), ca.SX.sym("W", 1, n)  # measured markers and their weights x mask
    residual = 1e3 * (X_hat - Xm)  # mm: keeps IPOPT's tolerances meaningful
    frame_cost = ca.Function("marker_cost", [zs, Xm, Wm], [ca.sum2(Wm * ca.sum1(residual**2))])
    lo = np.concatenate([hand.pinocchio_model.lowerPositionLimit, [-0.5] * 3 + [-0.05] * 3])[: nq + nb]  # rad, Cayley, m
    hi = np.concatenate([hand.pinocchio_model.upperPositionLimit, [0.5] * 3 + [0.05] * 3])[: nq + nb]
    for name in locked:
        lo[hand.joint_names.index(name)] = hi[hand.joint_names.index(name)] = 0.0
    X = np.nan_to_num(X_bh.transpose(0, 2, 1))  # (T, 3, n)
    Wv = (mask * w[None, :]).astype(float)
    ipopt = {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter}
    if q0 is not None:  # a warm start: do not push it away from the joint limits it sits on
        ipopt.update({"mu_init": 1e-4})
    opts = {"print_time": False, "ipopt": ipopt}
    z_init = np.zeros((T, nq + nb))
    if q0 is not None:
        z_init[:, :nq] = np.asarray(q0, float)
    z_init = np.clip(z_init, lo, hi)
    if mode == "frame":
        P = ca.SX.sym("P", 3 * n + n)
        nlp = {"x": zs, "p": P, "f": frame_cost(zs, ca.reshape(P[: 3 * n], 3, n), P[3 * n :].T)}
        solver = ca.nlpsol("marker_ik", "ipopt", nlp, opts)
        Z, status = np.zeros((T, nq + nb)), []
        for k in range(T):
            x0 = z_init[k] if q0 is not None or k == 0 else Z[k - 1]
            sol = solver(x0=x0, p=np.concatenate([X[k].ravel(order="F"), Wv[k]]), lbx=lo, ubx=hi)
            status.append(solver.stats()["return_status"])
            Z[k] = np.asarray(sol["x"]).ravel()
    else:
        nz = nq + nb
        Zm = ca.MX.sym("Z", nz, T)
        Xp, Wp = ca.MX.sym("X", 3, n * T), ca.MX.sym("W", 1, n * T)
        cost = ca.sum2(frame_cost.map(T)(Zm, Xp, Wp))
        # Gauss-Newton Hessian 2 J^T J of the marker residuals (exact for the smoothness
        # term): the cost is a sum of squares, and this is 3-4x cheaper than AD's Hessian
        r = ca.vec(ca.repmat(ca.sqrt(Wm), 3, 1) * residual)
        Jr = ca.jacobian(r, zs)
        gn = ca.Function("marker_gauss_newton", [zs, Xm, Wm], [2.0 * ca.mtimes(Jr.T, Jr)])
        H = ca.diagcat(*ca.horzsplit(gn.map(T)(Zm, Xp, Wp), nz))
        if smoothness and T > 1:
            h = np.diff(t)
            dz = Zm[:, 1:] - Zm[:, :-1]
            cost = cost + 1e6 * smoothness * ca.sum2(ca.sum1(dz**2) / ca.DM(h).T)  # same mm scaling
            c = 2e6 * smoothness / h
            rows, cols, vals = [], [], []
            for k in range(T - 1):
                for i in range(nz):
                    a, b = k * nz + i, (k + 1) * nz + i
                    rows += [a, b, a, b]
                    cols += [a, b, b, a]
                    vals += [c[k], c[k], -c[k], -c[k]]
            H = H + ca.MX(_triplet_dm(nz * T, rows, cols, vals))
        P = ca.vertcat(ca.vec(Xp), ca.vec(Wp))
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 0, 1)
        hess = ca.Function("nlp_hess_l", [ca.vec(Zm), P, lam_f, lam_g], [lam_f * ca.triu(H)], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
        nlp = {"x": ca.vec(Zm), "p": P, "f": cost}
        solver = ca.nlpsol("marker_ik_trajectory", "ipopt", nlp, {**opts, "hess_lag": hess})
        p = np.concatenate([np.concatenate([X[k] for k in range(T)], axis=1).ravel(order="F"), Wv.ravel()])
        sol = solver(x0=z_init.ravel(), p=p, lbx=np.tile(lo, T), ubx=np.tile(hi, T))
        Z = np.asarray(sol["x"]).reshape(T, nz)
        status = [solver.stats()["return_status"]] * T
    B = np.tile(np.eye(4), (T, 1, 1))
    if estimate_base:
        c = ca.SX.sym("c", 3)
        rot = ca.Function("cayley", [c], [_cayley(c)]).map(T)
        B[:, :3, :3] = np.asarray(rot(Z[:, nq : nq + 3].T).full()).reshape(3, T, 3).transpose(1, 0, 2)
        B[:, :3, 3] = Z[:, nq + 3 :]
    return Z[:, :nq], status, B


# -- numpy kinematics of the model (batched over frames) -----------------------------------
def _rotation(axis, angle):
    """Rodrigues: rotations by ``angle`` (T,) about the unit ``axis`` (3,), shape (T, 3, 3)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _apply(R, p, x):
    """``R x + p`` per frame: R (T, 3, 3), p (T, 3), x (3,) or (T, 3)."""
    return np.einsum("tij,tj->ti", R, np.broadcast_to(x, p.shape)) + p


def _local(R, p, X):
    """``R^T (X - p)`` per frame: a point in frame coordinates."""
    return np.einsum("tji,tj->ti", R, X - p)


class _Chains:
    """Joint placements and axes of a hand model, for batched forward kinematics in numpy.

    The joint frames of the generated URDF are the D-H frames of Table 2.4, so
    ``oMi[j] = oMi[parent] P_j Rot(axis_j, q_j) Trans_z(d_j)``, where ``d_j`` is the fitted D-H
    offset of Fig 2.6 (zero in the model). A test checks this against Pinocchio.
    """

    def __init__(self, hand):
        import pinocchio as pin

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
            Rj = Ra @ PR @ _rotation(self.axis[j], q[:, self.iq[j]])
            pj = _apply(Ra, pa, Pp)
            if dz is not None and j in dz:
                pj = pj + Rj[:, :, 2] * dz[j][:, None]
            R.append(Rj)
            p.append(pj)
        return R, p

    def point(self, fk, body, c):
        """World (base-frame) position of the body-fixed point ``c`` (3,), shape (T, 3)."""
        j, FR, Fp = self.frames[body]
        R, p = fk
        return _apply(R[j], p[j], FR @ c + Fp)

    def pre(self, fk, j, origin=None):
        """Frame of joint ``j`` before its rotation (D-H frame {k-1}): (R, p)."""
        R, p = fk
        a = self.parent[j]
        PR, Pp = self.P[j]
        return R[a] @ PR, (_apply(R[a], p[a], Pp) if origin is None else origin)

    def set_angle(self, fk, j, qj):
        """Place joint ``j`` (and nothing below it) at angle ``qj`` (T,) in ``fk``."""
        R, p = fk
        FR, Fp = self.pre(fk, j)
        R[j] = FR @ _rotation(self.axis[j], qj)
        p[j] = Fp


def _fe_plane_angle(FR, Fp, axis, e1, points):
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
        P = _local(FR, Fp, X)
        ok = np.isfinite(P).all(axis=1)
        x, y = np.where(ok, P @ e1, 0.0), np.where(ok, P @ e2, 0.0)
        Sxx, Syy, Sxy, seen = Sxx + x * x, Syy + y * y, Sxy + x * y, seen + ok
    psi = np.where(seen > 0, 0.5 * np.arctan2(2.0 * Sxy, Sxx - Syy), np.nan)
    return psi, np.where(seen > 0, np.hypot(Sxx - Syy, 2.0 * Sxy), np.nan)


def _joint_angle(FR, Fp, axis, c, target):
    """Angle about ``axis`` (F coordinates) taking the reference vector ``c`` to ``target``
    (a base-frame point), the skeletal/surface step of Eqs 2.10b-2.13: ``atan2`` of the
    components perpendicular to the axis. ``c`` is where the target sits at zero angle."""
    P = _local(FR, Fp, target)
    P = P - np.outer(P @ axis, axis)
    c = c - (c @ axis) * axis
    return np.arctan2(np.cross(c, P) @ axis, P @ c)


def _circle_point(A, rA, B, rB, origin, normal, side):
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


#: Marker roles of the thesis method per digit: (proximal ... distal) as in Fig 2.7.
_ROLES = {
    "thumb": ("CMC1", "MCP1", "IP1", "Tip1"),
    **{d: (f"MCP{n}", f"PIP{n}", f"DIP{n}", f"Tip{n}") for d, n in (("index", 2), ("middle", 3), ("ring", 4), ("little", 5))},
}
#: Joint whose centre each marker is paired with (``h_i`` points from it to the marker).
_COR_OF = {"MCP": "mcp_abd", "PIP": "pip_flex", "DIP": "dip_flex", "IP": "ip_ps"}


@dataclass
class ThesisModel:
    """Constants of the thesis method for one hand: bone lengths, ``|h_i|`` and branch signs.

    Attributes
    ----------
    thickness : dict of str -> float
        ``|h_i|`` per marker, m: the distance from the joint centre to the skin marker
        (Algorithm 2.2 input; "joint thickness" in the thesis). ``Tip<n>`` is the nail
        height above the end of the distal phalanx.
    bone_length : dict of str -> float
        Distance between consecutive centres of rotation, m, keyed by the distal joint
        (or ``<digit>_tip``).
    side : dict of str -> float
        Which of the two law-of-cosines solutions is the joint centre (+1/-1 about the
        plane normal), found on the model at q = 0 so that mirrored hands work.
    e1 : dict of str -> numpy.ndarray
        In-plane distal direction of each 2-DoF joint at zero Ab/Ad (frame coordinates).
    bt_in_parent : tuple
        Placement of the thumb's first joint frame in {BT}, (R, p).
    """

    chains: _Chains
    thickness: dict
    bone_length: dict
    side: dict
    e1: dict
    bt_in_parent: tuple


def thesis_model(hand, thickness=None, marker_set=None):
    """Build :class:`ThesisModel` from the hand (bone lengths from its URDF, which scales
    with hand length through Buchholz et al. 1992) and the marker distances ``|h_i|``.

    Parameters
    ----------
    thickness : dict of str -> float, optional
        ``|h_i|`` per marker name, m; defaults to the distances in the hand's marker set
        (the Table 2.5 radii). Unknown names raise.
    marker_set : list of Marker, optional
        Where the default ``|h_i|`` come from; default ``hand.marker_set``.
    """
    if not hasattr(hand, "geometry"):
        raise ValueError("method='thesis' needs a generated hand (Hand.default or Hand.from_hand_length): it relies on the D-H chains of Table 2.4")
    if hand.pinocchio_model.nq != 26:
        raise ValueError("method='thesis' works on the 26-DoF hand, whose base is {BH}; use method='optimal' for the upper limb")
    ch = _Chains(hand)
    markers = {m.name: m for m in (hand.marker_set if marker_set is None else marker_set)}
    missing = [r for roles in _ROLES.values() for r in roles if r not in markers] + [c for c in ("BT0", "BTx", "BTy") if c not in markers]
    if missing:
        raise ValueError(f"method='thesis' needs the Fig 2.7 markers in the marker set; it lacks {missing}")
    q0 = np.zeros((1, hand.nq))
    fk = ch.fk(q0)
    X0 = {n: ch.point(fk, m.body, m.position)[0] for n, m in markers.items()}

    def cor(digit, role):
        if role.startswith("Tip"):
            return ch.point(fk, f"{digit}_tip", np.zeros(3))[0]
        return fk[1][ch.id[f"{digit}_{_COR_OF[role.rstrip('12345')]}"]][0]

    h, lengths = {}, {}
    for digit, roles in _ROLES.items():
        for role in roles[1:] if digit == "thumb" else roles:
            h[role] = float(np.linalg.norm(X0[role] - cor(digit, role)))
        joints = [n for n in hand.joint_names if n.startswith(digit + "_")]
        centres = [fk[1][ch.id[joints[0]]][0]] + [fk[1][ch.id[n]][0] for n in joints[1:]] + [cor(digit, roles[-1])]
        keys = joints[1:] + [f"{digit}_tip"]
        for key, a, b in zip(keys, centres[:-1], centres[1:]):
            if np.linalg.norm(b - a) > 1e-9:
                lengths[key] = float(np.linalg.norm(b - a))
    for name, value in (thickness or {}).items():
        if name not in h:
            raise ValueError(f"thickness given for {name!r}, which is not a joint or tip marker of the thesis method ({sorted(h)})")
        if not (np.isfinite(value) and 0.0 < value < 0.05):
            raise ValueError(f"thickness of {name} must be in (0, 50) mm, got {value * 1e3:g} mm")
        h[name] = float(value)
    model = ThesisModel(ch, h, lengths, {}, {}, (np.eye(3), np.zeros(3)))
    # branch signs and plane references from the model at q = 0 (so mirrored hands work)
    Xb = {n: x[None, :] for n, x in X0.items()}
    sides = _thesis_solve(model, Xb, None, calibrate=True)[4]
    model.side.update(sides)
    return model


def _thumb_frame(model, bt_pose, T):
    """Frame of the thumb's first joint before its rotation, from the identified {BT}
    (Algorithm 2.1), or None to keep the model's."""
    if bt_pose is None:
        return None
    BR, Bp = bt_pose
    MR, Mp = model.bt_in_parent
    return np.broadcast_to(BR @ MR, (T, 3, 3)), np.broadcast_to(BR @ Mp + Bp, (T, 3))


def _thesis_solve(model, X, bt_pose, calibrate=False):
    """The inverse path of Fig 2.6 for all digits; see :func:`thesis_inverse`."""
    ch = model.chains
    T = next(iter(X.values())).shape[0]
    nq = ch.model.nq
    q = np.zeros((T, nq))
    fk = ch.fk(q)
    R, p = fk
    cors, flags, spread, sides, flipped = {}, {}, {}, {}, {}
    h, L = model.thickness, model.bone_length

    def jid(digit, dof):
        return ch.id[f"{digit}_{dof}"]

    def child_c(j):
        """Reference vector of joint j: its child's centre at zero angle, pre-frame coords."""
        if j in ch.child:
            return ch.P[ch.child[j]][1]
        return ch.frames[ch.model.names[j].split("_")[0] + "_tip"][2]

    flex_of = {"cmc_abd": "cmc_flex", "mcp_abd": "mcp_flex", "ip_ps": "ip_flex"}

    def plane(digit, dof, points, frame=None):
        j, k = jid(digit, dof), jid(digit, flex_of[dof])
        FR, Fp = ch.pre(fk, j) if frame is None else frame
        key = f"{digit}_{dof}"
        if calibrate:  # in-plane distal direction at zero Ab/Ad, frame F coordinates
            e1 = ch.P[k][0] @ child_c(k)
            e1 = e1 - (e1 @ ch.axis[j]) * ch.axis[j]
            model.e1[key] = e1 / np.linalg.norm(e1)
        psi, s = _fe_plane_angle(FR, Fp, ch.axis[j], model.e1[key], points)
        q[:, ch.iq[j]] = psi
        R[j], p[j] = FR @ _rotation(ch.axis[j], psi), np.broadcast_to(Fp, (T, 3))
        spread[key] = s
        return psi

    def angle(digit, dof, target, origin=None):
        """g^-1 step: the joint angle that points the bone from ``origin`` (its proximal
        centre; default the chain's own joint position) at ``target`` (its distal centre)."""
        j = jid(digit, dof)
        FR, Fp = ch.pre(fk, j)
        qj = _joint_angle(FR, Fp if origin is None else origin, ch.axis[j], child_c(j), target)
        q[:, ch.iq[j]] = qj
        ch.set_angle(fk, j, qj)
        return qj

    def circle(key, A, rA, B, rB, plane_of, truth=None, flip=1.0, record=True):
        """Law-of-cosines centre; ``flip = -1`` takes the other solution. With ``record``
        False, returns ``(x, frames that did not close)`` instead of noting them."""
        digit, dof = plane_of
        FR, o = ch.pre(fk, jid(digit, dof))
        n = np.einsum("tij,j->ti", FR, ch.axis[jid(digit, dof)])
        if calibrate:
            x_plus, _ = _circle_point(A, rA, B, rB, o, n, 1.0)
            x_minus, _ = _circle_point(A, rA, B, rB, o, n, -1.0)
            sides[key] = 1.0 if np.linalg.norm(x_plus - truth) < np.linalg.norm(x_minus - truth) else -1.0
            return truth
        x, bad = _circle_point(A, rA, B, rB, o, n, flip * model.side[key])
        if not record:
            return x, bad
        flags[key] = bad
        return x

    truth = {}
    if calibrate:  # true centres at q = 0
        for digit, roles in _ROLES.items():
            for role in roles:
                if role.startswith("Tip"):
                    truth[role] = ch.point(fk, f"{digit}_tip", np.zeros(3))
                elif not role.startswith("CMC"):
                    truth[role] = p[jid(digit, _COR_OF[role.rstrip("12345")])].copy()

    for digit, roles in _ROLES.items():
        if digit == "thumb":
            cmc, mcp, ip, tip = roles
            j0 = jid(digit, "cmc_abd")
            plane(digit, "cmc_abd", [X[mcp], X[cmc]], _thumb_frame(model, bt_pose, T))
            x_cmc = p[j0]
            x_mcp = circle(mcp, x_cmc, L[f"{digit}_mcp_abd"], X[mcp], h[mcp], (digit, "cmc_flex"), truth.get(mcp))
            angle(digit, "cmc_flex", x_mcp)
            plane(digit, "mcp_abd", [X[ip]])
            x_ip = circle(ip, p[jid(digit, "mcp_abd")], L[f"{digit}_ip_ps"], X[ip], h[ip], (digit, "mcp_flex"), truth.get(ip))
            angle(digit, "mcp_flex", x_ip)
            plane(digit, "ip_ps", [X[tip]])
            x_tip = circle(tip, p[jid(digit, "ip_ps")], L[f"{digit}_tip"], X[tip], h[tip], (digit, "ip_flex"), truth.get(tip))
            angle(digit, "ip_flex", x_tip)
            cors.update({mcp: x_mcp, ip: x_ip, tip: x_tip, cmc: x_cmc})
            continue
        mcp, pip, dip, tip = roles
        if digit in ("ring", "little"):  # CMC4/5 (palm arc): plane and depth from the MCP marker
            plane(digit, "cmc_abd", [X[mcp]])
            x_cmc = p[jid(digit, "cmc_abd")]
            x_mcp_prox = circle(mcp + "_cmc", x_cmc, L[f"{digit}_mcp_abd"], X[mcp], h[mcp], (digit, "cmc_flex"), truth.get(mcp))
            angle(digit, "cmc_flex", x_mcp_prox)
        plane(digit, "mcp_abd", [X[pip], X[dip], X[tip]])
        n = (digit, "mcp_flex")
        l_dp, l_mp, l_pp = L[f"{digit}_tip"], L[f"{digit}_dip_flex"], L[f"{digit}_pip_flex"]
        # the nail marker sits |h_Tip| above the end of the distal phalanx: |X_Tip - x_DIP|² = l_DP² + |h_Tip|²
        l_tip = np.hypot(l_dp, h[tip])
        if digit in ("index", "middle"):  # the MCP centre and the metacarpal, known
            anchor = p[jid(digit, "mcp_abd")]
            mc_base = ch.point(fk, f"{digit}_metacarpal", np.zeros(3))
        else:
            anchor, mc_base = x_mcp_prox, x_cmc
        if calibrate:
            x_dip = circle(dip, X[dip], h[dip], X[tip], l_tip, n, truth[dip])
            x_tip = circle(tip, x_dip, l_dp, X[tip], h[tip], n, truth[tip])
            x_pip = circle(pip, X[pip], h[pip], x_dip, l_mp, n, truth[pip])
            x_mcp = circle(mcp, X[mcp], h[mcp], x_pip, l_pp, n, truth[mcp])
        else:
            # Each law-of-cosines step has two solutions (the sign of the arccos). The one of
            # the thesis' sums (alpha' + alpha'', Eq 2.24) holds while the marker offset is not
            # yet parallel to the next bone: below 90° PIP or MCP flexion and, with the nail
            # marker, about 68° DIP flexion; past that the other one does. Both are kept, and
            # per frame the chain is chosen whose marker offsets stand most nearly
            # perpendicular to their proximal bones (markers over the bone heads, Fig 2.4),
            # the metacarpal and the MCP centre being known (fixed in {BH} for digits 2-3,
            # from the CMC step for 4-5).
            def skew(X_m, x, bone):  # |cos| of the angle between a marker offset and its bone
                a, b = X_m - x, bone
                return np.abs(np.sum(a * b, axis=1)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))

            chains = []
            for s_dip in (1.0, -1.0):
                # DIP (Eqs 2.17-2.21): the triangle X_DIP, x_DIP, X_Tip
                x_dip, b_dip = circle(dip, X[dip], h[dip], X[tip], l_tip, n, flip=s_dip, record=False)
                x_tip, b_tip = circle(tip, x_dip, l_dp, X[tip], h[tip], n, record=False)
                for s_pip in (1.0, -1.0):
                    # PIP (Eqs 2.22-2.25): X_PIP-X_DIP-x_DIP (alpha') and X_PIP-x_PIP-x_DIP (alpha'')
                    x_pip, b_pip = circle(pip, X[pip], h[pip], x_dip, l_mp, n, flip=s_pip, record=False)
                    for s_mcp in (1.0, -1.0):
                        # MCP (Eq 2.26): X_MCP-X_PIP-x_PIP and X_MCP-x_MCP-x_PIP
                        x_mcp, b_mcp = circle(mcp, X[mcp], h[mcp], x_pip, l_pp, n, flip=s_mcp, record=False)
                        score = skew(X[dip], x_dip, x_dip - x_pip) + skew(X[pip], x_pip, x_pip - anchor) + skew(X[mcp], x_mcp, anchor - mc_base)
                        chains.append(((s_dip, s_pip, s_mcp), (x_dip, x_tip, x_pip, x_mcp), (b_dip, b_tip, b_pip, b_mcp), score))
            score = np.stack([c[3] for c in chains])
            best = np.argmin(np.where(np.isnan(score), np.inf, score), axis=0)
            frames = np.arange(T)
            x_dip, x_tip, x_pip, x_mcp = (np.stack([c[1][i] for c in chains])[best, frames] for i in range(4))
            for i, key in enumerate((dip, tip, pip, mcp)):
                flags[key] = np.stack([c[2][i] for c in chains])[best, frames]
            for i, key in enumerate((dip, pip, mcp)):
                signs = np.array([c[0][i] for c in chains])[best]
                flipped[key] = (signs < 0) & np.isfinite(score).all(axis=0)
        # skeletal inverse kinematics g^-1 (Eq 2.14d), analogous to Eqs 2.10-2.13
        angle(digit, "mcp_flex", x_pip, anchor)
        angle(digit, "pip_flex", x_dip, x_pip)
        angle(digit, "dip_flex", x_tip, x_dip)
        cors.update({mcp: x_mcp, pip: x_pip, dip: x_dip, tip: x_tip})
    return q, cors, flags, spread, sides, flipped


def surface_inverse(model, X, bt_pose=None):
    """Surface inverse kinematics ``Q = f^-1(X)`` (Eq 2.4d; Eqs 2.8-2.13, Appendix A.1-A.2).

    The surface D-H chains of Table 2.3 are the skeletal ones with the frames placed on the
    landmarks: ``a_k`` is the landmark distance ``|L|`` and ``D_k`` the measured offset
    along ``z_k``. Frame {0} is {BT} for the thumb (A.1), {B} at the CMC centre for the
    4th-5th digits (A.2) and the MCP landmark for the 2nd-3rd digits (Eq 2.9). Angles are in
    the sign convention of ``q``. Returns ``Q`` (T, 26), rad.
    """
    ch = model.chains
    T = next(iter(X.values())).shape[0]
    Q = np.zeros((T, ch.model.nq))
    fk = ch.fk(Q)
    ex = np.array([1.0, 0.0, 0.0])
    steps = {
        "thumb": ((("cmc_abd", "cmc_flex"), "MCP1"), (("mcp_abd", "mcp_flex"), "IP1"), (("ip_ps", "ip_flex"), "Tip1")),
        "index": ((("mcp_abd", "mcp_flex"), "PIP2"), (("pip_flex",), "DIP2"), (("dip_flex",), "Tip2")),
        "middle": ((("mcp_abd", "mcp_flex"), "PIP3"), (("pip_flex",), "DIP3"), (("dip_flex",), "Tip3")),
        "ring": ((("cmc_abd", "cmc_flex"), "MCP4"), (("mcp_abd", "mcp_flex"), "PIP4"), (("pip_flex",), "DIP4"), (("dip_flex",), "Tip4")),
        "little": ((("cmc_abd", "cmc_flex"), "MCP5"), (("mcp_abd", "mcp_flex"), "PIP5"), (("pip_flex",), "DIP5"), (("dip_flex",), "Tip5")),
    }
    for digit, chain in steps.items():
        first = ch.id[f"{digit}_{chain[0][0][0]}"]
        FR, Fp = ch.pre(fk, first)
        if digit == "thumb" and bt_pose is not None:
            FR, Fp = _thumb_frame(model, bt_pose, T)
        if digit in ("index", "middle"):
            Fp = X[_ROLES[digit][0]]  # origin at the MCP landmark (Eq 2.9)
        for dofs, target in chain:
            if len(dofs) == 2:
                j = ch.id[f"{digit}_{dofs[0]}"]
                k = ch.id[f"{digit}_{dofs[1]}"]
                e1 = ch.P[k][0] @ ex
                e1 = e1 - (e1 @ ch.axis[j]) * ch.axis[j]
                psi, _ = _fe_plane_angle(FR, Fp, ch.axis[j], e1 / np.linalg.norm(e1), [X[target]])
                Q[:, ch.iq[j]] = psi
                FR = FR @ _rotation(ch.axis[j], psi) @ ch.P[k][0]
                j = k
            else:
                j = ch.id[f"{digit}_{dofs[0]}"]
            Q[:, ch.iq[j]] = _joint_angle(FR, Fp, ch.axis[j], ex, X[target])
            FR = FR @ _rotation(ch.axis[j], Q[:, ch.iq[j]])
            Fp = X[target]
            if j in ch.child:
                FR = FR @ ch.P[ch.child[j]][0]
    return Q


def bt_from_cluster(X_bh, names, marker_set, frames=None):
    """``BH_T_BT`` from the BT cluster (Algorithm 2.1 lines 9-12), averaged over ``frames``.

    The thesis identifies ``BH_R_BT`` once, in the reference posture (Task S1), and keeps it.
    Here the per-frame rotations (Gram-Schmidt, as for {BH}) are averaged and projected back
    on SO(3); the origin follows from BT0 and its position in {BT}.

    Returns
    -------
    (R, p) : numpy.ndarray (3, 3), (3,)
    """
    idx = {n: i for i, n in enumerate(names)}
    known = {m.name: m for m in marker_set}
    if not {"BT0", "BTx", "BTy"} <= set(idx):
        return None
    sel = slice(None) if frames is None else frames
    X0, Xx, Xy = (X_bh[sel, idx[n]] for n in ("BT0", "BTx", "BTy"))
    ok = np.isfinite(X0).all(axis=1) & np.isfinite(Xx).all(axis=1) & np.isfinite(Xy).all(axis=1)
    if not ok.any():
        raise ValueError("the BT cluster (BT0, BTx, BTy) is not visible in any reference frame; {BT} cannot be identified (Algorithm 2.1)")
    B = base_pose_from_cluster(X0[ok], Xx[ok], Xy[ok], np.zeros(3))
    U, _, Vt = np.linalg.svd(B[:, :3, :3].mean(axis=0))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return R, X0[ok].mean(axis=0) - R @ known["BT0"].position


def thesis_inverse(hand, X_bh, names, thickness=None, bt_reference=None, d_fit_degree=2, marker_set=None):
    """The thesis' surface-to-skeleton mapping (Algorithm 2.2 and the forward path of Fig 2.6).

    Geometry and choices
        * Every 2-DoF joint (finger MCP, CMC4/5, thumb CMC, MCP and IP) is an Ab/Ad axis
          followed by a perpendicular F/E axis. The F/E plane is the plane through the Ab/Ad
          axis containing the distal landmarks (Eq 2.10a; least squares over the PIP, DIP and
          Tip landmarks of a finger).
        * Fingers 2-5, distal to proximal as in §2.2.1 C: ``x_DIP`` from the triangle
          X_DIP-x_DIP-X_Tip (Eqs 2.17-2.21), ``x_PIP`` from X_PIP-x_PIP-x_DIP (Eqs 2.22-2.25),
          ``x_MCP`` from X_MCP-x_MCP-x_PIP (Eq 2.26), each solved by the law of cosines in
          the plane. As printed, Eqs 2.20 and 2.24 write the surface lengths ``L`` where the
          triangle needs the skeletal ones ``l``; we use the triangles' sides. The unit vector
          ``e_h`` is built as a rotation in the plane, which equals the 2x2 solve of
          Eq 2.19/2.23 where that matrix is invertible and stays defined where it is not
          (collinear surface segments, ``Q_k = 0``).
        * Each law-of-cosines step has two solutions (the sign of the arccos). The thesis'
          sums (alpha' + alpha'') pick the one that holds below 90° PIP/MCP flexion; past it
          the other one holds. Both are evaluated and, per frame, the chain is kept whose
          marker offsets stand most nearly perpendicular to their proximal bones (markers
          over the bone heads, Fig 2.4); frames on the other solution are reported.
        * The MCP centre of Eq 2.26 is reported; the F/E angles use the known MCP centre (the
          metacarpal head, fixed in {BH} for digits 2-3, from the CMC step for 4-5), because
          Eq 2.26 is ill-conditioned toward 90° MCP flexion.
        * CMC4/5 and the thumb, proximal to distal: the centre of the base joint is known
          (the CMC centre in {BH}; {BT} from the BT cluster, Algorithm 2.1), and each thumb
          F/E plane is known only once the proximal joints are solved (the thesis solves the
          thumb CoRs in its own frames T1, T3, T5 for the same reason).
        * ``g^-1`` then solves the skeletal D-H chain (Table 2.4) from the centres,
          analogous to Eqs 2.10-2.13 (written with ``atan2`` and no division by
          ``cos Q_1``).
        * The forward path (Eq 2.27) evaluates the D-H chain with ``d_k(q_k)``, a polynomial
          of degree ``d_fit_degree`` fitted to the measured out-of-plane offsets of the DIP
          and tip landmarks (the d_3, d_4 / d_5, d_6 of Table 2.4).

    Parameters
    ----------
    X_bh : numpy.ndarray, shape (T, n, 3)
        Markers in {BH}, m (NaN where missing).
    names : list of str
    thickness : dict of str -> float, optional
        ``|h_i|`` per marker, m (default: the model's marker set).
    bt_reference : slice or array of int, optional
        Frames of the reference posture used to identify {BT} (default: all frames).
    d_fit_degree : int or None
        Degree of the ``d_k(q_k)`` polynomials (None: no fit).
    marker_set : list of Marker, optional
        Marker placement (default ``hand.marker_set``): the default ``|h_i|`` and the BT
        cluster's position in {BT}.

    Returns
    -------
    dict with ``q`` (T, nq) rad (NaN for the angles that need a missing marker),
    ``surface_q`` (T, nq) rad, ``centres`` {name: (T, 3)} m, ``dh_offsets``
    {joint: polynomial coefficients, m}, ``dz`` {joint id: (T,)} m, ``singular``
    {description: frame indices}.
    """
    marker_set = hand.marker_set if marker_set is None else marker_set
    model = thesis_model(hand, thickness, marker_set)
    idx = {n: i for i, n in enumerate(names)}
    needed = [r for roles in _ROLES.values() for r in roles]
    absent = [r for r in needed if r not in idx]
    if absent:
        raise ValueError(f"method='thesis' needs the Fig 2.7 markers; missing {absent} (map custom labels with marker_map=...)")
    X = {r: X_bh[:, idx[r]] for r in needed}
    bt = bt_from_cluster(X_bh, names, marker_set, bt_reference)
    if bt is not None:
        j0 = model.chains.id["thumb_cmc_abd"]
        MR, Mp = model.chains.P[j0]
        _, BR, Bp = model.chains.frames["thumb_base"]
        model.bt_in_parent = (BR.T @ MR, BR.T @ (Mp - Bp))
    q, cors, flags, spread, _, flipped = _thesis_solve(model, X, bt)
    Q = surface_inverse(model, X, bt)
    singular = {}
    for key, bad in flags.items():
        if bad.any():
            singular[f"law of cosines does not close at {key} (clipped)"] = np.nonzero(bad)[0]
    for key, f in flipped.items():
        if f.any():
            singular[f"other law-of-cosines solution at {key} (its marker offset is past parallel to the next bone)"] = np.nonzero(f)[0]
    for key, s in spread.items():
        low = np.nonzero(s < 1e-8)[0]
        if low.size:
            singular[f"F/E plane of {key} undefined (landmarks on the Ab/Ad axis)"] = low
    names_q = hand.joint_names
    for digit in ("index", "middle", "ring", "little"):
        for eqn, dof in (("Eq 2.19", "dip_flex"), ("Eq 2.23", "pip_flex")):
            low = np.nonzero(np.abs(np.sin(Q[:, names_q.index(f"{digit}_{dof}")])) < 1e-3)[0]
            if low.size:
                singular[f"{eqn} matrix singular at {digit}_{dof} (collinear surface segments; e_h by in-plane rotation)"] = low
    # forward path: d_k(q_k) of Table 2.4 fitted to the out-of-plane landmark offsets (Fig 2.6)
    ch = model.chains
    fk = ch.fk(np.nan_to_num(q))
    dz, coeffs = {}, {}
    if d_fit_degree is not None:
        for digit in ("index", "middle", "ring", "little"):
            _, _, dip, tip = _ROLES[digit]
            below = 0.0
            for dof, marker in (("pip_flex", dip), ("dip_flex", tip)):
                j = ch.id[f"{digit}_{dof}"]
                R, p = fk
                z = np.sum((X[marker] - p[j]) * R[j][:, :, 2], axis=1) - below
                qj = q[:, ch.iq[j]]
                ok = np.isfinite(z) & np.isfinite(qj)
                if ok.sum() > d_fit_degree + 1:
                    span = np.ptp(qj[ok])  # a joint that hardly moves gets a constant offset
                    c = np.polyfit(qj[ok], z[ok], d_fit_degree if span > 0.05 else 0)
                    coeffs[f"{digit}_{dof}"] = c
                    dz[j] = np.polyval(c, np.nan_to_num(qj))
                    below = below + dz[j]
    return {"q": q, "surface_q": Q, "centres": cors, "dh_offsets": coeffs, "dz": dz, "singular": singular, "model": model}


def _gaps(mask_missing):
    """Contiguous runs of True in a (T,) mask as [(start, stop), ...]."""
    runs, start = [], None
    for k, m in enumerate(mask_missing):
        if m and start is None:
            start = k
        elif not m and start is not None:
            runs.append((start, k))
            start = None
    if start is not None:
        runs.append((start, len(mask_missing)))
    return runs


def markers_to_angles(hand, markers, method="optimal", marker_set=None, mode="trajectory", smoothness=1e-10, weights=None, marker_map=None, thickness=None, bt_reference=None, d_fit_degree=2, estimate_base=True, locked=()):
    """Joint angles from marker trajectories.

    Parameters
    ----------
    hand : Hand
    markers : MarkerData
        World positions, m; must contain the BH cluster (BH0, BHx, BHy) in every frame.
    method : {"optimal", "thesis"}
        ``"thesis"``: the surface-to-skeleton mapping of Algorithm 2.2 (closed form, see
        :func:`thesis_inverse`); the angles that need a missing marker are NaN in those
        frames, and ``gaps`` says where. ``"optimal"``: marker least squares, warm-started
        from the thesis method where it is available.
    mode : {"trajectory", "frame"}
        Optimal method only.
    smoothness : float
        Trajectory mode weight of the joint-velocity penalty (bridges occlusions).
    marker_map : dict of str -> str, optional
        Renames the file's labels to the Fig 2.7 names, e.g. ``{"R_MCP2": "MCP2"}``.
    thickness : dict of str -> float, optional
        Thesis method: ``|h_i|`` per marker, m (default: the model's marker distances).
    bt_reference : slice, optional
        Thesis method: frames of the reference posture for {BT} (default: all frames).
    d_fit_degree : int or None
        Thesis method: degree of the ``d_k(q_k)`` polynomials (None: no fit).
    estimate_base : bool
        Optimal method: refine {BH} of every frame with all base-fixed markers (default) or
        keep the BH-cluster frame of Algorithm 2.1.
    locked : sequence of str
        Optimal method: joints held at zero (reduced models).

    Returns
    -------
    KinematicsResult
    """
    if method not in ("optimal", "thesis"):
        raise ValueError(f"method must be 'thesis' or 'optimal', got {method!r}")
    base_joint = [f.parentJoint for f in hand.pinocchio_model.frames if f.name == "hand_base"]
    if base_joint != [0]:
        raise ValueError("markers_to_angles works on hand models whose base link is {BH} ('hand_base'), such as Hand.default(); "
                         "the upper-limb model would also need the arm's markers")  # fmt: skip
    names = list(markers.names)
    if marker_map:
        stray = [k for k in marker_map if k not in names]
        if stray:
            raise ValueError(f"marker_map renames {stray[:6]}, which are not in the marker data")
        names = [marker_map.get(n, n) for n in names]
        if len(set(names)) != len(names):
            raise ValueError("marker_map maps two labels to the same marker")
    marker_set = hand.marker_set if marker_set is None else marker_set
    known = {m.name: m for m in marker_set}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown marker name(s) {unknown[:6]}; the marker set has {sorted(known)[:8]} ... (rename with marker_map=...)")
    X = np.asarray(markers.positions, float)
    if X.ndim != 3 or X.shape[1] != len(names) or X.shape[2] != 3:
        raise ValueError(f"marker positions must have shape (T, {len(names)}, 3), got {X.shape}")
    if np.isinf(X).any():
        raise ValueError("marker positions contain inf")
    for name in ("BH0", "BHx", "BHy"):
        if name not in names:
            raise ValueError(f"marker {name} of the hand-base cluster is missing (needed for {{BH}}, Algorithm 2.1)")
        bad = np.nonzero(np.isnan(X[:, names.index(name)]).any(axis=1))[0]
        if bad.size:
            raise ValueError(f"marker {name} is missing (NaN) in frame(s) {bad[:10].tolist()}; {{BH}} cannot be established there")
    missing_frames = np.nonzero(np.isnan(X).all(axis=(1, 2)))[0]
    if missing_frames.size:
        raise ValueError(f"frame(s) {missing_frames[:10].tolist()} have no marker at all")
    tic = time.perf_counter()
    used = [known[n] for n in names]
    idx = {n: i for i, n in enumerate(names)}
    base = base_pose_from_cluster(X[:, idx["BH0"]], X[:, idx["BHx"]], X[:, idx["BHy"]], known["BH0"].position if known["BH0"].body == "hand_base" else np.zeros(3))
    Rinv = base[:, :3, :3].transpose(0, 2, 1)
    X_bh = np.einsum("tij,tnj->tni", Rinv, X - base[:, None, :3, 3])
    mask = ~np.isnan(X_bh).any(axis=2)
    t = np.arange(X.shape[0]) / markers.rate
    thesis = None
    if method == "thesis" or {"BT0", "BTx", "BTy"} <= set(known):
        try:
            thesis = thesis_inverse(hand, X_bh, names, thickness=thickness, bt_reference=bt_reference, d_fit_degree=d_fit_degree, marker_set=marker_set)
        except ValueError:
            if method == "thesis":
                raise
    timing = {"thesis": time.perf_counter() - tic} if thesis is not None else {}
    gaps = {n: _gaps(~mask[:, i]) for i, n in enumerate(names) if (~mask[:, i]).any()}
    extras = {"gaps": gaps}
    if method == "thesis":
        q = thesis["q"]
        ch = thesis["model"].chains
        fk = ch.fk(q, thesis["dz"])  # NaN angles make exactly the markers below them NaN
        X_hat = np.stack([ch.point(fk, m.body, m.position) for m in used], axis=1)
        lost = np.isnan(q).any(axis=1)
        status = []
        for k in range(len(t)):
            if lost[k]:
                status.append("gap: " + ",".join(n for i, n in enumerate(names) if not mask[k, i]))
            else:
                status.append("ok")
        lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
        with np.errstate(invalid="ignore"):
            outside = (q < lo - 1e-3) | (q > hi + 1e-3)  # rad: C3D files keep single precision
        rom = {n: np.nonzero(outside[:, j])[0] for j, n in enumerate(hand.joint_names) if outside[:, j].any()}
        extras = dict(centres_of_rotation=thesis["centres"], surface_q=thesis["surface_q"], gaps=gaps, singular=thesis["singular"], dh_offsets=thesis["dh_offsets"], out_of_range=rom)
    else:
        q0 = None
        if thesis is not None:
            q0 = thesis["q"].copy()
            q0[:, [hand.joint_names.index(j) for j in locked]] = 0.0
            for jq in range(q0.shape[1]):  # bridge the thesis method's gaps for the warm start
                col, ok = q0[:, jq], np.isfinite(q0[:, jq])
                q0[:, jq] = np.interp(t, t[ok], col[ok]) if ok.any() else 0.0
        tic2 = time.perf_counter()
        q, status, B = solve_optimal(hand, used, X_bh, mask, t, weights=weights, smoothness=smoothness if mode == "trajectory" else 0.0, mode=mode, q0=q0, estimate_base=estimate_base, locked=locked)
        timing["optimal"] = time.perf_counter() - tic2
        X_hat = np.asarray(hand.marker_positions_fun(used).map(len(t))(q.T).full()).reshape(3, len(t), len(used)).transpose(1, 2, 0)
        # measured markers in the estimated {BH}
        X_bh = np.einsum("tji,tnj->tni", B[:, :3, :3], X_bh - B[:, None, :3, 3])
        base = base @ B
    error = np.linalg.norm(X_hat - X_bh, axis=2)
    error[~mask] = np.nan
    timing["solve"] = time.perf_counter() - tic
    return KinematicsResult(t, q, names, error, X_hat, base, status, timing, method, **extras)


def synthesize_markers(hand, q, rate=100.0, noise=0.0, seed=0, base_pose=None, marker_set=None, occlusions=None, thickness=None, skin_offset=0.0):
    """Marker trajectories generated from the model (the ground truth for tests and the demo).

    Parameters
    ----------
    q : array_like, shape (T, nq)
        rad.
    rate : float
        Hz.
    noise : float
        Standard deviation of isotropic Gaussian marker noise, m (seeded).
    base_pose : numpy.ndarray, shape (T, 4, 4) or (4, 4), optional
        ``W_T_BH``; default the identity.
    occlusions : dict of str -> (start, stop), optional
        Marker names and frame ranges where the marker is missing (NaN).
    thickness, skin_offset : optional
        Marker placement of :func:`default_marker_set` (instead of ``marker_set``).

    Returns
    -------
    MarkerData
    """
    q = np.atleast_2d(hand._vector(q, "q"))
    if thickness is not None or skin_offset:
        if marker_set is not None:
            raise ValueError("give either marker_set or thickness/skin_offset")
        marker_set = default_marker_set(hand, thickness, skin_offset)
    marker_set = hand.marker_set if marker_set is None else marker_set
    T = q.shape[0]
    X = np.asarray(hand.marker_positions_fun(marker_set).map(T)(q.T).full()).reshape(3, T, len(marker_set)).transpose(1, 2, 0)
    if base_pose is not None:
        B = np.broadcast_to(np.asarray(base_pose, float), (T, 4, 4))
        X = np.einsum("tij,tnj->tni", B[:, :3, :3], X) + B[:, None, :3, 3]
    if noise:
        X = X + np.random.default_rng(seed).normal(0.0, noise, X.shape)
    names = [m.name for m in marker_set]
    for name, (start, stop) in (occlusions or {}).items():
        X[start:stop, names.index(name)] = np.nan
    return MarkerData(names, X, float(rate))


#: Reduced models of §2.3.1 B-C: joints held at zero.
PALM_MODELS = {
    "palm arc (2-DoF CMC4, CMC5)": (),
    "rigid palm (static CMC4, CMC5)": ("ring_cmc_abd", "ring_cmc_flex", "little_cmc_abd", "little_cmc_flex"),
}
THUMB_MODELS = {
    "4-DoF thumb (no MCP Ab/Ad, no IP P/S)": ("thumb_mcp_abd", "thumb_ip_ps"),
    "5-DoF thumb (no IP P/S)": ("thumb_ip_ps",),
    "6-DoF thumb": (),
}


def compare_models(hand, markers, models, mode="frame"):
    """Fit reduced kinematic models to the same markers and report ``E_i`` (Figs 2.11-2.13).

    Each model holds some joints at zero and is fitted by the optimal method (the best any
    estimator can do with that model), so the errors measure the model, not the estimator.

    Parameters
    ----------
    markers : MarkerData
    models : dict of str -> sequence of str
        Model name -> joints held at zero, e.g. :data:`PALM_MODELS`, :data:`THUMB_MODELS`.

    Returns
    -------
    dict of str -> dict
        Per model: ``max_error`` {marker: max_t E_i, m}, ``rms_error`` {marker: m} and the
        :class:`KinematicsResult`.
    """
    out = {}
    for name, locked in models.items():
        unknown = [j for j in locked if j not in hand.joint_names]
        if unknown:
            raise ValueError(f"model {name!r} locks unknown joint(s) {unknown}")
        res = markers_to_angles(hand, markers, method="optimal", mode=mode, locked=tuple(locked))
        E = res.marker_error
        out[name] = {
            "max_error": {n: float(np.nanmax(E[:, i])) for i, n in enumerate(res.marker_names)},
            "rms_error": {n: float(np.sqrt(np.nanmean(E[:, i] ** 2))) for i, n in enumerate(res.marker_names)},
            "result": res,
        }
    return out


def comparison_table(comparison, markers):
    """Markdown table of max ``E_i`` [mm] per model for the named markers."""
    lines = ["| model | " + " | ".join(markers) + " |", "|---|" + "---:|" * len(markers)]
    for name, c in comparison.items():
        lines.append(f"| {name} | " + " | ".join(f"{1e3 * c['max_error'][m]:.2f}" for m in markers) + " |")
    return "\n".join(lines)
