"""The scene of the ``hand-ocp view`` inputs (a motion, or markers fitted by marker IK, and an
activations file), and the blocking server of the command."""

from __future__ import annotations

import webbrowser

import numpy as np

from hand_ocp import io
from hand_ocp.activation_estimation import derivatives_from_spline
from hand_ocp.viewer import scene as scene_module
from hand_ocp.viewer.server import Viewer


def markers_in_base(hand, names, X, base_pose):
    """Measured markers in {BH}, in :attr:`Hand.marker_set` order: (T, n_markers, 3) m, NaN where absent.

    Parameters
    ----------
    names : list of str
        The file's marker labels.
    X : numpy.ndarray, shape (T, n_file, 3)
        World (laboratory) positions, m.
    base_pose : numpy.ndarray, shape (T, 4, 4)
        ``W_T_BH`` of every frame (marker IK's ``base_pose``).
    """
    R, p = base_pose[:, :3, :3], base_pose[:, :3, 3]
    local = np.einsum("tji,tnj->tni", R, np.asarray(X, float) - p[:, None, :])
    out = np.full((X.shape[0], len(hand.marker_set), 3), np.nan)
    for k, marker in enumerate(hand.marker_set):
        if marker.name in names:
            out[:, k] = local[:, names.index(marker.name)]
    return out


def read_activations(path, hand, t):
    """Activations (T, n_paths) of a ``<stem>_activation.sto`` over the times ``t`` (s), or a ValueError."""
    labels, data, _ = io.read_storage(path, require_in_degrees=False)
    if "time" not in labels:
        raise ValueError(f"{path}: no 'time' column")
    missing = [n for n in hand.path_names if n not in labels]
    if missing:
        raise ValueError(f"{path}: no column for the path(s) {', '.join(missing[:6])} (an activations file of this model is needed)")
    times = data[:, labels.index("time")]
    if times.shape != t.shape or np.max(np.abs(times - t)) > 1e-6:
        raise ValueError(f"{path}: its {times.size} times are not the motion's {t.size} (an activations file of the same motion is needed)")
    u = np.column_stack([data[:, labels.index(n)] for n in hand.path_names])
    bad = np.isfinite(u) & ((u < -1e-6) | (u > 1 + 1e-6))
    if bad.any():
        raise ValueError(f"{path}: activations outside [0, 1] (first at row {int(np.argwhere(bad)[0, 0]) + 1})")
    return u


def scene(hand, t=None, q=None, kinematics=None, activations=None, title=None):
    """The scene of the command's inputs.

    Parameters
    ----------
    t, q : numpy.ndarray, shapes (T,), (T, nq), optional
        A motion (s, rad); neither: the rest posture, with joint sliders when served.
    kinematics : tuple, optional
        ``(KinematicsResult, names, X)`` of marker IK: its angles, and the measured markers
        drawn against the model's with their error vectors.
    activations : str or Path, optional
        An activations file over the same times: paths coloured by u, and by ``F_mt(u, q, v)``
        (Eq 3.21, v from the smoothing spline of q, as ``estimate_activations`` does).
    """
    experimental = None
    if kinematics is not None:
        kin, names, X = kinematics
        t, q = kin.t, kin.q
        experimental = markers_in_base(hand, names, X, kin.base_pose)
    if q is None:
        if activations:
            raise ValueError("an activations file needs the motion it was estimated on (--motion)")
        return scene_module.build(hand, [0.0], np.zeros((1, hand.nq)), title=title)
    u = forces = None
    if activations:
        u = read_activations(activations, hand, t)
        if t.size < 5:
            raise ValueError("forces need v from a smoothing spline: at least 5 frames")
        v, _ = derivatives_from_spline(t, q, names=hand.joint_names)
        forces = hand.muscle_force(np.nan_to_num(u), q, v)
        forces[~np.isfinite(u).all(axis=1)] = np.nan
    return scene_module.build(hand, t, q, activations=u, forces=forces, experimental_markers=experimental, title=title)


def serve(hand, scene, port=0, browser=True, say=print):
    """Serve ``scene`` until Ctrl-C (then return normally): the ``hand-ocp view`` loop."""
    with Viewer(hand, scene, port=port) as viewer:
        say(f"hand_ocp view at {viewer.url} ({len(scene['t'])} frame(s); Ctrl-C stops it)")
        if browser:
            webbrowser.open(viewer.url)
        try:
            viewer.wait()
        except KeyboardInterrupt:
            say("viewer stopped")
