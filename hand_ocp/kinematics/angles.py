"""Model 1 entry point: joint angles from marker trajectories, by either method.

Both estimators share one marker set (Fig 2.7), one {BH} per frame from the BH cluster
(Algorithm 2.1) and one error measure ``E_i = |X_i - X_hat_i|`` (Eq 2.28):

``method="thesis"``, the surface-to-skeleton mapping of the thesis (Algorithm 2.2)
    :mod:`hand_ocp.kinematics.thesis`: closed form, vectorised over frames.
``method="optimal"``
    :mod:`hand_ocp.kinematics.optimal`: weighted marker least squares with joint limits, per
    frame or over the whole trajectory with a smoothness term, warm-started from the thesis
    method.

A model whose marker set has no BH cluster (an OpenSim model's ``MarkerSet``,
:meth:`hand_ocp.Hand.from_osim`) is solved in its own ground frame, which is then the
laboratory frame, as OpenSim's inverse kinematics does: optimal method only, no {BH}.
"""

from __future__ import annotations

import time

import numpy as np

from hand_ocp.kinematics.markers import CONVERGED, KinematicsResult, base_pose_from_cluster
from hand_ocp.kinematics.optimal import solve_optimal
from hand_ocp.kinematics.thesis import thesis_inverse

BH_CLUSTER = ("BH0", "BHx", "BHy")
BT_CLUSTER = ("BT0", "BTx", "BTy")
#: rad: the thesis method's estimates outside the range of motion by more than this are
#: reported (C3D files keep single precision).
RANGE_TOLERANCE = 1e-3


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


def markers_to_angles(hand, markers, method="optimal", marker_set=None, mode="trajectory", smoothness=1e-10, weights=None, marker_map=None, thickness=None, bt_reference=None, d_fit_degree=2, estimate_base=None, locked=(), max_iter=300, progress=None):
    """Joint angles from marker trajectories.

    Parameters
    ----------
    hand : Hand
    markers : MarkerData
        World positions, m; must contain the BH cluster (BH0, BHx, BHy) in every frame, unless
        the marker set has none (a model in its ground frame, such as an OpenSim model's).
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
    estimate_base : bool, optional
        Optimal method: refine {BH} of every frame with all base-fixed markers (the default on
        a hand) or keep the BH-cluster frame of Algorithm 2.1. A model in its ground frame has
        no {BH} to refine (default False; True is refused).
    locked : sequence of str
        Optimal method: joints held at zero (reduced models).
    max_iter : int
        Optimal method: IPOPT iterations per problem; a frame that needs more is NaN.
    progress : callable, optional
        Optimal method: ``progress(k, T)`` after each frame (frame mode), ``progress(i, None)``
        after each IPOPT iteration (trajectory mode).

    Returns
    -------
    KinematicsResult
    """
    if method not in ("optimal", "thesis"):
        raise ValueError(f"method must be 'thesis' or 'optimal', got {method!r}")
    if mode not in ("trajectory", "frame"):
        raise ValueError(f"mode must be 'trajectory' or 'frame', got {mode!r}")
    marker_set = hand.marker_set if marker_set is None else marker_set
    ground = not set(BH_CLUSTER) <= {m.name for m in marker_set}
    if ground and method == "thesis":
        raise ValueError("the thesis method (Algorithm 2.2) needs a hand's Fig 2.7 markers; this model's markers have no BH cluster: use method='optimal'")
    if ground and estimate_base:
        raise ValueError("estimate_base=True refines {BH} from the BH cluster; this model's markers have none (it is solved in its ground frame)")
    estimate_base = not ground if estimate_base is None else estimate_base
    names, X, known = _checked_markers(hand, markers, marker_map, marker_set, ground)
    tic = time.perf_counter()
    used = [known[n] for n in names]
    idx = {n: i for i, n in enumerate(names)}
    if ground:  # the model's ground is the laboratory frame
        base, X_bh = np.tile(np.eye(4), (X.shape[0], 1, 1)), X
    else:
        bh0 = known["BH0"].position if known["BH0"].body == "hand_base" else np.zeros(3)
        base = base_pose_from_cluster(X[:, idx["BH0"]], X[:, idx["BHx"]], X[:, idx["BHy"]], bh0)
        X_bh = np.einsum("tij,tnj->tni", base[:, :3, :3].transpose(0, 2, 1), X - base[:, None, :3, 3])
    mask = ~np.isnan(X_bh).any(axis=2)
    never = [n for i, n in enumerate(names) if not mask[:, i].any()]
    if never and method == "optimal":
        raise ValueError(f"marker(s) {never[:8]} are missing in every frame: the optimal method would invent the angles of their bones; "
                         "remove them from the file, or use method='thesis', which leaves the angles that need them NaN")  # fmt: skip
    t = markers.t
    thesis = None
    if not ground and (method == "thesis" or set(BT_CLUSTER) <= set(known)):
        try:
            thesis = thesis_inverse(hand, X_bh, names, thickness=thickness, bt_reference=bt_reference, d_fit_degree=d_fit_degree, marker_set=marker_set)
        except ValueError:
            if method == "thesis":
                raise
    timing = {"thesis": time.perf_counter() - tic} if thesis is not None else {}
    gaps = {n: _gaps(~mask[:, i]) for i, n in enumerate(names) if (~mask[:, i]).any()}
    if method == "thesis":
        q, X_hat, status, extras = _thesis_result(hand, thesis, used, names, mask)
        extras["gaps"] = gaps
    else:
        q0 = None if thesis is None else _warm_start(thesis.q, t, [hand.joint_names.index(j) for j in locked])
        tic2 = time.perf_counter()
        q, status, B = solve_optimal(hand, used, X_bh, mask, t, weights=weights, smoothness=smoothness if mode == "trajectory" else 0.0, mode=mode, q0=q0, estimate_base=estimate_base, locked=locked, max_iter=max_iter, progress=progress)
        timing["optimal"] = time.perf_counter() - tic2
        q[~np.isin(status, list(CONVERGED))] = np.nan  # a failed frame has no angles, never plausible ones
        X_hat = hand.marker_positions(np.nan_to_num(q), used)
        X_hat[np.isnan(q).any(axis=1)] = np.nan
        # measured markers in the estimated {BH}
        X_bh = np.einsum("tji,tnj->tni", B[:, :3, :3], X_bh - B[:, None, :3, 3])
        base = base @ B
        extras = {"gaps": gaps}
    error = np.linalg.norm(X_hat - X_bh, axis=2)
    error[~mask] = np.nan
    timing["solve"] = time.perf_counter() - tic
    return KinematicsResult(t, q, names, error, X_hat, base, status, timing, method, **extras)


def _checked_markers(hand, markers, marker_map, marker_set, ground=False):
    """``(names, positions (T, n, 3), {name: Marker})`` after every check of the input."""
    base_joint = [f.parentJoint for f in hand.pinocchio_model.frames if f.name == "hand_base"]
    if not ground and base_joint != [0]:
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
    known = {m.name: m for m in marker_set}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown marker name(s) {unknown[:6]}; the marker set has {sorted(known)[:8]} ... (rename with marker_map=...)")
    X = np.asarray(markers.positions, float)
    if X.ndim != 3 or X.shape[1] != len(names) or X.shape[2] != 3:
        raise ValueError(f"marker positions must have shape (T, {len(names)}, 3), got {X.shape}")
    if np.isinf(X).any():
        raise ValueError("marker positions contain inf")
    for name in () if ground else BH_CLUSTER:
        if name not in names:
            raise ValueError(f"marker {name} of the hand-base cluster is missing (needed for {{BH}}, Algorithm 2.1)")
        bad = np.nonzero(np.isnan(X[:, names.index(name)]).any(axis=1))[0]
        if bad.size:
            raise ValueError(f"marker {name} is missing (NaN) in frame(s) {bad[:10].tolist()}; {{BH}} cannot be established there")
    missing_frames = np.nonzero(np.isnan(X).all(axis=(1, 2)))[0]
    if missing_frames.size:
        raise ValueError(f"frame(s) {missing_frames[:10].tolist()} have no marker at all")
    return names, X, known


def _thesis_result(hand, thesis, used, names, mask):
    """``(q, X_hat, status, extras)`` of the thesis method."""
    q = thesis.q
    ch = thesis.model.chains
    fk = ch.fk(q, thesis.dz)  # NaN angles make exactly the markers below them NaN
    X_hat = np.stack([ch.point(fk, m.body, m.position) for m in used], axis=1)
    lost = np.isnan(q).any(axis=1)
    status = ["gap: " + ",".join(n for i, n in enumerate(names) if not mask[k, i]) if lost[k] else "ok" for k in range(q.shape[0])]
    lo, hi = hand.limits
    with np.errstate(invalid="ignore"):
        outside = (q < lo - RANGE_TOLERANCE) | (q > hi + RANGE_TOLERANCE)
    rom = {n: np.nonzero(outside[:, j])[0] for j, n in enumerate(hand.joint_names) if outside[:, j].any()}
    extras = dict(centres_of_rotation=thesis.centres, surface_q=thesis.surface_q, singular=thesis.singular, dh_offsets=thesis.dh_offsets, out_of_range=rom)
    return q, X_hat, status, extras


def _warm_start(q_thesis, t, locked_columns):
    """The thesis method's angles with its gaps bridged linearly and locked joints at 0."""
    q0 = q_thesis.copy()
    q0[:, locked_columns] = 0.0
    for jq in range(q0.shape[1]):
        col, ok = q0[:, jq], np.isfinite(q0[:, jq])
        q0[:, jq] = np.interp(t, t[ok], col[ok]) if ok.any() else 0.0
    return q0
