"""Model 1, skeletal kinematics: markers -> joint angles (thesis §2.2.1 B-D).

Implemented: the marker set of Fig 2.7 on the URDF hand, a synthetic marker generator, the
hand base frame from the BH cluster every frame (Algorithm 2.1), and *optimal* marker inverse
kinematics -- weighted marker least squares with joint limits, per frame or over the whole
trajectory with a smoothness term, missing markers simply absent -- solved with IPOPT on
exact derivatives of Pinocchio's forward kinematics. Not implemented yet: the thesis' own
surface-to-skeleton method (Eqs 2.4-2.28, Algorithm 2.2, Appendix A).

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
        Model marker positions ``X_hat_i`` in {BH}, m (also where the measurement was missing).
    base_pose : numpy.ndarray, shape (T, 4, 4)
        ``W_T_BH`` from the BH cluster (Algorithm 2.1).
    status : list of str
    timing : dict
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


def default_marker_set(hand):
    """The Fig 2.7 marker set on a generated hand (right or left), list of :class:`Marker`."""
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
            fixed(f"{label}{n}", body, T[frame].translation + seg[(digit, s)].radius * dorsal_bh)
    # thumb: dorsal is the extension side, -z of {BT} (flexion moves the thumb toward +z)
    R_bt = T["thumb_base"].rotation
    dorsal_thumb = -R_bt[:, 2]
    for label, (body, frame, s) in {
        "MCP": ("thumb_metacarpal", "thumb_mcp_abd_link", "MC"),
        "IP": ("thumb_proximal", "thumb_ip_ps_link", "PP"),
        "Tip": ("thumb_distal", "thumb_tip", "DP"),
    }.items():
        fixed(f"{label}1", body, T[frame].translation + seg[("thumb", s)].radius * dorsal_thumb)
    base = T["thumb_base"].translation + 0.15 * seg[("thumb", "MC")].length * R_bt[:, 0]
    fixed("CMC1", "thumb_metacarpal", base + seg[("thumb", "MC")].radius * dorsal_thumb)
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


def solve_optimal(hand, markers, X_bh, mask, t, weights=None, smoothness=1e-10, mode="trajectory", q0=None, tol=1e-10, max_iter=300):
    """Marker least squares: min sum_k sum_i w_i m_ki |X_hat_i(q_k) - X_ki|^2 + lambda sum_k |q_{k+1} - q_k|^2 / h_k.

    Parameters
    ----------
    X_bh : numpy.ndarray, shape (T, n, 3)
        Measured markers in {BH}, m (NaN allowed where ``mask`` is 0).
    mask : numpy.ndarray of bool, shape (T, n)
    smoothness : float
        ``lambda``, m² s / rad² (trajectory mode).
    mode : {"trajectory", "frame"}

    Returns
    -------
    q : numpy.ndarray, shape (T, nq)
    status : list of str
    """
    T, n = mask.shape
    nq = hand.nq
    w = np.ones(n) if weights is None else np.asarray(weights, float)
    qs = ca.SX.sym("q", nq)
    X_hat = hand.marker_positions_fun(markers)(qs)
    Xm, Wm = ca.SX.sym("X", 3, n), ca.SX.sym("W", 1, n)  # measured markers and their weights x mask
    residual = 1e3 * (X_hat - Xm)  # mm: keeps IPOPT's tolerances meaningful
    frame_cost = ca.Function("marker_cost", [qs, Xm, Wm], [ca.sum2(Wm * ca.sum1(residual**2))])
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    X = np.nan_to_num(X_bh.transpose(0, 2, 1))  # (T, 3, n)
    Wv = (mask * w[None, :]).astype(float)
    opts = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": tol, "max_iter": max_iter}}
    q_init = np.zeros((T, nq)) if q0 is None else np.asarray(q0, float)
    q_init = np.clip(q_init, lo, hi)
    if mode == "frame":
        P = ca.SX.sym("P", 3 * n + n)
        nlp = {"x": qs, "p": P, "f": frame_cost(qs, ca.reshape(P[: 3 * n], 3, n), P[3 * n :].T)}
        solver = ca.nlpsol("marker_ik", "ipopt", nlp, opts)
        Q, status, x0 = np.zeros((T, nq)), [], q_init[0]
        for k in range(T):
            sol = solver(x0=x0, p=np.concatenate([X[k].ravel(order="F"), Wv[k]]), lbx=lo, ubx=hi)
            status.append(solver.stats()["return_status"])
            Q[k] = np.asarray(sol["x"]).ravel()
            x0 = Q[k]
        return Q, status
    Qm = ca.MX.sym("Q", nq, T)
    Xp, Wp = ca.MX.sym("X", 3, n * T), ca.MX.sym("W", 1, n * T)
    cost = ca.sum2(frame_cost.map(T)(Qm, Xp, Wp))
    if smoothness and T > 1:
        h = ca.DM(np.diff(t)).T
        dq = Qm[:, 1:] - Qm[:, :-1]
        cost = cost + 1e6 * smoothness * ca.sum2(ca.sum1(dq**2) / h)  # same mm scaling
    nlp = {"x": ca.vec(Qm), "p": ca.vertcat(ca.vec(Xp), ca.vec(Wp)), "f": cost}
    solver = ca.nlpsol("marker_ik_trajectory", "ipopt", nlp, opts)
    p = np.concatenate([np.concatenate([X[k] for k in range(T)], axis=1).ravel(order="F"), Wv.ravel()])
    sol = solver(x0=q_init.ravel(), p=p, lbx=np.tile(lo, T), ubx=np.tile(hi, T))
    return np.asarray(sol["x"]).reshape(T, nq), [solver.stats()["return_status"]] * T


def markers_to_angles(hand, markers, method="optimal", marker_set=None, mode="trajectory", smoothness=1e-10, weights=None):
    """Joint angles from marker trajectories.

    Parameters
    ----------
    hand : Hand
    markers : MarkerData
        World positions, m; must contain the BH cluster (BH0, BHx, BHy) in every frame.
    method : {"optimal"}
        Marker least squares (the thesis' own method is not implemented yet).
    mode : {"trajectory", "frame"}
    smoothness : float
        Trajectory mode weight of the joint-velocity penalty (bridges occlusions).

    Returns
    -------
    KinematicsResult
    """
    if method != "optimal":
        raise ValueError(f"method {method!r} is not available; hand_ocp implements method='optimal' (the thesis' surface-skeleton method is not implemented yet)")
    marker_set = hand.marker_set if marker_set is None else marker_set
    known = {m.name: m for m in marker_set}
    unknown = [n for n in markers.names if n not in known]
    if unknown:
        raise ValueError(f"unknown marker name(s) {unknown[:6]}; the marker set has {sorted(known)[:8]} ...")
    X = np.asarray(markers.positions, float)
    if X.ndim != 3 or X.shape[1] != len(markers.names) or X.shape[2] != 3:
        raise ValueError(f"marker positions must have shape (T, {len(markers.names)}, 3), got {X.shape}")
    if np.isinf(X).any():
        raise ValueError("marker positions contain inf")
    for name in ("BH0", "BHx", "BHy"):
        if name not in markers.names:
            raise ValueError(f"marker {name} of the hand-base cluster is missing (needed for {{BH}}, Algorithm 2.1)")
        bad = np.nonzero(np.isnan(X[:, markers.names.index(name)]).any(axis=1))[0]
        if bad.size:
            raise ValueError(f"marker {name} is missing (NaN) in frame(s) {bad[:10].tolist()}; {{BH}} cannot be established there")
    missing_frames = np.nonzero(np.isnan(X).all(axis=(1, 2)))[0]
    if missing_frames.size:
        raise ValueError(f"frame(s) {missing_frames[:10].tolist()} have no marker at all")
    tic = time.perf_counter()
    used = [known[n] for n in markers.names]
    idx = {n: i for i, n in enumerate(markers.names)}
    base = base_pose_from_cluster(X[:, idx["BH0"]], X[:, idx["BHx"]], X[:, idx["BHy"]], known["BH0"].position if known["BH0"].body == "hand_base" else np.zeros(3))
    Rinv = base[:, :3, :3].transpose(0, 2, 1)
    X_bh = np.einsum("tij,tnj->tni", Rinv, X - base[:, None, :3, 3])
    mask = ~np.isnan(X_bh).any(axis=2)
    t = markers.t
    q, status = solve_optimal(hand, used, X_bh, mask, t, weights=weights, smoothness=smoothness if mode == "trajectory" else 0.0, mode=mode)
    X_hat = np.asarray(hand.marker_positions_fun(used).map(len(t))(q.T).full()).reshape(3, len(t), len(used)).transpose(1, 2, 0)
    error = np.linalg.norm(X_hat - X_bh, axis=2)
    error[~mask] = np.nan
    return KinematicsResult(t, q, list(markers.names), error, X_hat, base, status, {"solve": time.perf_counter() - tic}, method)


def synthesize_markers(hand, q, rate=100.0, noise=0.0, seed=0, base_pose=None, marker_set=None, occlusions=None):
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

    Returns
    -------
    MarkerData
    """
    q = np.atleast_2d(hand._vector(q, "q"))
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
