"""Run every ``benchmarks/bench_*.py`` and write one markdown table of their key ratios.

Run:  .venv/bin/python -m benchmarks.run_all [--out benchmarks/RESULTS.md]   (``make bench``)

Each benchmark's full output is printed; the table collects what its ``main()`` returns:
``{metric: (value, target)}``, measured in this one run.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import time
from pathlib import Path

from hand_ocp.io import write_text

HERE = Path(__file__).resolve().parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(HERE / "RESULTS.md"))
    args = parser.parse_args()
    rows = []
    for path in sorted(HERE.glob("bench_*.py")):
        module = importlib.import_module(f"benchmarks.{path.stem}")
        print(f"\n===== {path.name} =====")
        summary = module.main([]) or {}
        rows += [(path.name, metric, value, target) for metric, (value, target) in summary.items()]
    lines = [
        "# hand_ocp benchmark summary",
        "",
        f"Measured by `make bench` on {time.strftime('%Y-%m-%d')}, {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}.",
        "Each value comes from one run of the named script; its full output has the absolute times.",
        "",
        "| benchmark | metric | value | target |",
        "|---|---|---:|---|",
    ]
    lines += [f"| {b} | {m} | {v} | {t} |" for b, m, v, t in rows]
    write_text(args.out, "\n".join(lines) + "\n")
    print("\n" + "\n".join(lines))


if __name__ == "__main__":
    main()
