"""A PNG of the view, drawn with matplotlib from the same scene geometry and camera as the page."""

from __future__ import annotations

import numpy as np

from hand_ocp import io
from hand_ocp.viewer import scene as scene_module

#: The page's initial camera: yaw about screen-up, then pitch about screen-right, rad.
YAW, PITCH = 0.45, -0.25


def _rotate(axis, angle, v):
    axis, v = np.asarray(axis, float), np.asarray(v, float)
    c, s = np.cos(angle), np.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * axis.dot(v) * (1 - c)


def view_matrix(view, yaw=YAW, pitch=PITCH):
    """Rows: screen right, screen up, toward the viewer, in the base frame (the page's ``camera().V``)."""
    right, up = np.asarray(view["right"], float), np.asarray(view["up"], float)
    toward = np.cross(right, up)
    e1, e3 = _rotate(up, yaw, right), _rotate(up, yaw, toward)
    return np.array([e1, _rotate(e1, pitch, up), _rotate(e1, pitch, e3)])


def project(X, V, target, scale, centre):
    """Screen pixels (x right, y down) and depth (toward the viewer, m) of points X (..., 3), m."""
    v = (np.asarray(X, float) - target) @ V.T
    return np.stack([centre[0] + scale * v[..., 0], centre[1] - scale * v[..., 1], v[..., 2]], axis=-1)


def picture(hand, q, path, colour="fibre_length", size=(7.0, 7.0), dpi=110, title=None):
    """Draw ``hand`` at ``q`` (rad, (nq,)): bones, cylinders (an imported model's wrap objects)
    and every path coloured by ``colour``.

    Parameters
    ----------
    colour : {"fibre_length", "activation", "force"}
        ``fibre_length`` (``l_m / l_m,o`` over 0.5-1.7, Eq 3.29's bounds) unless the caller
        passes ``activations`` through :func:`scene.build` (this function shows the posture
        only, so its default is the fibre length).

    Returns
    -------
    pathlib.Path
        The PNG, written atomically.
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Ellipse

    q = np.asarray(q, float).reshape(1, hand.nq)
    g = scene_module.geometry(hand, q)
    view = scene_module.default_view(hand)
    V = view_matrix(view)
    body_p = g["body_p"][0]
    allp = np.concatenate([body_p, g["points"][0]])
    target = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
    radius = 0.5 * np.linalg.norm(allp.max(axis=0) - allp.min(axis=0)) + 0.01
    w, h = size[0] * dpi, size[1] * dpi
    scale = 0.46 * min(w, h) / radius
    P = lambda X: project(X, V, target, scale, (w / 2, h / 2))  # noqa: E731
    values = hand.normalised_muscle_length(q[0]) if colour == "fibre_length" else None
    if values is None:
        raise ValueError("picture() colours by fibre length; activations and forces are shown by the page (show, export_html)")
    lo, hi = scene_module.COLOURS[colour][2]
    cmap = plt.get_cmap("viridis")
    segs = []  # (depth, (A, B), colour, width in px)
    names = hand.body_names
    for a, b, r in scene_module.bones(hand):
        A, B = P(body_p[names.index(a)]), P(body_p[names.index(b)])
        segs.append((0.5 * (A[2] + B[2]), (A[:2], B[:2]), (0.85, 0.81, 0.72, 1.0), max(2.0, 2 * r * scale)))
    for k, ob in enumerate(scene_module._obstacles(hand)):
        c, axis = g["obstacles"][0, k, :3], g["obstacles"][0, k, 3:]
        half = 0.5 * scene_module.cylinder_length(ob[2])
        A, B = P(c - half * axis), P(c + half * axis)
        segs.append((0.5 * (A[2] + B[2]), (A[:2], B[:2]), (0.5, 0.5, 0.5, 0.2), max(1.0, 2 * abs(ob[2].radius) * scale)))
    shadows = []  # spheres and ellipsoids: (centre px, semi-axes px, angle deg)
    for k, ob in enumerate(scene_module.wrap_objects(hand)):
        kind, radii, length = scene_module.wrap_shape(ob)
        c, R = g["wraps"][0, k, :3], g["wraps"][0, k, 3:].reshape(3, 3)
        if kind == "cylinder":
            A, B = P(c - 0.5 * length * R[:, 2]), P(c + 0.5 * length * R[:, 2])
            segs.append((0.5 * (A[2] + B[2]), (A[:2], B[:2]), (0.5, 0.5, 0.5, 0.2), max(1.0, 2 * radii[0] * scale)))
        else:
            axes, angle = scene_module.projected_ellipse(c, R, radii, V, scale)
            shadows.append((P(c)[:2], axes, np.degrees(angle)))
    for i, X in enumerate(scene_module.split_paths(hand, g["points"][0])):  # the polylines geometry() evaluated
        S = P(X)
        rgba = cmap(np.clip((values[i] - lo) / (hi - lo), 0, 1))
        for n in range(len(S) - 1):
            segs.append((0.5 * (S[n, 2] + S[n + 1, 2]) + 1e-4, (S[n, :2], S[n + 1, :2]), rgba, 1.6))
    segs.sort(key=lambda s: s[0])
    fig = plt.figure(figsize=size, dpi=dpi)
    ax = fig.add_axes([0, 0.1, 1, 0.86])
    shrink = 0.86  # the axes' height fraction: data pixels -> figure pixels
    for centre, axes, angle in shadows:  # under the lines
        ax.add_patch(Ellipse(centre, 2 * axes[0], 2 * axes[1], angle=angle, facecolor=(0.5, 0.5, 0.5, 0.2), edgecolor="none"))
    ax.add_collection(LineCollection([s[1] for s in segs], colors=[s[2] for s in segs], linewidths=[s[3] * shrink * 72 / dpi for s in segs], capstyle="round"))
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_aspect("equal")
    ax.axis("off")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(lo, hi))
    fig.colorbar(sm, ax=ax, fraction=0.03, pad=0.0, location="bottom", label=scene_module.COLOURS[colour][0])
    ax.set_title(title or f"{hand.n_paths} musculotendon paths", fontsize=10)
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", facecolor="#fafaf8")
    plt.close(fig)
    from pathlib import Path

    return Path(path)
