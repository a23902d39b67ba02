"""The model card lists every DoF in the order of the model."""

import re
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "model.md"


def test_dof_table_matches_model(hand):
    rows = re.findall(r"^\| (\d+) \| `([a-z_]+)` \|", DOC.read_text(), flags=re.M)
    assert [name for _, name in rows] == hand.joint_names
    assert [int(i) for i, _ in rows] == list(range(1, 27))
