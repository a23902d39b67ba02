"""The 3-D view: start-up of ``hand-ocp view``, scene building, file size, playback in Chromium.

Run:  .venv/bin/python -m benchmarks.bench_viewer [--frames 1000]

Measured in one run, on the default hand (47 paths, 39 cylinders, 12 arc points each):
* ``hand-ocp view --no-browser``: seconds from starting the process to the served address,
  symbolic cache warm (median of 3); target <= 3 s. Also ``viewer.show(hand)`` in a process
  that has the Hand already (the scene and the server only);
* ``scene.build`` of the D2 grasp-and-release task file (realistic, 200 frames at 100 Hz) and
  of a ``--frames`` rest-to-fist sweep (synthetic), and the HTML size;
* playback frames per second in headless Chromium, from the page's own frame counter, on
  both motions; target >= 20 frames/s (skipped when no Chromium is installed).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from benchmarks._timing import median_time

from hand_ocp import Hand, io, viewer
from hand_ocp.reports import postures
from hand_ocp.viewer import browser, scene


def _cli_start_seconds():
    """Seconds from launching ``hand-ocp view --no-browser`` to its address line."""
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "hand_ocp.cli", "view", "--no-browser"], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        seconds = time.perf_counter() - start
        if "http://" not in line:
            raise RuntimeError(f"hand-ocp view printed {line!r}")
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        proc.stdout.close()
    return seconds


def _fps(hand, t, q, seconds=3.0):
    with viewer.show(hand, q, t) as v, browser.open_page(v.url) as page:
        page.evaluate("handView.play(true)")
        page.wait_for_timeout(int(1000 * seconds))
        stats = page.evaluate("handView.stats()")
    return stats["fps"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000)
    args = parser.parse_args(argv)
    hand = Hand.default()
    print("# bench_viewer: the 3-D view of the default hand")
    _cli_start_seconds()  # warm: the symbolic cache and the OS file cache
    cli = float(np.median([_cli_start_seconds() for _ in range(3)]))
    in_process, _ = median_time(lambda: viewer.show(hand).close(), repeats=3)
    print(f"hand-ocp view start-up to the served address: {cli:.2f} s (median of 3); viewer.show(hand) with the Hand loaded: {in_process:.2f} s")
    summary = {"hand-ocp view start-up, cache warm": (f"{cli:.2f} s", "<= 3 s")}
    t_d2, q_d2, _ = io.read_motion(postures.TASK_FOLDER / "d2_grasp_release.mot", hand.joint_names)
    fist = postures.posture_angles(hand)["fist"]
    t_syn = np.arange(args.frames) / 100.0
    q_syn = np.sin(np.linspace(0, np.pi, args.frames))[:, None] ** 2 * fist
    missing = browser.unavailable()
    for name, (t, q) in {"D2 grasp and release (realistic)": (t_d2, q_d2), f"rest to fist, {args.frames} frames (synthetic)": (t_syn, q_syn)}.items():
        seconds, s = median_time(lambda t=t, q=q: scene.build(hand, t, q), repeats=3)
        with tempfile.TemporaryDirectory() as tmp:
            size = viewer.page.export_html(s, Path(tmp) / "v.html").stat().st_size / 1e6
        fps = None if missing else _fps(hand, t, q)
        print(f"{name}: {len(t)} frames, scene {seconds:.2f} s ({1e3 * seconds / len(t):.2f} ms/frame), HTML {size:.1f} MB, "
              + (f"playback {fps:.0f} frames/s in headless Chromium" if fps is not None else f"playback not measured: {missing}"))
        summary[f"scene build, {name}"] = (f"{1e3 * seconds / len(t):.2f} ms/frame", "")
        if fps is not None:
            summary[f"playback in Chromium, {name}"] = (f"{fps:.0f} frames/s", ">= 20 frames/s")
    return summary


if __name__ == "__main__":
    main()
