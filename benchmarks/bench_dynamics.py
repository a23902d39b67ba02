"""Time one RNEA evaluation: CasADi VM, generated + compiled C, and numeric ``pin.rnea``.

Run:  .venv/bin/python -m benchmarks.bench_dynamics [--n 2000]

Prints median per-evaluation times and their ratios, measured in this run, for the
default 26-DoF hand and the 33-DoF upper limb. "single" = one call from Python per state
(includes Python/SWIG call overhead); "batch" = one ``Function.map(N)`` call over N states
(the per-state cost of the graph itself).
"""

from __future__ import annotations

import argparse

import numpy as np
from benchmarks._timing import median_time
import pinocchio as pin

from hand_ocp import Hand


def bench(hand, n, repeats=7):
    rng = np.random.default_rng(0)
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    Q = rng.uniform(lo, hi, size=(n, hand.nq))
    V, A = rng.normal(size=(2, n, hand.nq))
    model = hand.pinocchio_model
    data = model.createData()
    vm = hand.inverse_dynamics_fun()
    c = hand.inverse_dynamics_fun(compiled=True)
    vm_map, c_map = vm.map(n, "serial"), c.map(n, "serial")
    Qt, Vt, At = Q.T.copy(), V.T.copy(), A.T.copy()

    def loop(f):
        def run():
            for k in range(n):
                f(Q[k], V[k], A[k])

        return run

    rows = {
        "pin.rnea (numeric, single)": median_time(lambda: [pin.rnea(model, data, Q[k], V[k], A[k]) for k in range(n)], repeats)[0] / n,
        "CasADi VM (single)": median_time(loop(vm), repeats)[0] / n,
        "compiled C (single)": median_time(loop(c), repeats)[0] / n,
        "CasADi VM (batch map)": median_time(lambda: vm_map(Qt, Vt, At), repeats)[0] / n,
        "compiled C (batch map)": median_time(lambda: c_map(Qt, Vt, At), repeats)[0] / n,
    }
    # same numbers, checked once
    ref = np.array([pin.rnea(model, data, Q[k], V[k], A[k]) for k in range(n)])
    err = np.abs(np.asarray(c_map(Qt, Vt, At)).T - ref).max()
    return rows, err


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="states per timing")
    args = parser.parse_args(argv)
    print("# bench_dynamics: one RNEA evaluation")
    print(f"command: .venv/bin/python -m benchmarks.bench_dynamics --n {args.n}")
    summary = {}
    for label, hand in (("26-DoF hand", Hand.default()), ("33-DoF upper limb", Hand.upper_limb())):
        rows, err = bench(hand, args.n)
        base = rows["pin.rnea (numeric, single)"]
        print(f"\n## {label} (nq = {hand.nq}); max |compiled - pin.rnea| = {err:.1e} N·m")
        print("| method | µs / evaluation | ratio to pin.rnea |")
        print("|---|---:|---:|")
        for name, sec in rows.items():
            print(f"| {name} | {sec * 1e6:.2f} | {sec / base:.2f} |")
        ratio = rows["compiled C (batch map)"] / base
        print(f"\ncompiled symbolic RNEA (batch) / numeric pin.rnea = {ratio:.2f} (target <= 3)")
        summary[f"RNEA {label}: compiled C (batch) / pin.rnea"] = (f"{ratio:.2f}", "<= 3")
        summary[f"RNEA {label}: CasADi VM (batch) / pin.rnea"] = (f"{rows['CasADi VM (batch map)'] / base:.2f}", "")
    return summary


if __name__ == "__main__":
    main()
