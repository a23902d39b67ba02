"""OpenSim import: reading ``arm26.osim``, building the model, and evaluating its lengths and moment arms.

Run:  .venv/bin/python -m benchmarks.bench_osim

Measured in one run:
* ``osim.read`` (XML to URDF and paths) and ``Hand.from_osim`` (plus Pinocchio), medians of 5;
* the first ``lengths_and_moment_arms`` evaluation (the CasADi graph built on SX), one call;
* lengths, and lengths with moment arms, at 301 postures (the OpenSim reference postures) and
  along a 300-frame reach (shoulder and elbow together, synthetic), per posture and per entry
  (muscle x coordinate), with the default hand's per-entry cost beside them; arm26 has all
  four wrap objects, TRIlong over three at once (OpenSim's rounds), BIClong over an ellipsoid;
* ``dependent.osim`` (joint angles that are splines and polynomials of 3 coordinates, a
  coupler): import, lengths and moment arms per entry, inverse dynamics per state;
* marker IK with arm26's MarkerSet on the 100-frame TRC of ``tests/data/osim/arm26_ik_markers.trc``
  (a realistic noise of 2 mm), trajectory mode (one NLP) and frame mode (one IPOPT call per
  frame), second calls. OpenSim 4.6's ``InverseKinematicsTool`` reports 51 ms for the same
  100 frames (its log, ``tests/data/osim/make_ik_reference.py``; run in its own process).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from benchmarks._timing import median_time

from hand_ocp import Hand, osim
from hand_ocp.data import osim_model

REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "data" / "osim" / "arm26_reference.json"


def _arm():
    return Hand.from_osim(osim_model("arm26"))


def main(argv=None):
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    path = osim_model("arm26")
    print("# bench_osim: OpenSim's arm26 imported")
    read, _ = median_time(lambda: osim.read(path))
    build, arm = median_time(_arm)
    start = time.perf_counter()
    arm.lengths_and_moment_arms_fun()(np.zeros(arm.nq))
    first = time.perf_counter() - start
    print(f"osim.read {1e3 * read:.1f} ms; Hand.from_osim {1e3 * build:.1f} ms; first lengths+moment arms (graph build) {first:.2f} s")
    summary = {"osim.read + Hand.from_osim, arm26": (f"{1e3 * (read + build):.0f} ms", ""), "first lengths+moment arms, arm26": (f"{first:.2f} s", "")}
    q_ref = np.array(json.loads(REFERENCE.read_text())["postures"]["q_rad"])
    s = np.linspace(0, 1, 300)[:, None]
    q_reach = np.hstack([0.2 + 1.2 * s, 0.1 + 1.8 * s])
    fun = arm.lengths_and_moment_arms_fun()
    hand = Hand.default()
    hand_fun = hand.lengths_and_moment_arms_fun()
    q_hand = np.zeros((300, hand.nq))
    per_hand, _ = median_time(lambda: hand_fun.map(len(q_hand))(q_hand.T))
    per_hand_entry = per_hand / len(q_hand) / (hand.n_paths * hand.nq)
    lengths = arm.musculotendon_length_fun()
    for name, q in {"301 reference postures": q_ref, "300-frame reach (synthetic)": q_reach}.items():
        only, _ = median_time(lambda q=q: lengths.map(len(q))(q.T), repeats=3)
        seconds, _ = median_time(lambda q=q: fun.map(len(q))(q.T), repeats=3)
        per_posture, per_entry = seconds / len(q), seconds / len(q) / (arm.n_paths * arm.nq)
        print(f"arm26, {name}: lengths {1e6 * only / len(q):.0f} us per posture; with moment arms {1e6 * per_posture:.0f} us per posture, "
              f"{1e9 * per_entry:.0f} ns per entry (default hand: {1e9 * per_hand_entry:.0f} ns per entry, 47 x 26)")  # fmt: skip
        summary[f"arm26 lengths, {name}"] = (f"{1e6 * only / len(q):.0f} us/posture", "")
        summary[f"arm26 lengths+moment arms, {name}"] = (f"{1e6 * per_posture:.0f} us/posture, {1e9 * per_entry:.0f} ns/entry", "")
    summary["default hand lengths+moment arms, per entry"] = (f"{1e9 * per_hand_entry:.0f} ns/entry", "")
    dependent = Hand.from_osim(REFERENCE.parent / "dependent.osim")  # splines, polynomials, a coupler
    q_dep = np.array(json.loads((REFERENCE.parent / "dependent_reference.json").read_text())["q_rad"])
    build_dep, _ = median_time(lambda: Hand.from_osim(REFERENCE.parent / "dependent.osim"))
    fun_dep = dependent.lengths_and_moment_arms_fun()
    seconds, _ = median_time(lambda: fun_dep.map(len(q_dep))(q_dep.T))
    per_entry = seconds / len(q_dep) / (dependent.n_paths * dependent.nq)
    rnea, _ = median_time(lambda: dependent.inverse_dynamics(q_dep, q_dep, q_dep))
    print(f"dependent.osim (joint angles as functions of 3 coordinates): from_osim {1e3 * build_dep:.1f} ms; lengths+moment arms "
          f"{1e6 * seconds / len(q_dep):.1f} us per posture ({1e9 * per_entry:.0f} ns per entry); inverse dynamics {1e6 * rnea / len(q_dep):.1f} us per state")  # fmt: skip
    summary["dependent.osim lengths+moment arms"] = (f"{1e9 * per_entry:.0f} ns/entry", "")
    summary["dependent.osim inverse dynamics"] = (f"{1e6 * rnea / len(q_dep):.1f} us/state", "")
    from hand_ocp import io
    from hand_ocp.kinematics import MarkerData

    names, X, rate, t0 = io.read_markers(REFERENCE.parent / "arm26_ik_markers.trc")
    trial = MarkerData(names, X, rate, t0)
    for mode in ("trajectory", "frame"):
        arm.markers_to_angles(trial, mode=mode)  # the first call builds the NLP
        seconds, _ = median_time(lambda mode=mode: arm.markers_to_angles(trial, mode=mode), repeats=3)
        print(f"arm26 marker IK, {len(X)} frames (TRC, 2 mm noise), {mode} mode: {1e3 * seconds:.0f} ms ({1e3 * seconds / len(X):.2f} ms/frame; OpenSim's IK tool: 0.51 ms/frame)")
        summary[f"arm26 marker IK, {mode} mode, 100 frames"] = (f"{1e3 * seconds:.0f} ms", "")
    return summary


if __name__ == "__main__":
    main()
