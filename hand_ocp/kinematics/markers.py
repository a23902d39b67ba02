"""Model 1 data: the Fig 2.7 marker set, marker trajectories, results, synthetic markers.

Marker placement (Fig 2.7; ``h_i`` of Eq 2.16)
    Each joint marker sits on the skin over the head of the joint's proximal bone: the joint
    centre plus the bone's Table 2.5 radius toward the dorsal side (the cylinder surface of
    Eq 2.30), fixed in the proximal bone. ``Tip<n>`` sits dorsally at the end of the distal
    phalanx (the nail). ``CMC1`` is on the base of the first metacarpal. The BH cluster
    (BH0, BHx, BHy) is an L-frame 30 mm long, 20 mm dorsal of the third metacarpal's
    mid-shaft and parallel to {BH}; the BT cluster (BT0, BTx, BTy) sits 15 mm dorsal of {BT}.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from hand_ocp import checks
from hand_ocp.frozen import readonly
from hand_ocp.names import DIGIT_NUMBER, FINGERS, IPOPT_SUCCESS

CLUSTER_SIZE = 0.030  # m
BH_CLUSTER_HEIGHT = 0.020  # m
BT_CLUSTER_HEIGHT = 0.015  # m


#: Per-frame statuses that count as solved (see :attr:`KinematicsResult.converged`).
CONVERGED = frozenset({"ok", "Search_Direction_Becomes_Too_Small"} | IPOPT_SUCCESS)


@dataclass(frozen=True)
class Marker:
    """A marker fixed in a link: ``position`` in the link frame, m."""

    name: str
    body: str
    position: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "position", readonly(self.position))

    def key(self):
        """Hashable identity (name, body, position), e.g. for caching Functions of marker sets."""
        return (self.name, self.body, tuple(self.position.tolist()))


@dataclass
class MarkerData:
    """Marker trajectories.

    Attributes
    ----------
    names : list of str
    positions : numpy.ndarray, shape (T, n_markers, 3)
        m, in the world (laboratory) frame; NaN where a marker is missing.
    rate : float
        Hz, positive.
    start : float
        Time of the first frame, s.
    """

    names: list
    positions: np.ndarray
    rate: float
    start: float = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f"the marker sampling rate must be a positive number of Hz, got {self.rate!r}")
        if not np.isfinite(self.start):
            raise ValueError(f"the start time must be finite, got {self.start!r}")
        duplicates = sorted({n for n in self.names if list(self.names).count(n) > 1})
        if duplicates:
            raise ValueError(f"duplicate marker label(s) {duplicates[:5]}")

    @property
    def t(self):
        """Frame times, s: ``start + k / rate``."""
        return self.start + np.arange(self.positions.shape[0]) / self.rate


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
        ``W_T_BH``: from the BH cluster (Algorithm 2.1), refined by the optimal method when ``estimate_base``; the identity for a model in its ground frame (no BH cluster).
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
        return np.array([s in CONVERGED for s in self.status])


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
    model = hand.pinocchio_model
    data = model.createData()
    q0 = np.zeros(model.nq)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)
    T = {f.name: data.oMf[i] for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY}
    if hand.geometry is None:
        raise ValueError("the default marker set needs a generated hand (Hand.default, from_hand_length, upper_limb)")
    seg = hand.geometry.segments
    dorsal_bh = np.array([0.0, 0.0, 1.0])
    markers = []

    def fixed(name, body, p_bh):
        oMf = T[body]
        markers.append(Marker(name, body, oMf.rotation.T @ (np.asarray(p_bh) - oMf.translation)))

    for digit in FINGERS:
        n = DIGIT_NUMBER[digit]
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
    q = np.atleast_2d(checks.states(q, hand.joint_names, "q"))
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
