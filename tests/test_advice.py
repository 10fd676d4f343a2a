"""Ways forward for a failing design: every remedy re-tuned and certified (workbench.advice)."""

import dataclasses
from pathlib import Path

import pytest

from workbench.advice import _structures, advise
from workbench.design import load_design
from workbench.run import run_design

DESIGNS = Path(__file__).parents[1] / "designs"


@pytest.fixture(scope="module")
def appendix1():
    return load_design(DESIGNS / "rydberg_appendix1.toml")


@pytest.fixture(scope="module")
def remedies(appendix1):
    return {remedy.change: remedy for remedy in advise(appendix1, appendix1.controller, _point(appendix1))}


def _point(design):
    return design.problem().scenarios[0].point


def test_appendix1_gets_the_books_path(remedies):
    """P control fails the 5e6 N/m stiffness at 6 dB; a stabilizing feedback (the book's §7 path) and a stiffer
    hydraulic spring pass, re-tuned."""
    passing = {change for change, remedy in remedies.items() if remedy.passed}
    assert any(change.startswith("add dynamic pressure feedback") for change in passing)
    assert "add acceleration feedback" in passing and "bulk modulus ×1.5 (de-aerated oil, stiffer lines)" in passing


def test_halving_the_leakage_alone_does_not_help(remedies):
    """S = K_v·A_p²/K_ce with K_v ∝ δ_h ∝ K_ce at a fixed gain margin: halving K_c0 leaves the stiffness where it
    was (4.0e6 N/m), so the remedy is reported as still failing, with its certified value."""
    remedy = remedies["valve centre leakage K_c0 ×0.5"]
    stiffness = next(v for v in remedy.verdicts if v.kind == "static_stiffness")
    assert not remedy.passed and remedy.still_failing == ("static_stiffness @ x = 0.5 m",)
    assert stiffness.value == pytest.approx(4.0e6, rel=0.02)


def test_a_passing_remedy_passes_when_certified_afresh(appendix1, remedies):
    """Attack the verdict: the acceleration-feedback remedy's tuned gains, put into a fresh copy of the changed
    design, meet every hard spec by the design's own certificate."""
    remedy = remedies["add acceleration feedback"]
    structure = next(c for change, c in _structures(appendix1, appendix1.controller, _point(appendix1))
                     if change == "add acceleration feedback")
    design = dataclasses.replace(appendix1, controller=structure.with_values(remedy.values))
    verdicts = design.problem().certify(design.controller)
    assert all(v.passed for v in verdicts if v.hard)


def test_advice_reaches_the_results_only_for_a_failing_design():
    failing = run_design(load_design(DESIGNS / "rydberg_appendix1.toml"), tune=False)
    assert failing["advice"]["failed"] == ["static_stiffness @ x = 0.5 m"]
    assert any(r["passed"] for r in failing["advice"]["remedies"])
    assert run_design(load_design(DESIGNS / "rydberg_appendix1.toml"), tune=False, advice=False)["advice"] is None
    passing = run_design(load_design(DESIGNS / "rydberg_appendix1_pressure_feedback.toml"), tune=True)
    assert passing["passed"] and passing["advice"] is None
