"""Lengths + the full moment-arm matrix J per frame: exact AD against the thesis' finite differences.

Run:  .venv/bin/python -m benchmarks.bench_moment_arms [--frames 1000]

Measured in one run on the default 26-DoF hand (47 paths):
* l_mt + J (47 x 26) per frame: CasADi VM, generated + compiled C (single call from Python),
  and compiled C in batch (``Function.map`` over all frames);
* the thesis' forward differences (Eq 3.15, delta = 1e-5 rad) and central differences built
  on the same compiled length function, in batch (nq + 1 and 2 nq length evaluations/frame);
* the error of those differences against AD, over random postures and next to a wrap onset.
Reference figure (not measured here): MuJoCo's analytic tendon Jacobian, about 30 µs per
frame for a 39-tendon, 23-DoF hand on this 2-core machine (from the issue), i.e. 33 ns per
tendon x DoF entry.
"""

from __future__ import annotations

import argparse

import numpy as np
from benchmarks._timing import median_time

from hand_ocp import Hand

MUJOCO_NS_PER_ENTRY = 30e3 / (39 * 23)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000)
    args = parser.parse_args(argv)
    n = args.frames
    hand = Hand.default()
    nq, npaths = hand.nq, hand.n_paths
    rng = np.random.default_rng(0)
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    Q = rng.uniform(lo, hi, size=(n, nq))
    Qt = Q.T.copy()

    vm = hand.lengths_and_moment_arms_fun()
    c = hand.lengths_and_moment_arms_fun(compiled=True)
    lengths_c = hand.musculotendon_length_fun(compiled=True)
    batch = c.map(n, "serial")
    delta = 1e-5
    E = np.eye(nq) * delta
    fwd_cols = np.concatenate([np.concatenate([Q[k][:, None] + E, Q[k][:, None]], axis=1) for k in range(n)], axis=1)
    cen_cols = np.concatenate([np.concatenate([Q[k][:, None] + E, Q[k][:, None] - E], axis=1) for k in range(n)], axis=1)
    fwd_map, cen_map = lengths_c.map(fwd_cols.shape[1], "serial"), lengths_c.map(cen_cols.shape[1], "serial")

    def forward():
        out = np.asarray(fwd_map(fwd_cols).full()).reshape(npaths, n, nq + 1)
        return -(out[:, :, :nq] - out[:, :, nq:]) / delta

    def central():
        out = np.asarray(cen_map(cen_cols).full()).reshape(npaths, n, 2 * nq)
        return -(out[:, :, :nq] - out[:, :, nq:]) / (2 * delta)

    m = min(n, 200)
    rows = {
        "CasADi VM, single call": median_time(lambda: [vm(Q[k]) for k in range(m)])[0] / m,
        "compiled C, single call": median_time(lambda: [c(Q[k]) for k in range(m)])[0] / m,
        f"compiled C, batch map({n})": median_time(lambda: batch(Qt))[0] / n,
        "forward differences (Eq 3.15) on compiled lengths, batch": median_time(forward)[0] / n,
        "central differences on compiled lengths, batch": median_time(central)[0] / n,
    }
    J_ad = np.asarray(batch(Qt)[1].full()).reshape(npaths, n, nq)
    err_fwd = np.abs(forward() - J_ad).max()
    err_cen = np.abs(central() - J_ad).max()

    # next to a wrap onset: EDC2 over the index MCP cylinder
    i, j = hand.path_names.index("EDC2"), hand.joint_names.index("index_mcp_flex")
    k = hand.obstacle_names.index([o for o in hand.obstacle_names if o.startswith("EDC2:")][0])
    w = hand.wrapping_fun()
    lo_t, hi_t = 0.0, 1.5
    for _ in range(60):
        mid = 0.5 * (lo_t + hi_t)
        qm = np.zeros(nq)
        qm[j] = mid
        lo_t, hi_t = (mid, hi_t) if float(w(qm)[k]) == 0 else (lo_t, mid)
    q_on = np.zeros(nq)
    q_on[j] = hi_t - 0.5 * delta  # forward step crosses the onset
    onset_fd = abs(hand.moment_arms_fd(q_on)[i, j] - hand.moment_arms(q_on)[i, j])

    print("# bench_moment_arms: l_mt + J (47 x 26) per frame, default hand")
    print(f"command: .venv/bin/python -m benchmarks.bench_moment_arms --frames {n}")
    print("| method | µs / frame |")
    print("|---|---:|")
    for name, sec in rows.items():
        print(f"| {name} | {sec * 1e6:.2f} |")
    ad = rows[f"compiled C, batch map({n})"]
    fd = rows["forward differences (Eq 3.15) on compiled lengths, batch"]
    ns_entry = ad * 1e9 / (npaths * nq)
    print(f"\nexact AD (batch) vs forward differences (batch): {fd / ad:.1f}x faster (target >= 10x)")
    print(f"compiled C batch: {ad * 1e6:.1f} µs/frame (target <= 20); {ns_entry:.1f} ns per path x DoF entry vs "
          f"MuJoCo {MUJOCO_NS_PER_ENTRY:.1f} ns: {MUJOCO_NS_PER_ENTRY / ns_entry:.1f}x (target >= 2x)")
    print(f"compiled C vs CasADi VM (single call): {rows['CasADi VM, single call'] / rows['compiled C, single call']:.1f}x")
    print(f"max |FD - AD| over {n} postures: forward {err_fwd:.2e} m, central {err_cen:.2e} m")
    print(f"forward difference across the EDC2 wrap onset at the index MCP ({np.degrees(hi_t):.2f}°): |FD - AD| = {onset_fd:.2e} m")
    return {
        "l_mt + J per frame, compiled C batch [µs]": (f"{ad * 1e6:.1f}", "<= 20"),
        "MuJoCo tendon Jacobian / hand_ocp, per path x DoF entry": (f"{MUJOCO_NS_PER_ENTRY / ns_entry:.1f}", ">= 2"),
        "forward differences (Eq 3.15) / exact AD, per frame": (f"{fd / ad:.1f}", ">= 10"),
        "compiled C / CasADi VM speed-up, single call": (f"{rows['CasADi VM, single call'] / rows['compiled C, single call']:.1f}", ""),
    }


if __name__ == "__main__":
    main()
