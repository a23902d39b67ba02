"""Markers -> joint angles with the optimal (marker least-squares) method, full hand.

Run:  .venv/bin/python benchmarks/bench_kinematics.py [--frames 600]

A synthetic whole-hand grasp (26 markers, moving hand base, 0.5 mm noise) solved as one
trajectory NLP and frame by frame. The thesis' own method is not implemented yet, so its
target (>= 2000 frames/s) is not measured.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hand_ocp import Hand, motions


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=600)
    args = parser.parse_args(argv)
    hand = Hand.default()
    model = hand.pinocchio_model
    t = np.arange(args.frames) / 100.0
    q, _, _ = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    markers = hand.synthesize_markers(q, noise=0.0005, seed=0)
    print("# bench_kinematics: optimal marker IK, full hand")
    print(f"command: .venv/bin/python benchmarks/bench_kinematics.py --frames {args.frames}")
    rows = {}
    for mode in ("trajectory", "frame"):
        tic = time.perf_counter()
        res = hand.markers_to_angles(markers, mode=mode, smoothness=1e-5 if mode == "trajectory" else 0.0)
        sec = time.perf_counter() - tic
        rms = np.degrees(np.sqrt(np.mean((res.q - q) ** 2)))
        rows[mode] = sec
        print(f"{mode}: {sec:.2f} s for {args.frames} frames ({args.frames / sec:.0f} frames/s), joint-angle RMS error {rms:.2f}° "
              f"with 0.5 mm noise, status {sorted(set(res.status))}")
    return {
        f"optimal IK, trajectory, {args.frames} frames [s]": (f"{rows['trajectory']:.2f}", "<= 10"),
        "optimal IK per frame [frames/s]": (f"{args.frames / rows['frame']:.0f}", ""),
    }


if __name__ == "__main__":
    main()
