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

from hand_ocp.model.muscle_design import KETCHUM_INDEX_FDP
from hand_ocp.model.tables import AN_1979_INDEX, KETCHUM_1978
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


#: Paths of the default hand that follow each of An et al.'s (1979) index tendons.
AN_TENDON_PATHS = {"FP": ("FDP2",), "FS": ("FDS2",), "LE": ("EDC2", "EIP"), "ES": ("EDC2", "EIP"), "LU": ("LU1",), "RB": ("LU1",), "RI": ("DI1-I",), "UI": ("PI1",)}
#: Magnitudes within this ratio band count as matching (the issue's acceptance: +-30 %).
MAGNITUDE_BAND = (1 / 1.3, 1.3)


def _fitted_by_ketchum(muscle, digit, joint):
    """Whether the default geometry was fitted to this Ketchum row (the index FDP sets the
    per-level scale of hand_ocp/model/muscle_design.py), so it cannot check it."""
    return muscle == "FDP" and digit == "index" and joint.upper() in KETCHUM_INDEX_FDP


def reference_comparison(hand):
    """Signed near-neutral comparisons with every reference value available.

    Returns
    -------
    list of dict
        ``source, path, dof, model, reference`` (m, signed: flexion and radial abduction
        positive), ``ratio`` (model / reference), ``sign_ok``, ``magnitude_ok`` (ratio within
        :data:`MAGNITUDE_BAND`) and ``role``: ``"fit"`` where the reference set the geometry,
        ``"check"`` where it is independent of it.
    """
    J = hand.moment_arms(np.zeros(hand.nq))
    names, joints = hand.path_names, hand.joint_names
    rows = []

    def add(source, name, dof, ref, role):
        if name in names and dof in joints:
            value = float(J[names.index(name), joints.index(dof)])
            ratio = value / ref
            rows.append({"source": source, "path": name, "dof": dof, "model": value, "reference": ref, "ratio": ratio,
                         "sign_ok": value * ref > 0, "magnitude_ok": MAGNITUDE_BAND[0] <= ratio <= MAGNITUDE_BAND[1], "role": role})  # fmt: skip

    for (muscle, digit, joint), ref in KETCHUM_1978.items():
        role = "fit" if _fitted_by_ketchum(muscle, digit, joint) else "check"
        add("Ketchum et al. 1978", f"{muscle}{DIGIT_NUMBER[digit]}", f"{digit}_{joint}_flex", ref, role)
    for (joint, tendon), (flex, abd) in AN_1979_INDEX.items():
        for name in AN_TENDON_PATHS[tendon]:
            add("An et al. 1979 (index, Wu et al. 2008)", name, f"index_{joint}_flex", flex, "check")
            if joint == "mcp":
                add("An et al. 1979 (index, Wu et al. 2008)", name, "index_mcp_abd", abd, "check")
    return rows


def comparison_summary(rows):
    """Counts over the ``check`` rows: ``n``, ``sign_ok``, ``magnitude_ok`` (fractions 0-1)."""
    checks = [r for r in rows if r["role"] == "check"]
    n = len(checks)
    return {"n": n, "sign_ok": sum(r["sign_ok"] for r in checks) / n if n else float("nan"),
            "magnitude_ok": sum(r["magnitude_ok"] for r in checks) / n if n else float("nan")}  # fmt: skip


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
