"""Activation estimation of the full hand (26 DoF, 47 paths): per-frame and trajectory modes.

Run:  .venv/bin/python -m benchmarks.bench_activations [--sizes 100,200,500,1000]

Motion: a whole-hand grasp and release (hand_ocp.reports.motions.grasp_release) lasting the number of
frames at 100 Hz. Measured in one run:
* per-frame mode: median solve time per frame and frames/s (solver built once, warm starts), and
  a first call against a second one on the same Hand (problem and solvers reused);
* trajectory mode: total time for each size, and its growth from 500 to 1000 frames;
* exact Hessian vs IPOPT's limited-memory approximation (trajectory, 200 frames);
* exact AD moment arms vs the thesis' forward differences (Eq 3.15) feeding the same estimation:
  time to get J for 500 frames and the change in the activations.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
from benchmarks._timing import median_time

from hand_ocp import Hand
from hand_ocp.reports import motions


def motion(hand, frames):
    t = np.arange(frames) / 100.0
    model = hand.pinocchio_model
    return (t, *motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t))


def run(hand, frames, **options):
    """One call, setup included (each call builds its NLP), timed by the shared rule."""
    t, q, v, a = motion(hand, frames)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        seconds, res = median_time(lambda: hand.estimate_activations(t, q, v, a, **options), repeats=1, warmup=0)
    return res, seconds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,200,500,1000")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    hand = Hand.default()
    print("# bench_activations: full hand, 47 paths, 26 DoFs")
    print(f"command: .venv/bin/python -m benchmarks.bench_activations --sizes {args.sizes}")
    res, total = run(hand, 500)
    med = float(np.median(res.timing["per_frame"]))
    print(f"\nper-frame mode, 500 frames: median {med * 1e3:.2f} ms/frame ({1 / med:.0f} frames/s; target <= 2 ms), "
          f"median {np.median(res.iterations):.0f} IPOPT iterations, {res.success.sum()}/500 converged, total {total:.1f} s incl. setup")
    fresh = hand.with_passive("thesis")  # nothing built yet
    _, first = run(fresh, 100)
    r2, again = run(fresh, 100)
    print(f"frame mode, 100 frames on a new Hand: first call {first:.2f} s, a second call {again:.2f} s "
          f"(setup {r2.timing['setup']:.3f} s: the problem and solvers are built once per Hand and options)")
    print("\n| trajectory frames | total [s] | IPOPT iterations | converged |")
    print("|---:|---:|---:|---|")
    times = {}
    for n in sizes:
        r, total = run(hand, n, mode="trajectory")
        times[n] = total
        print(f"| {n} | {total:.2f} | {r.iterations[0]} | {r.status[0]} |")
    if 500 in times and 1000 in times:
        print(f"\n1000 / 500 frames: {times[1000] / times[500]:.2f}x (target <= 2.5); 500 frames {times[500]:.1f} s (target <= 10)")
    r_exact, t_exact = run(hand, 200, mode="trajectory")
    r_lbfgs, t_lbfgs = run(hand, 200, mode="trajectory", hessian="limited-memory")
    print(f"\ntrajectory, 200 frames: exact Hessian {t_exact:.2f} s ({r_exact.iterations[0]} it.) vs limited-memory "
          f"{t_lbfgs:.2f} s ({r_lbfgs.iterations[0]} it., {r_lbfgs.status[0]}): {t_lbfgs / t_exact:.1f}x; "
          f"max |du| {np.abs(r_exact.u - r_lbfgs.u).max():.1e}")
    r_fd, _ = run(hand, 500, moment_arm_method="fd")
    ad, fd = res.timing["moment_arms"], r_fd.timing["moment_arms"]
    print(f"moment arms for 500 frames: AD {ad:.3f} s vs forward differences {fd:.3f} s ({fd / ad:.1f}x); "
          f"max |du| between the two estimations {np.abs(res.u - r_fd.u).max():.1e}")
    summary = {
        "activations per frame, median [ms]": (f"{med * 1e3:.2f}", "<= 2"),
        "frame mode, 100 frames: first call / second call on a Hand": (f"{first / again:.2f}", ""),
        "limited-memory / exact Hessian time, trajectory 200 frames": (f"{t_lbfgs / t_exact:.2f}", ""),
        "moment arms by forward differences / AD, 500 frames": (f"{fd / ad:.1f}", ""),
    }
    if 500 in times:
        summary["trajectory mode, 500 frames [s]"] = (f"{times[500]:.1f}", "<= 10")
    if 500 in times and 1000 in times:
        summary["trajectory mode, 1000 / 500 frames"] = (f"{times[1000] / times[500]:.2f}", "<= 2.5")
    return summary


if __name__ == "__main__":
    main()
