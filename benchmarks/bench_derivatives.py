"""Joint velocities and accelerations: the quintic GCV spline (all joints at once) against the
cubic GCV spline it replaced (``scipy.interpolate.make_smoothing_spline``, one joint at a time),
and against the frame-mode static optimisation it feeds.

Run:  .venv/bin/python -m benchmarks.bench_derivatives [--sizes 100,1000,5000]

Motions (100 Hz, the full hand's 26 DoFs): the whole-hand grasp and release of the other
benchmarks (``motions.grasp_release``, realistic) clean and with 0.1 deg of seeded white noise
(what marker IK leaves), and a synthetic sum of sinusoids. Measured in one run:
* time of each spline step, and the ratio;
* the spline step as a share of frame-mode time on the same 100 frames (target <= 10 %);
* the error of v and a against the analytic derivatives of the clean grasp (middle 80 %).
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
from benchmarks._timing import median_time
from scipy.interpolate import make_smoothing_spline

from hand_ocp import Hand, smoothing_spline
from hand_ocp.reports import motions

RATE = 100.0  # Hz


def cubic_gcv(t, q):
    """The previous rule: scipy's cubic GCV spline per joint, in sample units."""
    h = t[1] - t[0]
    x = (t - t[0]) / h
    v, a = np.zeros_like(q), np.zeros_like(q)
    for j in range(q.shape[1]):
        if np.ptp(q[:, j]) > 0:
            s = make_smoothing_spline(x, q[:, j])
            v[:, j], a[:, j] = s.derivative(1)(x) / h, s.derivative(2)(x) / h**2
    return v, a


def grasp(hand, frames):
    t = np.arange(frames) / RATE
    model = hand.pinocchio_model
    q, v, a = motions.grasp_release(hand.joint_names, model.lowerPositionLimit, model.upperPositionLimit, t)
    return t, q, v, a


def error(estimate, truth):
    inner = slice(len(truth) // 10, -(len(truth) // 10))
    return np.abs(estimate[inner] - truth[inner]).max() / np.abs(truth[inner]).max()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,1000,5000")
    args = parser.parse_args(argv)
    hand = Hand.default()
    rng = np.random.default_rng(0)
    print("# bench_derivatives: v and a for the full hand (26 DoFs) at 100 Hz")
    print(f"command: .venv/bin/python -m benchmarks.bench_derivatives --sizes {args.sizes}")
    print("\n| motion | frames | quintic, all joints [ms] | cubic per joint [ms] | ratio | a error quintic / cubic |")
    print("|---|---:|---:|---:|---:|---|")
    summary = {}
    for frames in [int(s) for s in args.sizes.split(",")]:
        t, q, v, a = grasp(hand, frames)
        noisy = q + np.radians(0.1) * rng.standard_normal(q.shape)
        synthetic = 0.3 * np.sin(np.outer(t, rng.uniform(2, 12, q.shape[1])) + rng.uniform(0, 6, q.shape[1]))
        for name, data in (("grasp", q), ("grasp + 0.1 deg noise", noisy), ("sinusoids", synthetic)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                quintic, fit = median_time(lambda: smoothing_spline.derivatives(t, data), repeats=3)
                cubic, (_, a_cubic) = median_time(lambda: cubic_gcv(t, data), repeats=1, warmup=0)
            moving = np.ptp(a, axis=0) > 0
            accuracy = f"{error(fit.a[:, moving], a[:, moving]):.3f} / {error(a_cubic[:, moving], a[:, moving]):.3f}" if name != "sinusoids" else "-"
            print(f"| {name} | {frames} | {quintic * 1e3:.1f} | {cubic * 1e3:.0f} | {cubic / quintic:.0f}x | {accuracy} |")
            if name == "grasp + 0.1 deg noise":
                summary[f"cubic per joint / quintic all joints, noisy grasp, {frames} frames"] = (f"{cubic / quintic:.0f}", "")
    t, q, v, a = grasp(hand, 100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        spline, _ = median_time(lambda: smoothing_spline.derivatives(t, q), repeats=5)
        hand.estimate_activations(t, q, v, a)  # build the NLP once
        frame, _ = median_time(lambda: hand.estimate_activations(t, q, v, a), repeats=3)
    print(f"\n100-frame grasp: spline {spline * 1e3:.1f} ms, frame-mode estimation with v, a given {frame * 1e3:.0f} ms: "
          f"the spline is {100 * spline / (spline + frame):.1f} % of the total (target <= 10 %)")
    summary["spline share of frame-mode time, 100-frame grasp [%]"] = (f"{100 * spline / (spline + frame):.1f}", "<= 10")
    return summary


if __name__ == "__main__":
    main()
