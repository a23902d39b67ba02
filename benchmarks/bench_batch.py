"""Whole studies: ``hand_ocp.batch`` on a LocalCluster with 1 and with 2 worker processes.

Run:  .venv/bin/python -m benchmarks.bench_batch [--trials 20] [--frames 500]

Trials: realistic whole-hand grasp-and-release motions written as motion files (the postures of
the thesis' tasks D2 and D3 alternately, reached by minimum-jerk ramps with the fastest joint
at 2-3 rad/s, 100 Hz, ``--frames`` frames each), the full pipeline per trial. Measured in one
run: wall time and throughput (frames/s) with 1 and 2 workers (a new cluster and output folder
each time, so no trial is skipped), and their ratio (target >= 1.6 on 2 cores).

Then the study as a user meets it, through the command line: the same trials with one of them
replaced by a malformed file, ``hand-ocp batch --workers 2`` killed (the command and its
cluster, SIGKILL to the process group) once half the trials have their completion record, and
run again: it must skip exactly the finished trials, run the others, report the broken trial
with its error, finish the other 19 and exit 2 (a trial failed).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hand_ocp import Hand, batch, io
from hand_ocp.reports import motions, postures


def write_trials(hand, folder, trials, frames):
    angles = postures.posture_angles(hand)
    targets = [angles["cylinder 80 mm (D2)"], angles["cylinder 40 mm (D3)"]]
    for k in range(trials):
        t, q, _v, _a = motions.grasp_task(hand.joint_names, targets[k % 2], peak_speed=2.0 + (k % 5) * 0.25, rate=100.0)
        idx = np.arange(frames) % t.size  # repeat the task to the requested length
        tt = np.arange(frames) / 100.0
        io.write_storage(Path(folder) / f"trial{k:02d}.mot", tt, {n: np.degrees(q[idx, j]) for j, n in enumerate(hand.joint_names)}, in_degrees=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--frames", type=int, default=500)
    args = parser.parse_args(argv)
    hand = Hand.default()
    print(f"# bench_batch: {args.trials} trials x {args.frames} frames, full pipeline per trial")
    summary, rates = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "in").mkdir()
        write_trials(hand, Path(tmp) / "in", args.trials, args.frames)
        for workers in (1, 2):
            start = time.perf_counter()
            rows = batch.run(Path(tmp) / "in", Path(tmp) / f"out{workers}", workers=workers)
            seconds = time.perf_counter() - start
            ok = sum(r["status"] == "ok" for r in rows)
            rates[workers] = args.trials * args.frames / seconds
            print(f"{workers} worker(s): {seconds:.1f} s for {ok}/{args.trials} trials, {rates[workers]:.0f} frames/s")
            summary[f"batch throughput, {workers} worker(s) [frames/s]"] = (f"{rates[workers]:.0f}", "")
        print(f"2 / 1 workers: {rates[2] / rates[1]:.2f}x (target >= 1.6)")
        summary["batch throughput, 2 / 1 workers"] = (f"{rates[2] / rates[1]:.2f}", ">= 1.6")
        summary.update(killed_and_rerun(Path(tmp), args.trials))
    return summary


def killed_and_rerun(tmp, trials, broken=7):
    """The command killed halfway and run again, one trial broken (see the module notes)."""
    study = tmp / "study"
    shutil.copytree(tmp / "in", study)
    (study / f"trial{broken:02d}.mot").write_text("broken\nendheader\ntime\tindex_mcp_flex\n0\tx\n")
    out = tmp / "out_killed"
    cmd = [sys.executable, "-m", "hand_ocp.cli", "batch", str(study), "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    while len(list(out.glob("*/done.json"))) < trials // 2 and proc.poll() is None:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {p.parent.name for p in out.glob("*/done.json")}
    start = time.perf_counter()
    rerun = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    status = dict(re.findall(r"^batch: \d+/\d+ (\S+): (\w+)", rerun.stderr, flags=re.M))
    skipped = {k for k, v in status.items() if v == "skipped"}
    ran = {k for k, v in status.items() if v == "ok"}
    failed = {k for k, v in status.items() if v == "failed"}
    expected = {f"trial{k:02d}" for k in range(trials)} - finished - {f"trial{broken:02d}"}
    error = next((line for line in rerun.stderr.splitlines() if f"trial{broken:02d}" in line and "Error" in line), "")
    rows = (out / "summary.csv").read_text().splitlines()[1:] if (out / "summary.csv").exists() else []
    right = skipped == finished and ran == expected and failed == {f"trial{broken:02d}"} and rerun.returncode == 2 and len(rows) == trials
    print(f"killed with {len(finished)}/{trials} trials finished; rerun in {seconds:.1f} s: {len(skipped)} skipped (the finished ones: {skipped == finished}), "
          f"{len(ran)} run (the unfinished good ones: {ran == expected}), failed {sorted(failed)}, exit code {rerun.returncode}, "
          f"{len(rows)} rows in summary.csv; the broken trial's error: {error.strip()[:160]}")  # fmt: skip
    verdict = f"{len(finished)} finished, {len(skipped)} skipped, {len(ran)} run, {len(failed)} failed, exit {rerun.returncode}"
    return {f"batch {trials} trials, killed halfway and rerun, one broken": (verdict + ("" if right else " (WRONG)"), "skips only the finished; 19 finish")}


if __name__ == "__main__":
    main()
