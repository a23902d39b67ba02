"""The model card lists every DoF in the order of the model."""

import re

import numpy as np
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "model.md"


def test_dof_table_matches_model(hand):
    rows = re.findall(r"^\| (\d+) \| `([a-z_]+)` \|", DOC.read_text(), flags=re.M)
    assert [name for _, name in rows] == hand.joint_names
    assert [int(i) for i, _ in rows] == list(range(1, 27))


def test_sign_table_in_docs_is_current(hand):
    from hand_ocp.reports import markdown

    text = (DOC.parent / "muscles.md").read_text()
    table = text.split("<!-- sign table begin -->\n")[1].split("\n<!-- sign table end -->")[0]
    assert table == markdown.sign_table_markdown(hand), "docs/muscles.md is stale: run `make docs`"
    assert "| NO |" not in table
    ketchum = text.split("<!-- ketchum table begin -->\n")[1].split("\n<!-- ketchum table end -->")[0]
    assert ketchum == markdown.ketchum_table_markdown(hand), "docs/muscles.md is stale: run `make docs`"
    excursions = text.split("<!-- excursion table begin -->\n")[1].split("\n<!-- excursion table end -->")[0]
    assert excursions == markdown.excursion_table_markdown(hand), "docs/muscles.md is stale: run `make docs`"
    thumb = text.split("<!-- thumb function table begin -->\n")[1].split("\n<!-- thumb function table end -->")[0]
    assert thumb == markdown.thumb_function_table_markdown(hand), "docs/muscles.md is stale: run `make docs`"
    potential = text.split("<!-- thumb potential table begin -->\n")[1].split("\n<!-- thumb potential table end -->")[0]
    assert potential == markdown.thumb_potential_table_markdown(hand), "docs/muscles.md is stale: run `make docs`"


def test_muscle_dynamics_doc_is_current(hand):
    from hand_ocp.reports import markdown

    assert (DOC.parent / "muscle_dynamics.md").read_text() == markdown.muscle_dynamics_markdown(hand), "run `make docs`"


def test_fig_3_30_pattern_of_the_thesis(hand):
    """The thesis' qualitative finding (§3.3.2): flexors work while the finger flexes, extensors
    while it extends, extensors harder. Checked on the scenario the model card reports."""
    from hand_ocp.reports import scenarios

    scenario = scenarios.thesis_activation_scenario(hand)
    v = np.gradient(scenario["q"], scenario["t"])
    res = scenario["results"]["passive sign of hand_ocp"]
    flex = res.u[:, [res.path_names.index(n) for n in ("FDS2", "FDP2")]].mean(axis=1)
    ext = res.u[:, [res.path_names.index(n) for n in ("EDC2", "EIP")]].mean(axis=1)
    assert flex[v > 0].mean() > 2 * ext[v > 0].mean()
    assert ext[v < 0].mean() > 2 * flex[v < 0].mean()
    assert ext.max() > flex.max()
