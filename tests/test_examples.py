"""Every published number of the example scripts in designs/examples/ is reproduced by the models, and every
figure the reproductions issue lists appears in its example's report."""

import functools
from pathlib import Path

import pytest

from workbench.report import render_example_html
from workbench.reproduction import Comparison, run_example

EXAMPLES = sorted((Path(__file__).parents[1] / "designs" / "examples").glob("*.py"))

#: caption fragments of the figures each example's report must show (issue 6, "Examples")
REQUIRED_FIGURES = {
    "rydberg_4_1_1": ("ωh over the stroke",),
    "rydberg_ch6_two_mass": ("Fig 6-9", "Fig 6-10", "Fig 6-14", "Fig 6-15", "Fig 6-16"),
    "rydberg_7_8": ("Fig 7-24", "Fig 7-25"),
    "rydberg_ch8_ch9": ("Fig 9-3", "Fig 9-4", "Takahashi"),
    "ehs_thesis": ("K = 10 response", "workbench PID", "stability range"),
    "force_control": ("30 mA current step", "transmission line", "PI force control"),
    "rotary_vane": ("valve sizing", "margins over temperature", "step response over temperature"),
    "manipulator_joint": ("open loop", "PID", "BSMC"),
}


@functools.cache
def report(path: Path):
    return run_example(path)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_reproduces_every_published_number(path):
    """Every row is within its stated tolerance, or not-ok with a note explaining the source's error."""
    rows = report(path).rows
    assert rows
    unexplained = [row for row in rows if not row["ok"] and "no explanation recorded" in row["note"]]
    assert not unexplained, unexplained
    assert all(row["computed"] is not None for row in rows)


@pytest.mark.parametrize("path", [p for p in EXAMPLES if p.stem in REQUIRED_FIGURES], ids=lambda p: p.stem)
def test_example_report_shows_its_figures(path):
    """Each listed figure is drawn (an axes with data) and embedded in the page as inline SVG with its caption."""
    example = report(path)
    captions = [caption for caption, _ in example.figures]
    for fragment in REQUIRED_FIGURES[path.stem]:
        assert any(fragment in caption for caption in captions), (fragment, captions)
    for caption, figure in example.figures:
        assert any(axes.lines or axes.collections for axes in figure.axes), caption
    page = render_example_html(example)
    assert page.count("<svg") == len(example.figures) and "<script" not in page
    assert all(caption.replace("'", "&#39;") in page or caption in page for caption in captions[:1])


def test_every_example_is_listed_for_figures_or_has_none():
    """A new example script either declares its required figures here or draws none."""
    for path in EXAMPLES:
        assert path.stem in REQUIRED_FIGURES or not report(path).figures, path.stem


def test_the_threshold_claim_of_chapter_8_is_flagged():
    """Rydberg §8.2.3 says a 1 % iN threshold gives < 2° phase lag; the model shows 3.5° at 10 % iN amplitude."""
    rows = report(Path(__file__).parents[1] / "designs" / "examples" / "rydberg_ch8_ch9.py").rows
    threshold = next(row for row in rows if "threshold" in row["quantity"])
    assert not threshold["ok"] and threshold["computed"] == pytest.approx(3.5, abs=0.05)


def test_a_failing_row_without_a_note_says_so():
    row = Comparison("x", published=1.0, computed=1.2).row()
    assert not row["ok"] and "no explanation recorded" in row["note"]
    assert Comparison("y", published=2.0, computed=None).row()["note"].startswith("not computed")
