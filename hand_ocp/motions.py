"""Simulated motions of the thesis, with exact velocities and accelerations.

Each motion is a sum of sinusoids ``q_j(t) = A_j sin(w t + phi) + B_j``; ``q'`` and ``q''``
are its analytic derivatives, so no numerical differentiation enters the torques.
"""

from __future__ import annotations

import numpy as np

DEG = np.pi / 180.0

#: Eq 2.34: repetitive F/E of the MCP, PIP and DIP joints, (amplitude °, offset °);
#: q = A sin(2t + 5.5) + B.
EQ_2_34 = {"mcp_flex": (55.0, 45.0), "pip_flex": (55.0, 55.0), "dip_flex": (40.0, 40.0)}
EQ_2_34_OMEGA = 2.0  # rad/s
EQ_2_34_PHASE = 5.5  # rad

FINGERS = ("index", "middle", "ring", "little")


def sinusoid(joint_names, t, amplitudes, omega, phase=0.0):
    """Joint trajectories ``q_j = A_j sin(omega t + phase) + B_j``; other joints stay at 0.

    Parameters
    ----------
    joint_names : list of str
        Joint order of the model.
    t : array_like, shape (T,)
        Time, s.
    amplitudes : dict of str -> (float, float)
        ``{joint name: (A_j, B_j)}`` in radians.
    omega : float
        rad/s.
    phase : float
        rad.

    Returns
    -------
    q, v, a : numpy.ndarray, shape (T, nq)
        rad, rad/s, rad/s².
    """
    t = np.asarray(t, dtype=float)
    unknown = sorted(set(amplitudes) - set(joint_names))
    if unknown:
        raise ValueError(f"unknown joint(s) {unknown}; the model has {joint_names}")
    q = np.zeros((t.size, len(joint_names)))
    v, a = np.zeros_like(q), np.zeros_like(q)
    s, c = np.sin(omega * t + phase), np.cos(omega * t + phase)
    for name, (amp, offset) in amplitudes.items():
        j = joint_names.index(name)
        q[:, j] = amp * s + offset
        v[:, j] = amp * omega * c
        a[:, j] = -amp * omega**2 * s
    return q, v, a


def eq_2_34(joint_names, t, fingers=FINGERS):
    """The thesis' Eq 2.34 F/E motion applied to the MCP, PIP and DIP of ``fingers``.

    Note that its MCP reaches 100°, 10° beyond the index MCP range of motion (§3.2.2 B).
    """
    amplitudes = {
        f"{finger}_{dof}": (amp * DEG, offset * DEG) for finger in fingers for dof, (amp, offset) in EQ_2_34.items()
    }
    return sinusoid(joint_names, t, amplitudes, EQ_2_34_OMEGA, EQ_2_34_PHASE)
