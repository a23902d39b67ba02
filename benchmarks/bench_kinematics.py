"""Markers -> joint angles, full hand: the thesis method (Algorithm 2.2) and the optimal method.

Run:  .venv/bin/python -m benchmarks.bench_kinematics [--frames 600]

A synthetic whole-hand grasp (26 markers, moving hand base, 0.5 mm noise). The thesis
method is timed end to end through ``markers_to_angles`` (frames -> {BH} -> f^-1, h_i,
g^-1 -> forward path and E_i) on the trial and on a 10x longer one; the optimal method
solves the trial as one trajectory NLP and frame by frame, warm-started from the thesis method.
"""

from __future__ import annotations

import argparse

import numpy as np
from benchmarks._timing import median_time

from hand_ocp import Hand
from hand_ocp.reports import motions


def _trial(hand, frames, rate=100.0):
    model = hand.pinocchio_model
    t = np.arange(frames) / rate
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    B = np.tile(np.eye(4), (frames, 1, 1))
    angle = 0.3 * np.sin(2 * t)
    B[:, 0, 0], B[:, 0, 1], B[:, 1, 0], B[:, 1, 1] = np.cos(angle), -np.sin(angle), np.sin(angle), np.cos(angle)
    return q, hand.synthesize_markers(q, rate=rate, noise=0.0005, seed=0, base_pose=B)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=600)
    args = parser.parse_args(argv)
    hand = Hand.default()
    q, markers = _trial(hand, args.frames)
    print("# bench_kinematics: markers -> joint angles, full hand (26 DoF, 26 markers, 0.5 mm noise)")
    print(f"command: .venv/bin/python -m benchmarks.bench_kinematics --frames {args.frames}")
    rms = lambda res: np.degrees(np.sqrt(np.mean((res.q - q) ** 2)))  # noqa: E731
    hand.markers_to_angles(markers, method="thesis")  # first call: imports
    rows = {}
    for frames in (args.frames, 10 * args.frames):
        qq, mm = (q, markers) if frames == args.frames else _trial(hand, frames, rate=1000.0)
        best, res = median_time(lambda: hand.markers_to_angles(mm, method="thesis"), repeats=3)
        rows[frames] = frames / best
        err = np.degrees(np.sqrt(np.mean((res.q - qq) ** 2)))
        print(f"thesis method: {frames} frames in {best * 1e3:.1f} ms (median of 3) = {frames / best:.0f} frames/s, "
              f"joint-angle RMS error {err:.2f}°, RMS E_i {1e3 * np.sqrt(np.nanmean(res.marker_error ** 2)):.2f} mm")
    times = {}
    for mode in ("trajectory", "frame"):
        smooth = 1e-5 if mode == "trajectory" else 0.0
        times[mode], res = median_time(lambda: hand.markers_to_angles(markers, mode=mode, smoothness=smooth), repeats=1, warmup=0)
        print(f"optimal method, {mode}: {times[mode]:.2f} s for {args.frames} frames ({args.frames / times[mode]:.0f} frames/s), "
              f"joint-angle RMS error {rms(res):.2f}°, RMS E_i {1e3 * np.sqrt(np.nanmean(res.marker_error ** 2)):.2f} mm, "
              f"{int(res.converged.sum())}/{args.frames} converged")
    return {
        f"thesis method, {args.frames} frames [frames/s]": (f"{rows[args.frames]:.0f}", ">= 2000"),
        f"thesis method, {10 * args.frames} frames [frames/s]": (f"{rows[10 * args.frames]:.0f}", ">= 2000"),
        f"optimal IK, trajectory, {args.frames} frames [s]": (f"{times['trajectory']:.2f}", "<= 10"),
        "optimal IK per frame [frames/s]": (f"{args.frames / times['frame']:.0f}", ""),
    }


if __name__ == "__main__":
    main()
