"""The thesis' simulated scenarios, computed on any hand: Eq 2.34 torques (§2.3.2), the
Eq 3.17 validation sweep (§3.2.1 C) and the index-MCP activation scenario (Fig 3.30)."""

from __future__ import annotations

import numpy as np

from hand_ocp.names import DEG, FINGERS
from hand_ocp.reports import motions
from hand_ocp.reports.reference import EQ_3_17


def eq_2_34_time(duration=10.0, rate=100.0):
    """Sample times of the demo motion, s (``duration`` s at ``rate`` Hz, both ends included)."""
    return np.linspace(0.0, duration, int(round(duration * rate)) + 1)


def skeletal_dynamics_report(hand, t=None):
    """Torques of the Eq 2.34 motion and the figures of thesis §2.3.2.

    Parameters
    ----------
    hand : Hand
        A 26-DoF hand.
    t : array_like, optional
        Sample times, s; default 0-10 s at 100 Hz.

    Returns
    -------
    dict
        ``t, q, v, a`` (T, nq); ``tau_link, tau_d, tau_s, tau_joint, tau_joint_thesis``
        (T, nq) N·m; ``link_ptp_mcp`` {finger: N·m}; ``link_ptp_middle`` {dof: N·m};
        ``damping_max_index`` {dof: N·m}; ``stiffness_index_mcp_90deg`` N·m.
    """
    t = eq_2_34_time() if t is None else np.asarray(t, dtype=float)
    q, v, a = motions.eq_2_34(hand.joint_names, t)
    names = hand.joint_names
    out = {"t": t, "q": q, "v": v, "a": a}
    out["tau_link"] = hand.inverse_dynamics(q, v, a)
    out["tau_d"] = hand.damping_torque(v)
    out["tau_s"] = hand.stiffness_torque(q)
    out["tau_joint"] = hand.joint_torque(q, v, a)
    out["tau_joint_thesis"] = hand.joint_torque(q, v, a, convention="thesis")
    col = {n: i for i, n in enumerate(names)}
    out["link_ptp_mcp"] = {f: float(np.ptp(out["tau_link"][:, col[f"{f}_mcp_flex"]])) for f in FINGERS}
    out["link_ptp_middle"] = {d: float(np.ptp(out["tau_link"][:, col[f"middle_{d}"]])) for d in motions.EQ_2_34}
    out["damping_max_index"] = {d: float(np.abs(out["tau_d"][:, col[f"index_{d}"]]).max()) for d in motions.EQ_2_34}
    q90 = np.zeros(hand.nq)
    q90[col["index_mcp_flex"]] = np.pi / 2
    out["stiffness_index_mcp_90deg"] = float(hand.stiffness_torque(q90)[col["index_mcp_flex"]])
    return out


def thesis_activation_scenario(hand, duration=np.pi, rate=50.0):
    """The thesis' activation scenario (§3.3.2, Fig 3.30): the index MCP alone through the MCP
    motion of Eq 2.34, ``q8 = 55° sin(2t + 5.5) + 45°`` (it flexes from 6° to 100°, extends to
    -10° and returns, one period in pi s; 100° is past the 90° range of motion, as in the
    thesis), the index muscles, torque balance at the index MCP F/E only; with hand_ocp's
    passive-torque sign and with the thesis' literal sign (Eq 2.29b as printed).
    """
    t = eq_2_34_time(duration, rate)
    amp, offset = motions.EQ_2_34["mcp_flex"]
    amplitudes = {"index_mcp_flex": (amp * DEG, offset * DEG)}
    q, v, a = motions.sinusoid(hand.joint_names, t, amplitudes, motions.EQ_2_34_OMEGA, motions.EQ_2_34_PHASE)
    results = {}
    for label, convention in (("passive sign of hand_ocp", "physical"), ("thesis' literal sign (Eq 2.29b)", "thesis")):
        results[label] = hand.estimate_activations(t, q, v, a, dofs=["index_mcp_flex"], convention=convention)
    return {"t": t, "q": q[:, hand.joint_names.index("index_mcp_flex")], "results": results}


def eq_3_17(hand, n=181):
    """The validation motion of Eq 3.17 over one period (t in [0, pi] s): (t, q, v, a).

    Joints of Eq 3.17 that the model does not have are left out (user models).
    """
    t = np.linspace(0.0, np.pi, n)
    amplitudes = {k: (a * DEG, b * DEG) for k, (a, b) in EQ_3_17.items() if k in hand.joint_names}
    return (t, *motions.sinusoid(hand.joint_names, t, amplitudes, 2.0))


def sweep(hand, n=181):
    """Moment arms with one DoF of Eq 3.17 at a time swept over its range of motion, the
    others at 0 (Eq 3.17 itself moves q7 and q8 together, to 90° flexion with 50° abduction,
    outside the range of motion).

    Returns
    -------
    dict of str -> dict
        Per swept DoF: ``q`` (n, nq) rad and ``J`` (n, n_paths, nq) m.
    """
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    out = {}
    for dof in (d for d in EQ_3_17 if d in hand.joint_names):
        j = hand.joint_names.index(dof)
        q = np.zeros((n, hand.nq))
        q[:, j] = np.linspace(lo[j], hi[j], n)
        out[dof] = {"q": q, "J": hand.moment_arms(q)}
    return out


def dof_table(hand):
    """Rows (index, name, label, lower °, upper °, passive, range source, passive torque) of the DoFs."""
    rows = []
    lower, upper = hand.limits
    for i, name in enumerate(hand.joint_names):
        dof = hand.dofs[i] if hand.dofs is not None else None
        rows.append({
            "q": i + 1,
            "name": name,
            "label": dof.label if dof else "",
            "lower_deg": float(np.degrees(lower[i])),
            "upper_deg": float(np.degrees(upper[i])),
            "passive": bool(dof.passive) if dof else False,
            "range_source": dof.limit_source if dof else "URDF",
            "passive_torque": hand.passive_parameters.sources[i],
        })  # fmt: skip
    return rows
