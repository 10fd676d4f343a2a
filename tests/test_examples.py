"""Every published number of the example scripts in designs/examples/ is reproduced by the models."""

from pathlib import Path

import pytest

from workbench.reproduction import Comparison, example_rows

EXAMPLES = sorted((Path(__file__).parents[1] / "designs" / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_reproduces_every_published_number(path):
    rows = example_rows(path)
    assert rows
    failing = [row for row in rows if not row["ok"]]
    assert not failing, failing


def test_a_failing_row_without_a_note_says_so():
    row = Comparison("x", published=1.0, computed=1.2).row()
    assert not row["ok"] and "no explanation recorded" in row["note"]
    assert Comparison("y", published=2.0, computed=None).row()["note"].startswith("not computed")
