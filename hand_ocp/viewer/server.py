"""The live viewer: a local HTTP server of the page, which also answers the model explorer.

``GET /`` is the page of the scene (as :func:`hand_ocp.viewer.page.html`); ``GET /pose?q=...``
(comma-separated joint angles, rad, in :attr:`Hand.joint_names` order) is the one-frame scene
of that posture, computed with the model's own functions: the joint sliders of a scene without
a motion ask for it. The server listens on the loopback interface only.
"""

from __future__ import annotations

import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlparse

import numpy as np

from hand_ocp.viewer import page, scene as scene_module


def _posture(hand, query):
    """q (nq,) from a ``q=...`` query, or a ValueError saying what is wrong with it."""
    values = parse_qs(query).get("q")
    if not values:
        raise ValueError("missing q=<comma-separated joint angles, rad>")
    try:
        q = np.array([float(x) for x in values[0].split(",")])
    except ValueError:
        raise ValueError("q must be comma-separated numbers (rad)") from None
    if q.shape != (hand.nq,) or not np.all(np.isfinite(q)):
        raise ValueError(f"q needs {hand.nq} finite joint angles (rad), got {q.size}")
    outside = hand.out_of_range(q)
    if outside:
        raise ValueError(f"outside the range of motion: {', '.join(outside)}")
    return q


class Viewer:
    """A running viewer (:func:`show`): ``url``, ``scene``, ``export_html(path)``, ``close()``; a context manager."""

    def __init__(self, hand, scene, host="127.0.0.1", port=0):
        self.hand, self.scene = hand, dict(scene, live=True)
        self._page = page.html(self.scene).encode("utf-8")
        self._lock = threading.Lock()  # CasADi Functions are evaluated one request at a time
        viewer = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self):  # noqa: N802 (http.server's name)
                url = urlparse(self.path)
                if url.path in ("/", "/index.html"):
                    return self._send(200, "text/html; charset=utf-8", viewer._page)
                if url.path == "/pose":
                    try:
                        with viewer._lock:
                            q = _posture(viewer.hand, url.query)
                            body = scene_module.build(viewer.hand, [0.0], q[None, :], live=True)
                    except ValueError as exc:
                        return self._send(400, "text/plain; charset=utf-8", str(exc).encode("utf-8"))
                    return self._send(200, "application/json", json.dumps(body, allow_nan=False).encode("utf-8"))
                return self._send(404, "text/plain; charset=utf-8", b"not found")

            def _send(self, code, kind, body):
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args):  # quiet: the command prints the address once
                pass

        self._server = ThreadingHTTPServer((host, port), Handler)
        self._server.daemon_threads = True
        self.url = f"http://{host}:{self._server.server_address[1]}/"
        self._thread = threading.Thread(target=self._server.serve_forever, name="hand_ocp-viewer", daemon=True)
        self._thread.start()

    def export_html(self, path):
        """Write what this viewer shows as one self-contained HTML file (atomic); returns the path."""
        return page.export_html(self.scene, path)

    def close(self):
        """Stop the server and free its port."""
        self._server.shutdown()
        self._server.server_close()
        self._thread.join()

    def wait(self):
        """Block until the thread ends (a Ctrl-C in the caller ends it)."""
        while self._thread.is_alive():
            self._thread.join(0.5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
