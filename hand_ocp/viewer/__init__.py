"""3-D view of the hand: bones, the 47 musculotendon paths over their cylinders, markers, results.

``show(hand, ...)`` serves the view on localhost (with joint sliders when there is no motion);
``export_html(hand, path, ...)`` writes one self-contained HTML file that opens offline;
``picture(hand, q, path)`` draws the same geometry to a PNG with matplotlib. All three draw
:func:`hand_ocp.viewer.scene.build`'s scene: the paths are the model's own polylines
(:func:`hand_ocp.musculotendon_paths.path_polyline`).
"""

from __future__ import annotations

import numpy as np

from hand_ocp.viewer import browser, files, page, png, scene
from hand_ocp.viewer.png import picture
from hand_ocp.viewer.server import Viewer


def _scene(hand, q=None, t=None, **options):
    if q is None:
        q = np.zeros((1, hand.nq))
    q = np.atleast_2d(np.asarray(q, float))
    if t is None:
        t = np.arange(q.shape[0]) / 100.0
    return scene.build(hand, t, q, **options)


def show(hand, q=None, t=None, port=0, host="127.0.0.1", **options):
    """Serve the view of ``hand`` at ``q`` (rad, (nq,) or (T, nq); default the rest posture).

    Parameters
    ----------
    t : numpy.ndarray, shape (T,), optional
        s (default 100 Hz).
    port : int
        0 picks a free port.
    **options
        ``activations``, ``forces``, ``experimental_markers``, ``title``: see :func:`scene.build`.

    Returns
    -------
    Viewer
        Running in a background thread: open ``viewer.url``; ``viewer.close()`` stops it.
    """
    return Viewer(hand, _scene(hand, q, t, live=True, **options), host=host, port=port)


def export_html(hand, path, q=None, t=None, **options):
    """Write the view of ``hand`` at ``q`` as one self-contained HTML file (atomic); returns the path."""
    return page.export_html(_scene(hand, q, t, **options), path)


__all__ = ["Viewer", "browser", "export_html", "files", "page", "picture", "png", "scene", "show"]
