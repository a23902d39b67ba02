"""Moment-arm and operating-range validation (thesis §3.2.1 C, §3.3.1): numbers, no text.

Reference data available to hand_ocp (:mod:`hand_ocp.model.tables`): Ketchum et al. (1978)
FDP/FDS moment arms of the four fingers near neutral, and An et al. (1979) normative tendon
locations of the index finger (as used by Wu et al. 2008), whose offsets from the joint axis
give near-neutral moment arms. The cadaver curves the thesis compares with (An et al. 1983,
Smutz et al. 1998) are not available, so the similarity coefficient ``s`` (Eq 3.18,
:func:`hand_ocp.musculotendon_paths.similarity`) has no measured curve to be computed
against; the report says so rather than print a number.
"""

from __future__ import annotations

import numpy as np

from hand_ocp.model.tables import AN_1979_INDEX_MCP, KETCHUM_1978
from hand_ocp.musculotendon_paths import crossed_joints
from hand_ocp.names import DIGIT_NUMBER


def sign_table(hand):
    """Rows (path, role, DoF, J at neutral, J at mid-range) for every flexor/extensor F/E DoF crossed, m."""
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    J0, Jm = hand.moment_arms(np.zeros(hand.nq)), hand.moment_arms((lo + hi) / 2)
    rows = []
    for i, path in enumerate(hand.muscle_paths):
        if path.role == "intrinsic":
            continue
        for dof in crossed_joints(hand.pinocchio_model, path):
            if dof.endswith("_flex"):
                j = hand.joint_names.index(dof)
                rows.append((path.name, path.role, dof, float(J0[i, j]), float(Jm[i, j])))
    return rows


def reference_comparison(hand):
    """Near-neutral comparisons: list of (source, path, DoF, model m, reference m, ratio)."""
    J = hand.moment_arms(np.zeros(hand.nq))
    names, joints = hand.path_names, hand.joint_names
    rows = []
    for (muscle, digit, joint), ref in KETCHUM_1978.items():
        name, dof = f"{muscle}{DIGIT_NUMBER[digit]}", f"{digit}_{joint}_flex"
        if name not in names or dof not in joints:
            continue
        value = J[names.index(name), joints.index(dof)]
        rows.append(("Ketchum et al. 1978", name, dof, float(value), ref, float(value / ref)))
    for name, (flex, abd) in AN_1979_INDEX_MCP.items():
        if name not in names or "index_mcp_flex" not in joints:
            continue
        i = names.index(name)
        for dof, ref in (("index_mcp_flex", flex), ("index_mcp_abd", abd)):
            value = abs(J[i, joints.index(dof)])
            rows.append(("An et al. 1979 (index)", name, dof, float(value), ref, float(value / ref)))
    return rows


def operating_range(hand, n_random=2000, seed=0):
    """Normalised muscle lengths ``l_m / l_m,o`` over the range of motion (Eq 3.29).

    Two sets of postures: ``single`` sweeps each DoF alone over its range with the others at
    0 (the thesis' check, one joint motion at a time); ``all`` adds every DoF at its lower
    and at its upper limit together and ``n_random`` seeded uniform postures within the limits.

    Returns
    -------
    dict
        ``names``, ``rest`` (n,), ``single_min``, ``single_max``, ``all_min``, ``all_max``.
    """
    model = hand.pinocchio_model
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    sweeps = []
    for j in range(hand.nq):
        one = np.zeros((25, hand.nq))
        one[:, j] = np.linspace(lo[j], hi[j], 25)
        sweeps.append(one)
    single = hand.normalised_muscle_length(np.concatenate(sweeps))
    extra = np.concatenate([lo[None, :], hi[None, :], np.random.default_rng(seed).uniform(lo, hi, size=(n_random, hand.nq))])
    both = np.concatenate([single, hand.normalised_muscle_length(extra)])
    return {
        "names": hand.path_names,
        "rest": hand.normalised_muscle_length(hand.rest_posture),
        "single_min": single.min(axis=0),
        "single_max": single.max(axis=0),
        "all_min": both.min(axis=0),
        "all_max": both.max(axis=0),
    }
