"""The model card lists every DoF in the order of the model."""

import re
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


def test_muscle_dynamics_doc_is_current(hand):
    from hand_ocp.reports import markdown

    assert (DOC.parent / "muscle_dynamics.md").read_text() == markdown.muscle_dynamics_markdown(hand), "run `make docs`"
