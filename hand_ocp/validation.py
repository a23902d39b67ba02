"""Moment-arm validation (thesis §3.2.1 C, §3.3.1): Eq 3.17 sweeps, reference data, signs.

Reference data available to hand_ocp (``../shared/reference``, cited in the report):
Ketchum et al. (1978) FDP/FDS moment arms of the four fingers near neutral, and An et al.
(1979) normative tendon locations of the index finger (as used by Wu et al. 2008), whose
offsets from the joint axis give near-neutral moment arms. The cadaver curves the thesis
compares with (An et al. 1983, Smutz et al. 1998) are not available, so the similarity
coefficient ``s`` (Eq 3.18, :func:`hand_ocp.musculotendon_paths.similarity`) has no
measured curve to be computed against; the report says so rather than print a number.
"""

from __future__ import annotations

import numpy as np

from hand_ocp import motions

DEG = np.pi / 180.0

#: Eq 3.17 (q1..q5 thumb, q7-q8 index MCP): joint -> (amplitude °, offset °), q = A sin(2t) + B.
EQ_3_17 = {
    "thumb_cmc_abd": (20.0, 0.0),
    "thumb_cmc_flex": (10.0, 0.0),
    "thumb_mcp_abd": (20.0, 0.0),
    "thumb_mcp_flex": (30.0, 30.0),
    "thumb_ip_flex": (35.0, 25.0),
    "index_mcp_abd": (25.0, 25.0),
    "index_mcp_flex": (45.0, 45.0),
}

#: Ketchum et al. (1978) moment arms near neutral, m: (muscle, digit, joint) -> value.
KETCHUM_1978 = {
    (m, d, j): v * 1e-2
    for d, row in {
        "index": (0.65, 0.98, 0.83, 1.01, 1.21),
        "middle": (0.70, 1.07, 0.87, 1.16, 1.40),
        "ring": (0.68, 1.04, 0.85, 1.04, 1.30),
        "little": (0.60, 0.85, 0.74, 0.89, 0.98),
    }.items()
    for (m, j), v in zip((("FDP", "dip"), ("FDP", "pip"), ("FDS", "pip"), ("FDP", "mcp"), ("FDS", "mcp")), row)
}

#: An et al. (1979) index tendon offsets at the MCP (Wu et al. 2008 scale 19.74 mm), mean of
#: the proximal and distal points: tendon -> (flexion |y|, abduction |z|) moment arm, m.
_L = 0.01974
AN_1979_INDEX_MCP = {
    "FDP2": (0.5 * (0.559 + 0.386) * _L, 0.5 * (0.004 + 0.031) * _L),
    "FDS2": (0.5 * (0.589 + 0.477) * _L, 0.5 * (0.114 + 0.074) * _L),
    "EDC2": (0.5 * (0.483 + 0.421) * _L, 0.5 * (0.026 + 0.033) * _L),
    "LU1": (0.5 * (0.404 + 0.148) * _L, 0.5 * (0.441 + 0.370) * _L),
    "DI1-I": (0.5 * (0.262 + 0.033) * _L, 0.5 * (0.450 + 0.443) * _L),
    "PI1": (0.5 * (0.279 + 0.039) * _L, 0.5 * (0.442 + 0.461) * _L),
}

FIGURES = {
    "fig3_23_index_mcp": ("index_mcp_flex", "index_mcp_abd"),
    "fig3_24_thumb_cmc": ("thumb_cmc_flex", "thumb_cmc_abd"),
    "fig3_25_thumb_mcp_ip": ("thumb_mcp_flex", "thumb_mcp_abd", "thumb_ip_flex"),
}


def crossed_dofs(hand, path):
    """Names of the joints between the links of consecutive points of ``path``."""
    model = hand.pinocchio_model
    out = set()
    bodies = [pt.body for pt in path.points]
    for a, b in zip(bodies[:-1], bodies[1:]):
        sa = set(model.supports[model.frames[model.getFrameId(a)].parentJoint])
        sb = set(model.supports[model.frames[model.getFrameId(b)].parentJoint])
        out |= sa ^ sb
    return [model.names[j] for j in sorted(out) if j > 0]


def eq_3_17(hand, n=181):
    """The validation motion of Eq 3.17 over one period (t in [0, pi] s): (t, q, v, a).

    Joints of Eq 3.17 that the model does not have are left out (user models).
    """
    t = np.linspace(0.0, np.pi, n)
    amplitudes = {k: (a * DEG, b * DEG) for k, (a, b) in EQ_3_17.items() if k in hand.joint_names}
    return (t, *motions.sinusoid(hand.joint_names, t, amplitudes, 2.0))


def sign_table(hand):
    """Rows (path, role, DoF, J at neutral, J at mid-range) for every flexor/extensor F/E DoF crossed, m."""
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    J0, Jm = hand.moment_arms(np.zeros(hand.nq)), hand.moment_arms((lo + hi) / 2)
    rows = []
    for i, path in enumerate(hand.muscle_paths):
        if path.role == "intrinsic":
            continue
        for dof in crossed_dofs(hand, path):
            if dof.endswith("_flex"):
                j = hand.joint_names.index(dof)
                rows.append((path.name, path.role, dof, float(J0[i, j]), float(Jm[i, j])))
    return rows


def sign_table_markdown(hand):
    lines = [
        "| path | role | F/E DoF | J at neutral [mm] | J at mid-range [mm] | sign as expected |",
        "|---|---|---|---:|---:|---|",
    ]
    for name, role, dof, j0, jm in sign_table(hand):
        ok = (j0 > 0 and jm > 0) if role == "flexor" else (j0 < 0 and jm < 0)
        lines.append(f"| {name} | {role} | `{dof}` | {j0 * 1e3:+.2f} | {jm * 1e3:+.2f} | {'yes' if ok else 'NO'} |")
    return "\n".join(lines)


def reference_comparison(hand):
    """Near-neutral comparisons: list of (source, path, DoF, model m, reference m, ratio)."""
    J = hand.moment_arms(np.zeros(hand.nq))
    number = {"index": 2, "middle": 3, "ring": 4, "little": 5}
    rows = []
    for (muscle, digit, joint), ref in KETCHUM_1978.items():
        name, dof = f"{muscle}{number[digit]}", f"{digit}_{joint}_flex"
        if name not in hand.muscle_names or dof not in hand.joint_names:
            continue
        value = J[hand.muscle_names.index(name), hand.joint_names.index(dof)]
        rows.append(("Ketchum et al. 1978", name, dof, float(value), ref, float(value / ref)))
    for name, (flex, abd) in AN_1979_INDEX_MCP.items():
        if name not in hand.muscle_names or "index_mcp_flex" not in hand.joint_names:
            continue
        i = hand.muscle_names.index(name)
        for dof, ref in (("index_mcp_flex", flex), ("index_mcp_abd", abd)):
            value = abs(J[i, hand.joint_names.index(dof)])
            rows.append(("An et al. 1979 (index)", name, dof, float(value), ref, float(value / ref)))
    return rows


def sweep(hand, n=181):
    """Moment arms over Eq 3.17: dict with t, q (T, nq), J (T, n_paths, nq)."""
    t, q, _, _ = eq_3_17(hand, n)
    return {"t": t, "q": q, "J": hand.moment_arms(q)}


def report_markdown(hand, result=None):
    """The validation report as markdown text."""
    result = sweep(hand) if result is None else result
    out_of_range = hand.out_of_range(result["q"])
    lines = [
        "# Moment-arm validation of the default hand",
        "",
        "Generated by `hand-ocp validate`. Moment arms are `J = -dl_mt/dq` by exact automatic",
        "differentiation (Eq 3.13). Validation motion: Eq 3.17 as printed "
        + (f"(outside the model's range of motion for {', '.join(out_of_range)}; evaluated anyway)." if out_of_range else "."),
        "",
        "## Near-neutral magnitudes against reference data",
        "",
        "| source | path | DoF | hand_ocp [mm] | reference [mm] | ratio |",
        "|---|---|---|---:|---:|---:|",
    ]
    for src, name, dof, value, ref, ratio in reference_comparison(hand):
        lines.append(f"| {src} | {name} | `{dof}` | {value * 1e3:.2f} | {ref * 1e3:.2f} | {ratio:.2f} |")
    lines += [
        "",
        "The index FDP values at the MCP, PIP and DIP set the per-joint scale of the design",
        "(hand_ocp/muscle_design.py); every other Ketchum row is an independent check.",
        "",
        "## Similarity coefficient (Eq 3.18)",
        "",
        "No measured moment-arm curve over joint angle (An et al. 1983, Smutz et al. 1998) is",
        "available to hand_ocp, so `s` is not reported; `hand_ocp.musculotendon_paths.similarity`",
        "computes it for any curve a user supplies.",
        "",
        "## Moment arms over the Eq 3.17 sweep [mm]",
        "",
        "| DoF | path | at neutral | min | max |",
        "|---|---|---:|---:|---:|",
    ]
    J0 = hand.moment_arms(np.zeros(hand.nq))
    for dof in [d for d in EQ_3_17 if d in hand.joint_names]:
        j = hand.joint_names.index(dof)
        for i, path in enumerate(hand.muscle_paths):
            if dof in crossed_dofs(hand, path):
                curve = result["J"][:, i, j]
                lines.append(f"| `{dof}` | {path.name} | {J0[i, j] * 1e3:+.2f} | {curve.min() * 1e3:+.2f} | {curve.max() * 1e3:+.2f} |")
    lines += ["", "## Signs of flexor and extensor moment arms", "", sign_table_markdown(hand), ""]
    return "\n".join(lines)


def plot_figures(hand, result, out_dir):
    """Figures like Figs 3.23-3.25: moment arm of every crossing path against the joint angle."""
    from pathlib import Path

    from hand_ocp import plots

    plt = plots._plt()
    files = []
    for stem, dofs in FIGURES.items():
        dofs = [d for d in dofs if d in hand.joint_names]
        if not dofs:
            continue
        fig, axes = plt.subplots(1, len(dofs), figsize=(6 * len(dofs), 4.5), squeeze=False)
        for ax, dof in zip(axes[0], dofs):
            j = hand.joint_names.index(dof)
            angle = np.degrees(result["q"][:, j])
            order = np.argsort(angle)
            for i, path in enumerate(hand.muscle_paths):
                if dof in crossed_dofs(hand, path):
                    ax.plot(angle[order], result["J"][order, i, j] * 1e3, label=path.name)
            ax.set_xlabel(f"{dof} [°]")
            ax.set_ylabel("moment arm [mm]")
            ax.axhline(0, color="k", lw=0.5)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6, ncol=2)
        fig.suptitle(f"Moment arms over the Eq 3.17 motion (cf. thesis {stem.split('_')[0].replace('fig', 'Fig ')})")
        fig.tight_layout()
        files.append(plots.save(fig, Path(out_dir) / f"{stem}.png"))
    return files


def ketchum_table_markdown(hand):
    lines = ["| path | DoF | hand_ocp [mm] | Ketchum [mm] | ratio |", "|---|---|---:|---:|---:|"]
    for src, name, dof, value, ref, ratio in reference_comparison(hand):
        if src.startswith("Ketchum"):
            lines.append(f"| {name} | `{dof}` | {value * 1e3:.2f} | {ref * 1e3:.2f} | {ratio:.2f} |")
    return "\n".join(lines)


def _replace_between(text, name, body):
    begin, end = f"<!-- {name} begin -->\n", f"\n<!-- {name} end -->"
    head, rest = text.split(begin)
    return head + begin + body + end + rest.split(end)[1]


def update_docs(hand, path):
    """Regenerate the generated tables of ``docs/muscles.md`` in place (``make docs``)."""
    from pathlib import Path

    path = Path(path)
    text = _replace_between(path.read_text(), "sign table", sign_table_markdown(hand))
    text = _replace_between(text, "ketchum table", ketchum_table_markdown(hand))
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
    dyn = path.with_name("muscle_dynamics.md")
    tmp = dyn.with_name(dyn.name + ".tmp")
    tmp.write_text(muscle_dynamics_markdown(hand))
    tmp.replace(dyn)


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
        sweep = np.zeros((25, hand.nq))
        sweep[:, j] = np.linspace(lo[j], hi[j], 25)
        sweeps.append(sweep)
    single = hand.normalised_muscle_length(np.concatenate(sweeps))
    extra = np.concatenate([lo[None, :], hi[None, :], np.random.default_rng(seed).uniform(lo, hi, size=(n_random, hand.nq))])
    both = np.concatenate([single, hand.normalised_muscle_length(extra)])
    return {
        "names": list(hand.muscle_names),
        "rest": hand.normalised_muscle_length(hand.rest_posture),
        "single_min": single.min(axis=0),
        "single_max": single.max(axis=0),
        "all_min": both.min(axis=0),
        "all_max": both.max(axis=0),
    }


def operating_range_markdown(hand, result=None):
    """The Eq 3.29 report: per path l_m,o, l_t,o and the normalised length ranges."""
    r = operating_range(hand) if result is None else result
    hp = hand.hill_parameters
    lines = [
        "| path | l_m,o [mm] | l_t,o [mm] | at rest | single-DoF min | single-DoF max | in [0.5, 1.7] | all postures min | all postures max |",
        "|---|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for k, name in enumerate(r["names"]):
        ok = r["single_min"][k] >= 0.5 - 1e-9 and r["single_max"][k] <= 1.7 + 1e-9
        lines.append(
            f"| {name} | {hp.optimal_fiber_length[k] * 1e3:.1f} | {hp.tendon_slack_length[k] * 1e3:.1f} | {r['rest'][k]:.3f} | "
            f"{r['single_min'][k]:.2f} | {r['single_max'][k]:.2f} | {'yes' if ok else 'no'} | {r['all_min'][k]:.2f} | {r['all_max'][k]:.2f} |"
        )
    return "\n".join(lines)


def muscle_dynamics_markdown(hand):
    """``docs/muscle_dynamics.md``: Hill parameters, tendon slack lengths (Eq 3.28) and Eq 3.29."""
    from hand_ocp import Hand

    hp = hand.hill_parameters
    arm = Hand.upper_limb()
    thesis = {"FDS2": 318, "FDP2": 335, "EDC2": 381, "EIP": 215, "DI1-I": 10, "DI1-T": 35, "PI1": 28, "LU1": 37}
    lines = [
        "# hand_ocp model card: musculotendon dynamics (model 4)",
        "",
        "Generated by `make docs` (`hand_ocp.validation.muscle_dynamics_markdown`); a test keeps it current.",
        "",
        "Rigid-tendon Hill model with zero pennation, Eqs 3.19-3.27 (`hand_ocp/musculotendon_dynamics.py`):",
        "`F_mt = F_max (u f_l^ce f_v^ce + f_l^pe)`, `F_max = S PCSA` with S = "
        f"{hand.muscle_paths[0].hill['max_isometric_force'] / hand.muscle_paths[0].hill['pcsa'] / 1e4:.0f} N/cm² (Eq 3.22; the choice is explained in "
        "`hand_ocp/muscle_design.py`), `k_pe = 5`, `eps_m,o = 0.6` (Thelen 2003). Tendon slack lengths from the",
        "rest posture q = 0 (Task S1, all joints extended; Eq 3.28).",
        "",
        "## Tendon slack lengths of the index paths beside thesis Table 3.5",
        "",
        "In the 26-DoF hand the extrinsic paths start at the wrist, so their `l_t,o` lacks the forearm part",
        "(it can even be negative); the 33-DoF model gives the whole tendon.",
        "",
        "| path | l_t,o 26-DoF [mm] | l_t,o 33-DoF [mm] | thesis Table 3.5 [mm] |",
        "|---|---:|---:|---:|",
    ]
    for name, ref in thesis.items():
        i = hand.muscle_names.index(name)
        lines.append(f"| {name} | {hp.tendon_slack_length[i] * 1e3:.1f} | {arm.hill_parameters.tendon_slack_length[i] * 1e3:.1f} | {ref} |")
    lines += [
        "",
        "## Parameters and operating range of every path (Eq 3.29, 26-DoF hand)",
        "",
        "`single-DoF`: each DoF swept over its range of motion with the others at 0 (the thesis' check).",
        "`all postures` adds all DoFs at their lower and at their upper limits together and 2000 seeded",
        "random postures: composite extreme flexion takes the long flexors and the adductor below 0.5 --",
        "two-point pulley paths bowstring and the tendon is rigid, so their excursion exceeds the",
        "anatomical one; a natural grasp does not flex every joint to its limit with the wrist neutral.",
        "",
        operating_range_markdown(hand),
    ]
    from hand_ocp import demo

    scenario = demo.thesis_activation_scenario(hand)
    lines += [
        "",
        "## The thesis' activation scenario (Fig 3.30)",
        "",
        "Eq 3.17's `q8 = 45° sin 2t + 45°` at the index MCP, torque balance at the index MCP F/E only",
        "(the 8 index paths), 0-2π s at 50 Hz; `make demo` draws `fig3_30_index_mcp_activations.png`.",
        "",
        "| passive-torque sign | peak u flexors (FDS2, FDP2) | peak u extensors (EDC2, EIP) | required torque [N·m] | frames converged |",
        "|---|---|---|---|---|",
    ]
    for label, res in scenario["results"].items():
        pk = {n: res.u[:, res.muscle_names.index(n)].max() for n in ("FDS2", "FDP2", "EDC2", "EIP")}
        lines.append(
            f"| {label} | {pk['FDS2']:.2f}, {pk['FDP2']:.2f} | {pk['EDC2']:.2f}, {pk['EIP']:.2f} | "
            f"{res.tau.min():+.3f} to {res.tau.max():+.3f} | {int(res.success.sum())}/{len(res.t)} |"
        )
    lines += [
        "",
        "The thesis reports flexor activations up to about 0.1 while the finger flexes and extensor",
        "activations up to about 0.6 while it extends, and a muscle torque between -0.26 and 0.14 N·m.",
        "hand_ocp reproduces the pattern -- extensors well above flexors, flexors active while the",
        "finger flexes, extensors while it extends -- at lower activations: its forces come from",
        "S x PCSA with S = 96 N/cm², and its required torque range is smaller. With the thesis' literal",
        "sign (Eq 2.29b adds the stiffness torque the tissues apply) the extensors work harder, because",
        "the passive extension torque of a flexed MCP is then added to, instead of subtracted from, the",
        "demand; hand_ocp's default subtracts it (docs/model.md).",
        "",
        "## Sources of the parameters",
        "",
        "| path | F_max [N] | l_m,o [mm] | source |",
        "|---|---:|---:|---|",
    ]
    for k, p in enumerate(hand.muscle_paths):
        lines.append(f"| {p.name} | {hp.max_isometric_force[k]:.1f} | {hp.optimal_fiber_length[k] * 1e3:.1f} | {p.hill['source']} |")
    return "\n".join(lines) + "\n"
