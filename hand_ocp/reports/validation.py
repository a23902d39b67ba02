"""Moment-arm and operating-range validation (thesis §3.2.1 C, §3.3.1): numbers, no text.

Reference data available to hand_ocp (:mod:`hand_ocp.model.tables`): Ketchum et al. (1978)
FDP/FDS moment arms of the four fingers near neutral; An et al. (1979) normative tendon
locations of the index finger (as used by Wu et al. 2008), whose offsets from the joint axis
give near-neutral moment arms; and An et al. (1983) Table 2, index tendon excursions over each
joint's range of motion (a mean moment arm over the range, measured on another set of hands
and by another method: tendon displacement, not coordinates). The moment-arm curves the thesis
compares with (An et al. 1983 figures, Smutz et al. 1998) are not available, so the
similarity coefficient ``s`` (Eq 3.18, :func:`hand_ocp.musculotendon_paths.similarity`) has no
measured curve to be computed against; the report says so rather than print a number. For the
thumb, only the functions Smutz et al. (1998) state are available: signs at the CMC, no magnitudes
(:func:`thumb_function_comparison`).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from hand_ocp import musculotendon_dynamics
from hand_ocp.model.muscle_design import INDEX_TABLE_TENDON, KETCHUM_INDEX_FDP
from hand_ocp.model.tables import AN_1979_INDEX, AN_1983_INDEX, KETCHUM_1978, SMUTZ_1998_MUSCLES, SMUTZ_1998_THUMB_CMC, SMUTZ_1998_THUMB_POTENTIALS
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


#: An et al. (1979) index rows the default geometry is built from (the index interossei's MCP
#: points, hand_ocp/model/muscle_design.py), so they cannot check it.
AN_INDEX_FITTED = frozenset({("mcp", "RI"), ("mcp", "UI")})
#: An et al. (1979) index tendons whose radial offsets at the MCP set the default geometry's
#: (``muscle_design.INDEX_TABLE_TENDON``): their MCP Ab/Ad rows are fits, their F/E rows checks.
AN_INDEX_RADIAL_FITTED = frozenset(INDEX_TABLE_TENDON.values())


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
        role = "fit" if (joint, tendon) in AN_INDEX_FITTED else "check"
        for name in AN_TENDON_PATHS[tendon]:
            add("An et al. 1979 (index, Wu et al. 2008)", name, f"index_{joint}_flex", flex, role)
            if joint == "mcp":
                add("An et al. 1979 (index, Wu et al. 2008)", name, "index_mcp_abd", abd, "fit" if tendon in AN_INDEX_RADIAL_FITTED else role)
    return rows


#: Paths of the default hand that follow each of An et al.'s (1983) index tendons.
AN_1983_TENDON_PATHS = {"FP": ("FDP2",), "FS": ("FDS2",), "EI": ("EIP",), "EC": ("EDC2",), "LU": ("LU1",), "RI": ("DI1-I", "DI1-T"), "UI": ("PI1",)}
#: Excursions within this ratio band count as matching (the issue's acceptance: +-25 %).
EXCURSION_BAND = (0.75, 1.25)


def excursion_comparison(hand):
    """Signed tendon excursions of the index paths against An et al. (1983) Table 2.

    Each joint is swept alone from 0 to An's mean range of motion (the other joints at 0) and
    the excursion ``l_mt(0) - l_mt(range)`` divided by the range: the mean moment arm over the
    range, m (flexion positive), the quantity An's excursion per 100 degrees measures. All rows
    are checks: An et al. (1983) set nothing in the default geometry.

    Returns
    -------
    list of dict
        ``source, path, dof, range`` (rad), ``model``, ``reference``, ``reference_sd`` (m),
        ``ratio``, ``sign_ok``, ``magnitude_ok`` (within :data:`EXCURSION_BAND`), ``role``.
    """
    names, joints = hand.path_names, hand.joint_names
    l0 = hand.musculotendon_length(np.zeros(hand.nq))
    rows = []
    for (joint, tendon), (rom, ref, sd) in AN_1983_INDEX.items():
        dof = f"index_{joint}_flex"
        if dof not in joints:
            continue
        q1 = np.zeros(hand.nq)
        q1[joints.index(dof)] = rom
        l1 = hand.musculotendon_length(q1)
        for name in AN_1983_TENDON_PATHS[tendon]:
            if name not in names:
                continue
            value = float(l0[names.index(name)] - l1[names.index(name)]) / rom
            ratio = value / ref
            rows.append({"source": "An et al. 1983 (index excursions)", "path": name, "dof": dof, "range": rom, "model": value, "reference": ref,
                         "reference_sd": sd, "ratio": ratio, "sign_ok": value * ref > 0,
                         "magnitude_ok": EXCURSION_BAND[0] <= ratio <= EXCURSION_BAND[1], "role": "check"})  # fmt: skip
    return rows


def thumb_function_comparison(hand):
    """Signs of the thumb muscles' CMC moment arms against Smutz et al.'s (1998) stated functions.

    Smutz et al. give each muscle's function (moment arm times its maximal force), not its
    per-head moment arms, so a muscle's moment arm here is the ``F_max``-weighted mean over
    its paths (the torque per newton of the whole muscle at equal activation). It is taken two
    ways, and the sign must be right in both: at q = 0, and as the mean over the DoF's range
    of motion (``(l_mt(lower) - l_mt(upper)) / (upper - lower)``, the DoF swept alone, the
    excursion slope Smutz et al. measured). All rows are ``role`` "fit": the default thumb's
    adduction offsets were chosen to these signs (``hand_ocp.model.muscle_design``).

    Returns
    -------
    list of dict
        ``source, path`` (the muscle), ``dof``, ``model`` (range mean, m), ``model_neutral``
        (at q = 0, m), ``reference`` (the stated sense, +1 flexion or palmar abduction, -1
        extension or adduction), ``range`` (rad), ``sign_ok``, ``role``.
    """
    joints = hand.joint_names
    per_path = [path.muscle for path in hand.muscle_paths]
    if not any(muscle in per_path and dof in joints for muscle, dof in SMUTZ_1998_THUMB_CMC):
        return []
    force = hand.hill_parameters.max_isometric_force
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    J0 = hand.moment_arms(np.zeros(hand.nq))
    rows = []
    for (muscle, dof), sense in SMUTZ_1998_THUMB_CMC.items():
        if muscle not in per_path or dof not in joints:
            continue
        j = joints.index(dof)
        w = force * np.array([m == muscle for m in per_path])
        q_lo, q_hi = np.zeros(hand.nq), np.zeros(hand.nq)
        q_lo[j], q_hi[j] = lo[j], hi[j]
        mean = (hand.musculotendon_length(q_lo) - hand.musculotendon_length(q_hi)) / (hi[j] - lo[j])
        value, neutral = float(w @ mean / w.sum()), float(w @ J0[:, j] / w.sum())
        rows.append({"source": "Smutz et al. 1998 (thumb functions)", "path": muscle, "dof": dof, "model": value, "model_neutral": neutral,
                     "reference": sense, "range": float(hi[j] - lo[j]), "sign_ok": value * sense > 0 and neutral * sense > 0, "role": "fit"})  # fmt: skip
    return rows


def thumb_potential_comparison(hand, moment_arms=None):
    """The thumb's summed moment potentials at q = 0 against Smutz et al.'s (1998) Figure 2.

    Per thumb CMC and MCP DoF and direction, ``sum_i max(0, +-J_ij F_max,i)`` over the paths of
    Smutz et al.'s eight muscles (:data:`~hand_ocp.model.tables.SMUTZ_1998_MUSCLES`): their
    moment arm times maximal force, summed, as their figure gives it (N·m). It is the
    unbalanced capacity bound of those muscles alone (no passive force, no DI1-T). All rows are
    ``role`` "fit": the default thumb's offsets were chosen to these sums
    (``hand_ocp.model.muscle_design``).

    Parameters
    ----------
    moment_arms : numpy.ndarray, shape (n_paths, nq), optional
        ``J`` at q = 0, m (default ``hand.moment_arms(0)``; a test passes finite differences).

    Returns
    -------
    list of dict
        ``source, path`` ("8 muscles"), ``dof``, ``sense`` (+1 flexion / abduction, -1
        extension / adduction), ``model``, ``reference`` (N·m), ``ratio``, ``sign_ok`` (the
        model produces the direction at all), ``magnitude_ok`` (within :data:`MAGNITUDE_BAND`),
        ``role``.
    """
    joints = hand.joint_names
    mask = np.array([path.muscle in SMUTZ_1998_MUSCLES for path in hand.muscle_paths])
    if not mask.any() or not any(dof in joints for dof, _ in SMUTZ_1998_THUMB_POTENTIALS):
        return []
    weights = hand.hill_parameters.max_isometric_force * mask
    J = hand.moment_arms(np.zeros(hand.nq)) if moment_arms is None else moment_arms
    rows = []
    for (dof, sense), ref in SMUTZ_1998_THUMB_POTENTIALS.items():
        if dof not in joints:
            continue
        value = float(np.sum(np.maximum(0.0, sense * J[:, joints.index(dof)] * weights)))
        ratio = value / ref
        rows.append({"source": "Smutz et al. 1998 (thumb, Fig 2)", "path": "8 muscles", "dof": dof, "sense": sense, "model": value, "reference": ref,
                     "ratio": ratio, "sign_ok": value > 0, "magnitude_ok": MAGNITUDE_BAND[0] <= ratio <= MAGNITUDE_BAND[1], "role": "fit"})  # fmt: skip
    return rows


def comparison_summary(rows):
    """Counts over the ``check`` rows: ``n``, ``sign_ok``, ``magnitude_ok`` (fractions 0-1)."""
    checks = [r for r in rows if r["role"] == "check"]
    n = len(checks)
    return {"n": n, "sign_ok": sum(r["sign_ok"] for r in checks) / n if n else float("nan"),
            "magnitude_ok": sum(r["magnitude_ok"] for r in checks) / n if n else float("nan")}  # fmt: skip


def joint_operating_range(hand, postures=()):
    """Eq 3.29 checked jointly: ``l_m / l_m,o`` of every path over the joint sample
    (:func:`hand_ocp.musculotendon_dynamics.joint_sample`: every DoF alone, all at their limits
    together, 10,000 seeded postures) and the given functional postures, with the reason of
    every exception.

    Parameters
    ----------
    postures : sequence of numpy.ndarray (nq,), optional
        Extra postures (e.g. :func:`hand_ocp.reports.postures.posture_angles`), rad.

    Returns
    -------
    list of dict
        Per path: ``name``, ``min``, ``max`` (of l_m / l_m,o), ``excursion`` m (max - min of
        l_mt), ``fibre_range`` m ((1.7 - 0.5) l_m,o), ``slack`` m (the l_t,o in use),
        ``slack_interval`` (m, m) that would keep Eq 3.29 (empty: lower > upper), ``ok``,
        ``reason`` ("" when ok) and ``shortest_q``, ``longest_q`` (nq,) rad, the sample postures
        where the path is shortest and longest.
    """
    model, hp = hand.pinocchio_model, hand.hill_parameters
    q = musculotendon_dynamics.joint_sample(model.lowerPositionLimit, model.upperPositionLimit)
    q = np.concatenate([q, np.reshape(postures, (-1, hand.nq))]) if len(postures) else q
    lengths = np.asarray(hand.musculotendon_length_fun(compiled=True).map(q.shape[0])(q.T).full()).T
    l_norm = (lengths - hp.tendon_slack_length) / hp.optimal_fiber_length
    low, high = musculotendon_dynamics.OPERATING_RANGE
    rest = hand.musculotendon_length(hand.rest_posture)
    J0 = hand.moment_arms(hand.rest_posture)
    rows = []
    for k, name in enumerate(hand.path_names):
        l_mo, excursion = hp.optimal_fiber_length[k], float(np.ptp(lengths[:, k]))
        interval = (float(lengths[:, k].max() - high * l_mo), float(lengths[:, k].min() - low * l_mo))
        ok = bool(l_norm[:, k].min() >= low - 1e-9 and l_norm[:, k].max() <= high + 1e-9)
        at = {"shortest": int(np.argmin(lengths[:, k])), "longest": int(np.argmax(lengths[:, k]))}
        if not ok:  # where it leaves the range: the DoFs it crosses (> 0.5 mm at q = 0), largest first
            crossed = [j for j in np.argsort(-np.abs(J0[k])) if abs(J0[k, j]) > 5e-4]
            where = {end: ", ".join(f"{hand.joint_names[j]} {np.degrees(q[i, j]):+.0f}°" for j in crossed[:4]) for end, i in at.items()}
            ends = f"shortest ({l_norm[:, k].min():.2f} l_m,o) at {where['shortest']}; longest ({l_norm[:, k].max():.2f}) at {where['longest']}"
        if ok:
            reason = ""
        elif interval[0] > interval[1]:
            arms = ", ".join(f"{abs(J0[k, j]) * 1e3:.0f} mm at {hand.joint_names[j]}" for j in crossed[:2])
            reason = (f"excursion {excursion * 1e3:.1f} mm over the joint range exceeds the fibre range {(high - low) * l_mo * 1e3:.1f} mm: "
                      f"no tendon slack length keeps Eq 3.29 (it crosses {len(crossed)} DoFs, {arms} at q = 0); {ends}")  # fmt: skip
        else:
            nearest = min(max(hp.tendon_slack_length[k], interval[0]), interval[1])
            at_rest = (rest[k] - nearest) / l_mo
            f_pe = float(ca.evalf(musculotendon_dynamics.passive_force_length(ca.DM(at_rest))))
            reason = (f"{ends}. Any l_t,o in [{interval[0] * 1e3:.1f}, {interval[1] * 1e3:.1f}] mm (now {hp.tendon_slack_length[k] * 1e3:.1f}) keeps "
                      f"Eq 3.29; the nearest puts the rest posture at {at_rest:.2f} l_m,o (passive force {f_pe:.2f} F_max)")  # fmt: skip
        rows.append({"name": name, "min": float(l_norm[:, k].min()), "max": float(l_norm[:, k].max()), "excursion": excursion,
                     "fibre_range": float((high - low) * l_mo), "slack": float(hp.tendon_slack_length[k]), "slack_interval": interval,
                     "ok": ok, "reason": reason, "shortest_q": q[at["shortest"]], "longest_q": q[at["longest"]]})  # fmt: skip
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


def comparison_lines(rows, unit=("mm", 1e3)):
    """Rows of :func:`reference_comparison`, :func:`excursion_comparison` or
    :func:`thumb_potential_comparison` as text, one per line, in ``unit`` (name, factor from SI)."""
    name, k = unit
    out = []
    for r in rows:
        over = f"  (mean over 0-{np.degrees(r['range']):.0f} deg)" if "range" in r else ""
        sense = {1: " +", -1: " -"}.get(r.get("sense"), "")
        out.append(f"{r['source']:<38} {r['path']:<9} {r['dof'] + sense:<18} {r['role']:<5} {r['model'] * k:+7.2f} {name}  ref {r['reference'] * k:+6.2f} {name}  "
                   f"ratio {r['ratio']:+.2f}{'' if r['sign_ok'] else '  WRONG SIGN'}{over}")
    return "\n".join(out)
