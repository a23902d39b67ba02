"""The self-contained page of a scene: one HTML file with the drawing code and the data inline.

The page draws on a 2-D canvas with its own projection (no WebGL, no script from the network),
so an exported file opens offline in any browser, from disk, and in headless Chromium without
a GPU.
"""

from __future__ import annotations

import json
from importlib import resources

from hand_ocp import io

_PLACEHOLDER = "__SCENE__"


def template():
    """The page's HTML with the ``__SCENE__`` placeholder (package data ``page.html``)."""
    return resources.files("hand_ocp.viewer").joinpath("page.html").read_text(encoding="utf-8")


def html(scene):
    """The page of ``scene`` (:func:`hand_ocp.viewer.scene.build`) as one string."""
    text = template()
    if text.count(_PLACEHOLDER) != 1:
        raise RuntimeError("page.html must hold the scene placeholder exactly once")
    data = json.dumps(scene, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return text.replace(_PLACEHOLDER, data)


def export_html(scene, path):
    """Write the page of ``scene`` to ``path`` atomically (a complete file or none); returns the path."""
    scene = dict(scene, live=False)
    return io.write_text(path, html(scene))
