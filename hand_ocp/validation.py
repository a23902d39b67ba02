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
    """The validation motion of Eq 3.17 over one period (t in [0, pi] s): (t, q, v, a)."""
    t = np.linspace(0.0, np.pi, n)
    amplitudes = {k: (a * DEG, b * DEG) for k, (a, b) in EQ_3_17.items()}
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
        value = J[hand.muscle_names.index(name), hand.joint_names.index(dof)]
        rows.append(("Ketchum et al. 1978", name, dof, float(value), ref, float(value / ref)))
    for name, (flex, abd) in AN_1979_INDEX_MCP.items():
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
    for dof in EQ_3_17:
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
