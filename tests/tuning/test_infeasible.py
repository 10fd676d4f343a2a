"""Infeasible spec sets: the compromise keeps the hard stability margins and reaches the edge, or the result says
plainly that no compromise keeps them. Every assertion reads the certified verdicts, never the proxies."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from workbench.controllers import PID, ServoController
from workbench.design import load_design
from workbench.specs import GainMarginSpec, PhaseMarginSpec
from workbench.tuning import CasadiTuner, Scenario, TuningProblem, TuningResult
from workbench.tuning.casadi_tuner import ACTIVE_TOLERANCE, SAFETY

DESIGNS = Path(__file__).parents[2] / "designs"

#: a neighbour must beat the compromise's worst violated normalized value by this much to count (the edge search
#: stops within 1 %, EDGE_TOLERANCE, and the neighbours are on a coarse stencil)
EDGE_SLACK = 0.02


def keeps_margins(verdicts) -> bool:
    """Closed-loop stability and every hard stability-margin spec certified met."""
    return all(v.passed for v in verdicts if v.hard and (v.kind in SAFETY or v.kind == "closed_loop_stable"))


def assert_truthful(result: TuningResult) -> None:
    """The message and the flags say what the certificate shows."""
    assert result.success == all(v.passed for v in result.verdicts if v.hard)
    assert result.stable_compromise == keeps_margins(result.verdicts)
    claims = "best compromise keeps the stability margins" in result.message
    assert claims == (not result.success and keeps_margins(result.verdicts))
    assert ("no compromise keeps the stability margins" in result.message) == (not keeps_margins(result.verdicts))
    failed = {f"{v.kind} @ {v.scenario}" for v in result.verdicts if v.hard and not v.passed}
    assert failed <= set(result.conflicting)
    for name in failed:
        assert name in result.message


def with_limit(problem: TuningProblem, kind: str, limit: float) -> TuningProblem:
    return replace(problem, specs=tuple(replace(s, limit=limit) if s.kind == kind else s for s in problem.specs))


def better_neighbours(problem: TuningProblem, result: TuningResult, spread: float = 0.2, count: int = 7) -> list:
    """Designs on a log grid of ±``spread`` around the compromise in every tunable parameter whose certificate keeps
    every hard spec the compromise keeps and beats its worst violated normalized value by more than EDGE_SLACK."""
    violated = {v.kind for v in result.verdicts if v.hard and not v.passed}
    worst = max(v.normalized for v in result.verdicts if v.kind in violated)
    names = [p.name for p in problem.controller.parameters if p.tunable]
    axes = [result.values[name] * np.exp(np.linspace(-spread, spread, count)) for name in names]
    found = []
    for point in np.array(np.meshgrid(*axes)).reshape(len(names), -1).T:
        verdicts = problem.certify(problem.controller.with_values(dict(zip(names, point))))
        if (all(v.passed for v in verdicts if v.hard and v.kind not in violated)
                and max(v.normalized for v in verdicts if v.kind in violated) < worst * (1 - EDGE_SLACK)):
            found.append(dict(zip(names, point)))
    return found


def test_appendix1_compromise_is_the_books_design():
    """designs/rydberg_appendix1.toml (the README's main job): P control cannot give both Am ≥ 6 dB and 5e6 N/m;
    the compromise sits on the margin, Am = 6.0 dB, with Kv ≈ 12 1/s and Sc ≈ 4.0e6 N/m (Appendix 1, slide c2)."""
    problem = load_design(DESIGNS / "rydberg_appendix1.toml").problem()
    result = CasadiTuner().tune(problem)
    assert_truthful(result)
    assert not result.success and result.stable_compromise
    assert result.worst("gain_margin").value == pytest.approx(6.0, abs=0.01)
    assert result.worst("static_stiffness").value == pytest.approx(4.0e6, rel=0.01)
    analysis = problem.evidences(problem.controller.with_values(result.values))[0].analysis
    assert analysis.K_v == pytest.approx(12.0, rel=0.01)
    assert result.limited_by == ("gain_margin @ x = 0.5 m",)
    assert result.conflicting == ("static_stiffness @ x = 0.5 m", "gain_margin @ x = 0.5 m")
    assert "infeasible" in result.message


UNREACHABLE = [
    ("rydberg_appendix1_pressure_feedback", "bandwidth_min", 200.0),
    ("rydberg_appendix1_pressure_feedback", "static_stiffness", 2e8),
    ("rydberg_appendix1_acceleration_feedback", "bandwidth_min", 200.0),
    ("rydberg_appendix1_acceleration_feedback", "static_stiffness", 2e8),
]


@pytest.fixture(scope="module", params=UNREACHABLE, ids=lambda case: f"{case[0].split('_')[-2]}-{case[1]}")
def unreachable(request):
    design, kind, limit = request.param
    problem = with_limit(load_design(DESIGNS / f"{design}.toml").problem(), kind, limit)
    return problem, kind, CasadiTuner().tune(problem)


def test_unreachable_performance_keeps_the_certified_margins(unreachable):
    """Low-leakage valve with a stabilising feedback and a bandwidth or stiffness beyond the plant: the compromise
    gives up that spec, never the margins (the issue's near-unstable compromise had Am ≈ 0.6 dB, φm ≈ 25°)."""
    problem, kind, result = unreachable
    assert_truthful(result)
    assert not result.success and result.stable_compromise
    assert keeps_margins(result.verdicts)
    assert {v.kind for v in result.verdicts if v.hard and not v.passed} == {kind}


def test_unreachable_performance_compromise_sits_on_an_active_margin(unreachable):
    """What the result names as holding the compromise is certified active: within 5 % of its limit."""
    problem, kind, result = unreachable
    margins = [name for name in result.limited_by if " @ " in name]
    assert margins, result.message
    for name in margins:
        spec, scenario = name.split(" @ ")
        verdict = next(v for v in result.verdicts if v.kind == spec and v.scenario == scenario)
        assert verdict.kind in SAFETY and verdict.passed
        assert verdict.normalized >= 1 - ACTIVE_TOLERANCE


def test_unreachable_performance_compromise_reaches_the_edge(unreachable):
    """Attack the compromise: no nearby design keeps the same hard specs and does more than 2 % better."""
    problem, kind, result = unreachable
    assert better_neighbours(problem, result) == []


def test_a_spec_set_the_first_rounds_miss_is_not_called_infeasible():
    """Pressure feedback with ωb ≥ 60 rad/s is feasible (its certified designs reach ≈ 100 rad/s with Am ≥ 6 dB,
    φm ≥ 45°); it once came out 'infeasible' with a compromise at Am ≈ 0.5 dB."""
    problem = with_limit(load_design(DESIGNS / "rydberg_appendix1_pressure_feedback.toml").problem(),
                         "bandwidth_min", 60.0)
    result = CasadiTuner().tune(problem)
    assert_truthful(result)
    assert result.success, result.message
    assert all(v.passed for v in result.verdicts)


def test_margins_alone_infeasible_says_no_compromise_keeps_them(appendix1_servo):
    """P control with kp ≥ 0.01 A/m cannot reach Am ≥ 40 dB: Am falls as 20·log10(kp), so the least-violating
    design is the lowest gain, whose certified margin the result reports; φm ≥ 89° alone would be met there."""
    controller = ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 10.0)}))
    problem = TuningProblem(controller=controller, scenarios=(Scenario.at(appendix1_servo, 0.5),),
                            specs=(GainMarginSpec(limit=40.0), PhaseMarginSpec(limit=89.0)))
    result = CasadiTuner().tune(problem)
    assert_truthful(result)
    assert not result.success and not result.stable_compromise
    assert "no compromise keeps the stability margins" in result.message
    assert "gain_margin @ x = 0.5 m" in result.message and "gain_margin @ x = 0.5 m" in result.conflicting
    lowest = problem.certify(controller.with_values({"pid.kp": 0.01}))
    floor = next(v for v in lowest if v.kind == "gain_margin")
    assert not floor.passed
    assert result.worst("gain_margin").value == pytest.approx(floor.value, abs=0.01)
    assert result.worst("phase_margin").passed
    assert result.limited_by == ()


def test_infeasible_result_round_trips_through_json(unreachable):
    result = unreachable[2]
    again = TuningResult.from_json(result.to_json())
    assert again == result
    assert isinstance(again.limited_by, tuple) and math.isfinite(again.objective)
