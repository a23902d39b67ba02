"""Reserve actuators of activation estimation: one torque ``tau_r`` per balanced DoF, with
OpenSim's semantics available.

In :func:`hand_ocp.activation_estimation.estimate` a reserve costs ``W_r tau_r^2``. OpenSim's
Static Optimization uses ``CoordinateActuator`` reserves with an optimal force ``f``: the
control ``c = tau_r / f`` enters the cost as ``c^2``, so ``W_r = 1 / f^2`` (a reserve of
optimal force 1 N·m costs as much per N·m as one muscle at full activation). Both, and bounds
on ``tau_r``, can be set per DoF.
"""

from __future__ import annotations

import numpy as np


def settings(reserve_weight, reserve_optimal_force=None, reserve_bounds=None):
    """Canonical, hashable reserve settings: ``(default W, ((dof, W), ...), ((dof, lo, hi), ...))``.

    ``reserve_optimal_force`` (N·m, a number or ``{dof: f}``) is OpenSim's: a reserve actuator
    of optimal force ``f`` costs ``(tau_r / f)^2``, i.e. ``W = 1 / f^2``; it overrides
    ``reserve_weight`` (per (N·m)², a number or ``{dof: W}``) where both are given. DoFs not
    named keep the number given, or 1e6. ``reserve_bounds`` is ``{dof: (lo, hi)}`` in N·m.
    """
    def positive(value, name):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
        return float(value)

    default, per = 1e6, {}
    for given, to_w, name in ((reserve_weight, lambda w: w, "reserve_weight"), (reserve_optimal_force, lambda f: 1.0 / f**2, "reserve_optimal_force")):
        if given is None:
            continue
        if isinstance(given, dict):
            per.update({dof: to_w(positive(x, f"{name}[{dof!r}]")) for dof, x in given.items()})
        else:
            default = to_w(positive(given, name))
    bounds = []
    for dof, pair in (reserve_bounds or {}).items():
        lo, hi = (float(x) for x in pair)
        if not (lo <= hi) or np.isnan(lo) or np.isnan(hi):
            raise ValueError(f"reserve_bounds[{dof!r}] must be (lo, hi) with lo <= hi, N·m, got {pair!r}")
        bounds.append((dof, lo, hi))
    return default, tuple(sorted(per.items())), tuple(sorted(bounds))
