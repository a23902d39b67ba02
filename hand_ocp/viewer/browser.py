"""The view in a real browser: headless Chromium driven by Playwright, for tests and screenshots.

Needs the ``playwright`` Python package (a test dependency) and a Chromium executable (Debian's
``chromium`` package: ``apt-get install chromium``); Playwright's own browser download is not
used. :func:`unavailable` says which of the two is missing.
"""

from __future__ import annotations

import contextlib
import io as _io
import shutil
import tempfile
from pathlib import Path

import numpy as np

from hand_ocp import io

#: Flags for a headless Chromium as root on a machine with a closed network and no GPU.
CHROMIUM_ARGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync")  # fmt: skip
EXECUTABLES = ("chromium", "chromium-browser", "google-chrome")


def chromium_executable():
    """Path of a Chromium on PATH, or None."""
    return next((p for p in map(shutil.which, EXECUTABLES) if p), None)


def unavailable():
    """Why the view cannot be opened in a browser here (a sentence), or None when it can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is not installed (pip install playwright; it is in the test extras)"
    if chromium_executable() is None:
        return f"no Chromium on PATH ({', '.join(EXECUTABLES)}); on Debian: apt-get install chromium"
    return None


@contextlib.contextmanager
def open_page(url, size=(1000, 700)):
    """A Playwright page showing the view at ``url`` (http:// or file://), ready to draw."""
    reason = unavailable()
    if reason:
        raise RuntimeError(f"cannot open a browser: {reason}")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        context = pw.chromium.launch_persistent_context(profile, executable_path=chromium_executable(), args=list(CHROMIUM_ARGS),
                                                        viewport={"width": size[0], "height": size[1]}, device_scale_factor=1)  # fmt: skip
        try:
            page = context.pages[0] if context.pages else context.new_page()
            errors = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(url)
            page.wait_for_function("window.handView && window.handView.ready", timeout=30000)
            if errors:
                raise RuntimeError(f"the page failed: {errors[0]}")
            page.errors = errors
            yield page
        finally:
            context.close()


def canvas_pixels(page):
    """The drawing as an RGB array (H, W, 3) uint8, from a screenshot of the canvas."""
    import matplotlib.image

    png = page.locator("#canvas").screenshot()
    rgba = matplotlib.image.imread(_io.BytesIO(png), format="png")
    return np.rint(rgba[..., :3] * 255).astype(np.uint8)


def screenshot(url, path, size=(1100, 800), view=None):
    """Write a PNG of the whole page at ``url`` atomically; returns the path.

    ``view``: ``(yaw, pitch)`` of the camera, rad (default the page's: 0.45, -0.25).
    """
    with open_page(url, size) as page, io.atomic_path(path) as tmp:
        if view is not None:
            page.evaluate(f"handView.setView({float(view[0])}, {float(view[1])})")
        page.screenshot(path=str(tmp), type="png")
    return Path(path)
