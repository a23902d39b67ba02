"""What the 3-D view draws: bones, musculotendon paths, wrapping cylinders (an imported model's
wrap objects: cylinders, spheres, ellipsoids), markers, per frame.

A *scene* is a JSON-serialisable dict (format ``hand_ocp.view/1``) that the page
(``page.html``) draws; :func:`build` makes one from a hand and a motion. Positions are the
model's own: the paths are :func:`hand_ocp.musculotendon_paths.path_polyline` of every path,
built from the same Algorithm 3.2 terms as ``musculotendon_length``, evaluated on the same
Pinocchio placements, so what is drawn is what is computed (``tests/test_viewer.py`` sums the
drawn segments and compares with ``l_mt``).

Encoding (a 1000-frame motion of the default hand: about 10 MB of JSON, 2 MB for 200 frames)
    Arrays are base64 of little-endian ``int16`` or ``float32`` with their shape. Positions
    are ``int16`` multiples of ``scale`` (m; chosen so the model fits in +-32000 steps, 0.01 mm
    for the default hand); rotations and axes are ``int16`` multiples of 1/32767; ``-32768``
    marks a missing marker. Joint angles are in degrees, lengths and moment arms in mm: the
    page is an I/O boundary.
"""

from __future__ import annotations

import base64

import casadi as ca
import numpy as np
import pinocchio as pin

from hand_ocp import capacity, musculotendon_paths
from hand_ocp.symbolic.cache import cached_function

FORMAT = "hand_ocp.view/1"
#: Arc points drawn per wrapping cylinder (the chord error is below 3 µm on the default hand).
ARC_SAMPLES = 12
MISSING = -32768
#: Colour quantities a scene may carry: key -> (label, unit, fixed range or None).
COLOURS = {
    "activation": ("activation u", "", (0.0, 1.0)),
    "fibre_length": ("l_m / l_m,o", "", (0.5, 1.7)),
    "force": ("F_mt", "N", None),
}


def pack(array, dtype="f4", scale=None):
    """``{"dtype", "shape", "scale", "data"}`` of an array: float32, or int16 multiples of ``scale``.

    NaN becomes :data:`MISSING` in int16 arrays; values beyond the int16 range are an error.
    """
    a = np.asarray(array, float)
    if dtype == "f4":
        raw = a.astype("<f4")
    else:
        steps = a / scale
        finite = np.isfinite(steps)
        if np.any(np.abs(steps[finite]) > 32767):
            raise ValueError(f"values up to {np.abs(a[finite]).max():.4g} do not fit int16 steps of {scale:.3g}")
        raw = np.where(finite, np.rint(np.where(finite, steps, 0.0)), MISSING).astype("<i2")
    return {"dtype": dtype, "shape": list(a.shape), "scale": scale, "data": base64.b64encode(raw.tobytes()).decode("ascii")}


def unpack(packed):
    """The array of :func:`pack` (float64; int16 steps times ``scale``, MISSING as NaN)."""
    raw = np.frombuffer(base64.b64decode(packed["data"]), dtype="<f4" if packed["dtype"] == "f4" else "<i2")
    if packed["dtype"] == "f4":
        return raw.astype(float).reshape(packed["shape"])
    return np.where(raw == MISSING, np.nan, raw * packed["scale"]).reshape(packed["shape"])


@cached_function
def path_polylines_fun(hand, samples=ARC_SAMPLES):
    """``path_polylines(q) -> X`` (3, n_points): every path's drawn polyline, m, in the base frame.

    The columns of path ``i`` are ``path_point_counts(hand, samples)[i]`` consecutive ones, in
    :attr:`Hand.path_names` order (:func:`hand_ocp.musculotendon_paths.path_polyline`).
    Cached per hand and ``samples``.
    """
    hand._require_muscles()
    q = ca.SX.sym("q", hand.nq)
    placements, angle = hand._placements(q), hand._angle(q)  # the placements and angles l_mt is built on
    X = ca.horzcat(*[musculotendon_paths.path_polyline(path, placements, angle, samples) for path in hand.muscle_paths])
    return ca.Function("path_polylines", [q], [X], ["q"], ["X"])


def path_point_counts(hand, samples=ARC_SAMPLES):
    """Number of drawn points of each path: its bounding points plus ``samples`` per obstacle
    (per segment of an OpenSim wrap's range); ``samples`` per slot of a path over several
    OpenSim wrap objects (:func:`hand_ocp.opensim_multiwrap.path_points`)."""
    return [samples * (len(p.points) + 2 * len(p.wraps)) if len(p.wraps) > 1 else len(p.points) + samples * (len(p.obstacles) + sum(w.end - w.start for w in p.wraps)) for p in hand.muscle_paths]


def path_polylines(hand, q, samples=ARC_SAMPLES):
    """Drawn polyline of every path at ``q`` (rad, (nq,)): a list of (n_i, 3) arrays, m."""
    return split_paths(hand, np.array(path_polylines_fun(hand, samples)(np.asarray(q, float))).T, samples)


def split_paths(hand, X, samples=ARC_SAMPLES):
    """The per-path pieces of all paths' points ``X`` (n_points, 3): a list of (n_i, 3) arrays."""
    bounds = np.cumsum([0] + path_point_counts(hand, samples))
    return [X[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


def bones(hand):
    """Bone capsules: ``(parent link, link, radius m)`` from each link's origin to its child's.

    A link's parent is the nearest link up the kinematic tree whose origin is at least 1 mm
    away at the rest posture (the zero-length links between the axes of a two-axis joint are
    skipped). Radius: 5 % of the bone length, within 1.5-3.5 mm (thin, so the paths stay visible).
    """
    model = hand.pinocchio_model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(model.nq))
    frames = model.frames
    body = {i: f.name for i, f in enumerate(frames) if f.type == pin.FrameType.BODY}
    out = []
    for i, name in body.items():
        j = frames[i].parentFrame
        while j not in body or (j != 0 and np.linalg.norm(data.oMf[j].translation - data.oMf[i].translation) < 1e-3):
            if j == frames[j].parentFrame:
                break
            j = frames[j].parentFrame
        length = float(np.linalg.norm(data.oMf[j].translation - data.oMf[i].translation))
        if j in body and j != i and length >= 1e-3 and body[j] != "ground":  # an imported model's ground is no bone
            out.append((body[j], name, float(np.clip(0.05 * length, 1.5e-3, 3.5e-3))))
    return out


def default_view(hand):
    """Screen right and up in the base frame: fingers up (base to the mean fingertip), across the
    palm; against gravity where there is no fingertip to point at."""
    placements = hand.body_placements(np.zeros(hand.nq))
    tips = [n for n in hand.body_names if n.endswith("_tip")] or hand.body_names[-1:]
    up = np.mean([placements[n][:3, 3] for n in tips], axis=0) - placements[hand.body_names[0]][:3, 3]
    if np.linalg.norm(up) < 1e-9:  # no fingertips to point at (an imported model): against gravity
        g = np.asarray(hand.gravity_vector, float)
        up = -g if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
    up = up / np.linalg.norm(up)
    spread = [placements[n][:3, 3] for n in ("index_proximal", "little_proximal") if n in placements]
    across = spread[0] - spread[1] if len(spread) == 2 else np.cross(up, [0.0, 0.0, 1.0])
    across = across - across.dot(up) * up
    if np.linalg.norm(across) < 1e-9:
        across = np.cross(up, [1.0, 0.0, 0.0])
    return {"right": (across / np.linalg.norm(across)).tolist(), "up": up.tolist()}


def cylinder_length(obstacle):
    """Drawn length of a wrapping cylinder (its model is infinite): 2 |r| + 3 mm, m."""
    return 2 * abs(obstacle.radius) + 3e-3


def wrap_objects(hand):
    """The wrap objects of an imported model's paths, each once, in the order the paths first
    use them: :class:`hand_ocp.opensim_wrapping.Cylinder`, :class:`hand_ocp.opensim_sphere.Sphere`,
    :class:`hand_ocp.opensim_ellipsoid.Ellipsoid`."""
    seen, out = set(), []
    for path in hand.muscle_paths:
        for pw in path.wraps:
            key = (pw.obstacle.body, pw.obstacle.name)
            if key not in seen:
                seen.add(key)
                out.append(pw.obstacle)
    return out


def wrap_shape(obstacle):
    """``(kind, semi-axes (3,) m, length m)`` of a wrap object as drawn: ``"cylinder"`` (radius
    twice, 0; OpenSim's display length), ``"sphere"`` or ``"ellipsoid"`` (its semi-axes, 0)."""
    kind = type(obstacle).__name__.lower()
    if kind == "cylinder":
        return kind, [float(obstacle.radius)] * 2 + [0.0], float(obstacle.length)
    return kind, [float(x) for x in obstacle.radii], 0.0


def _wrap_poses(body_T, wraps):
    """(T, n_wraps, 12): each wrap object's centre (m) and rotation base <- {W} (row-major)."""
    T = next(iter(body_T.values())).shape[0]
    out = np.zeros((T, len(wraps), 12))
    for k, ob in enumerate(wraps):
        M = body_T[ob.body]
        out[:, k, :3] = M[:, :3, 3] + M[:, :3, :3] @ np.asarray(ob.translation, float)
        out[:, k, 3:] = (M[:, :3, :3] @ np.asarray(ob.rotation, float)).reshape(T, 9)
    return out


def projected_ellipse(centre, rotation, radii, V, scale):
    """Screen ellipse of an ellipsoid (centre m, rotation base <- {W}, semi-axes m) in the
    orthographic view ``V`` (rows: screen right, up, toward the viewer) at ``scale`` px/m:
    ``(semi-axes (2,) px, angle of the first from screen x, rad, y down)``. The shadow of
    ``{x : x^T A^-1 x <= 1}``, ``A = R diag(a^2) R^T``, is ``{y : y^T (P A P^T)^-1 y <= 1}``."""
    R, a = np.asarray(rotation, float).reshape(3, 3), np.asarray(radii, float)
    P = np.asarray(V, float)[:2]
    M = P @ (R * a**2) @ R.T @ P.T
    lam, vec = np.linalg.eigh(M)
    major = vec[:, 1]
    return scale * np.sqrt(np.maximum(lam[::-1], 0.0)), -np.arctan2(major[1], major[0])


def _obstacles(hand):
    out = []
    for i, path in enumerate(hand.muscle_paths):
        for n, ob in sorted(path.obstacles.items()):
            out.append((i, n, ob))
    return out


def _obstacle_poses(body_T, obstacles):
    """(T, n_obstacles, 6): centre (m) and unit axis of every cylinder in the base frame."""
    T = next(iter(body_T.values())).shape[0]
    out = np.zeros((T, len(obstacles), 6))
    for k, (_, _, ob) in enumerate(obstacles):
        M = body_T[ob.body]
        out[:, k, :3] = M[:, :3, 3] + M[:, :3, :3] @ np.asarray(ob.centre, float)
        axis = M[:, :3, :3] @ (np.asarray(ob.axis, float) / np.linalg.norm(ob.axis))
        out[:, k, 3:] = axis
    return out


def geometry(hand, q):
    """Per-frame positions of the scene: body placements, path polylines, cylinder poses, model markers.

    Parameters
    ----------
    q : numpy.ndarray, shape (T, nq)
        rad.

    Returns
    -------
    dict of numpy.ndarray
        ``body_p`` (T, n_bodies, 3) m, ``body_R`` (T, n_bodies, 9), ``points`` (T, n_points, 3) m,
        ``obstacles`` (T, n_obstacles, 6), ``wraps`` (T, n_wraps, 12) (:func:`_wrap_poses`),
        ``markers`` (T, n_markers, 3) m.
    """
    q = np.atleast_2d(np.asarray(q, float))
    body_T = hand.body_placements(q)
    names = hand.body_names
    fun = path_polylines_fun(hand).map(q.shape[0])
    points = np.array(fun(q.T)).reshape(3, q.shape[0], -1).transpose(1, 2, 0)
    markers = model_markers(hand)
    return {
        "body_p": np.stack([body_T[n][:, :3, 3] for n in names], axis=1),
        "body_R": np.stack([body_T[n][:, :3, :3].reshape(-1, 9) for n in names], axis=1),
        "points": points,
        "obstacles": _obstacle_poses(body_T, _obstacles(hand)),
        "wraps": _wrap_poses(body_T, wrap_objects(hand)),
        "markers": np.atleast_3d(hand.marker_positions(q, markers)).reshape(q.shape[0], -1, 3) if markers else np.zeros((q.shape[0], 0, 3)),
    }


def model_markers(hand):
    """The model's markers the view draws: :attr:`Hand.marker_set` (a generated hand's Fig 2.7
    set, an imported model's ``MarkerSet``), or ``()`` for a user URDF, which has none."""
    return tuple(hand.marker_set) if hand.geometry is not None or hand.import_report else ()


def position_scale(*arrays):
    """m per int16 step: 0.01 mm, or coarser so the largest coordinate fits 32000 steps."""
    top = max((np.nanmax(np.abs(a)) for a in arrays if np.size(a) and np.isfinite(a).any()), default=0.0)
    return max(1e-5, float(top) / 32000.0 * 1.0001)


def build(hand, t, q, activations=None, forces=None, experimental_markers=None, title="", live=False):
    """The scene of a motion (see the module notes).

    Parameters
    ----------
    hand : Hand
        A model with muscle paths.
    t : numpy.ndarray, shape (T,)
        s.
    q : numpy.ndarray, shape (T, nq)
        rad.
    activations, forces : numpy.ndarray, shape (T, n_paths), optional
        Colour quantities (1, N) in :attr:`Hand.path_names` order; ``l_m / l_m,o`` is always there.
    experimental_markers : numpy.ndarray, shape (T, n_markers, 3), optional
        Measured markers in the base frame {BH}, m, in :attr:`Hand.marker_set` order (NaN: missing).
    live : bool
        Drawn by :func:`hand_ocp.viewer.show`'s server (the joint sliders ask it for new postures).
    """
    t, q = np.asarray(t, float).reshape(-1), np.atleast_2d(np.asarray(q, float))
    if q.shape != (t.size, hand.nq):
        raise ValueError(f"q must have shape ({t.size}, {hand.nq}) for {t.size} times, got {q.shape}")
    g = geometry(hand, q)
    exp = None if experimental_markers is None else np.asarray(experimental_markers, float)
    if exp is not None and exp.shape != g["markers"].shape:
        raise ValueError(f"experimental markers must have shape {g['markers'].shape} (T, n_markers, 3), got {exp.shape}")
    scale = position_scale(g["body_p"], g["points"], g["obstacles"][..., :3], g["wraps"][..., :3], g["markers"], exp if exp is not None else ())
    colours = {"fibre_length": hand.normalised_muscle_length(q).reshape(t.size, -1)}
    for key, value in (("activation", activations), ("force", forces)):
        if value is not None:
            value = np.asarray(value, float)
            if value.shape != (t.size, hand.n_paths):
                raise ValueError(f"{key} must have shape ({t.size}, {hand.n_paths}) (T, n_paths), got {value.shape}")
            colours[key] = value
    pattern = np.argwhere(capacity.moment_arm_pattern(hand))
    J = np.asarray(hand.moment_arms(q)).reshape(t.size, hand.n_paths, hand.nq)
    lo, hi = hand.limits
    counts = path_point_counts(hand)
    starts = np.cumsum([0] + counts)[:-1]
    return {
        "format": FORMAT, "title": title or hand.description or "hand", "live": bool(live),
        "t": t.tolist(), "rate": float(1.0 / np.median(np.diff(t))) if t.size > 1 else 0.0, "scale": scale,
        "view": default_view(hand),
        "bodies": hand.body_names,
        "bones": [[hand.body_names.index(a), hand.body_names.index(b), r] for a, b, r in bones(hand)],
        "body_p": pack(g["body_p"], "i2", scale), "body_R": pack(g["body_R"], "i2", 1.0 / 32767),
        "paths": [{"name": p.name, "muscle": p.muscle, "start": int(s), "count": int(c)} for p, s, c in zip(hand.muscle_paths, starts, counts)],
        "points": pack(g["points"], "i2", scale),
        "obstacles": [{"path": i, "segment": n, "radius": abs(ob.radius), "length": cylinder_length(ob)} for i, n, ob in _obstacles(hand)],
        "obstacle_centre": pack(g["obstacles"][..., :3], "i2", scale), "obstacle_axis": pack(g["obstacles"][..., 3:], "i2", 1.0 / 32767),
        "wraps": [dict(zip(("name", "kind", "radii", "length"), (ob.name, *wrap_shape(ob)))) for ob in wrap_objects(hand)],
        "wrap_centre": pack(g["wraps"][..., :3], "i2", scale), "wrap_rotation": pack(g["wraps"][..., 3:], "i2", 1.0 / 32767),
        "colours": {k: {"label": COLOURS[k][0], "unit": COLOURS[k][1], "range": list(COLOURS[k][2] or _range(v)), "values": pack(v)} for k, v in colours.items()},
        "joints": hand.joint_names, "q_deg": pack(np.degrees(q)), "limits_deg": np.degrees(np.column_stack([lo, hi])).tolist(),
        "l_mt_mm": pack(hand.musculotendon_length(q).reshape(t.size, -1) * 1e3),
        "moment_arm_pattern": pattern.tolist(), "moment_arms_mm": pack(J[:, pattern[:, 0], pattern[:, 1]] * 1e3),
        "markers": {"names": [m.name for m in model_markers(hand)], "model": pack(g["markers"], "i2", scale),
                    "experimental": None if exp is None else pack(exp, "i2", scale)},
    }  # fmt: skip


def _range(values):
    finite = values[np.isfinite(values)]
    top = float(finite.max()) if finite.size else 1.0
    return (0.0, top if top > 0 else 1.0)

