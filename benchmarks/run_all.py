"""Run every ``benchmarks/bench_*.py`` and write one markdown table of their key ratios.

Run:  .venv/bin/python benchmarks/run_all.py [--out benchmarks/RESULTS.md]   (``make bench``)

Each benchmark's full output is printed; the table collects what its ``main()`` returns:
``{metric: (value, target)}``, measured in this one run.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(HERE / "RESULTS.md"))
    args = parser.parse_args()
    rows = []
    for path in sorted(HERE.glob("bench_*.py")):
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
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
    out = Path(args.out)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(out)
    print("\n" + "\n".join(lines))


if __name__ == "__main__":
    main()
