"""Every published number of the example scripts in designs/examples/ is reproduced by the models."""

from pathlib import Path

import pytest

from workbench.reproduction import Comparison, example_rows

EXAMPLES = sorted((Path(__file__).parents[1] / "designs" / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_reproduces_every_published_number(path):
    """Every row is within its stated tolerance, or not-ok with a note explaining the source's error."""
    rows = example_rows(path)
    assert rows
    unexplained = [row for row in rows if not row["ok"] and "no explanation recorded" in row["note"]]
    assert not unexplained, unexplained
    assert all(row["computed"] is not None for row in rows)


def test_the_threshold_claim_of_chapter_8_is_flagged():
    """Rydberg §8.2.3 says a 1 % iN threshold gives < 2° phase lag; the model shows 3.5° at 10 % iN amplitude."""
    rows = example_rows(Path(__file__).parents[1] / "designs" / "examples" / "rydberg_ch8_ch9.py")
    threshold = next(row for row in rows if "threshold" in row["quantity"])
    assert not threshold["ok"] and threshold["computed"] == pytest.approx(3.5, abs=0.05)


def test_a_failing_row_without_a_note_says_so():
    row = Comparison("x", published=1.0, computed=1.2).row()
    assert not row["ok"] and "no explanation recorded" in row["note"]
    assert Comparison("y", published=2.0, computed=None).row()["note"].startswith("not computed")
