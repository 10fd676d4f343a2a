"""The CasADi tuner: Appendix 1, stabilising feedbacks, robust scenarios, infeasibility, LTI plants."""

import dataclasses

import control
import pytest

from workbench.analysis import analyse_loop
from workbench.controllers import PID, AccelerationFeedback, PressureFeedback, ServoController
from workbench.errors import ParameterError
from workbench.plants import (
    AsymmetricCylinder,
    FirstOrderValve,
    Fluid,
    FourWayValve,
    MassLoad,
    SymmetricCylinder,
    ValveControlledServo,
)
from workbench.specs import BandwidthSpec, GainMarginSpec, PhaseMarginSpec, StaticStiffnessSpec
from workbench.tuning import CasadiTuner, Scenario, TuningProblem, TuningResult
from workbench.tuning.studies import monte_carlo, tradeoff

P_ONLY = ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 10.0)}))


def appendix1(centre_leakage=1.2e-11, dynamics=None):
    """Appendix-1 servo (rydberg_ch8-9_appendix.md §3.0); optionally the low-leakage valve and a valve lag."""
    valve = FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=centre_leakage)
    if dynamics is not None:
        valve = dataclasses.replace(valve, dynamics=dynamics)
    return ValveControlledServo(valve=valve, actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
                                load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6,
                                transducer_gain=10.0)


@pytest.fixture(scope="module")
def p_design():
    problem = TuningProblem(controller=P_ONLY, scenarios=(Scenario.at(appendix1(), 0.5),),
                            specs=(GainMarginSpec(limit=6.0), StaticStiffnessSpec(limit=5e6, hard=False)))
    return CasadiTuner().tune(problem)


def test_appendix1_p_gain_equals_the_analytic_value(p_design):
    """Kv = 2δhωh·10^(−6/20) ⇒ Ksa = Kv·Ap/(Kqi0·Kf) ≈ 0.0463 A/V (issue 4), within 1 %."""
    servo = appendix1()
    characteristics = servo.characteristics(servo.operating_point(position=0.5))
    kv = 2 * characteristics.delta_h * characteristics.omega_h * 10 ** (-6 / 20)
    area, transducer = servo.actuator.piston_area, servo.transducer_gain
    analytic = kv * area / (characteristics.K_qi * transducer)
    assert p_design.values["pid.kp"] / transducer == pytest.approx(analytic, rel=0.01)
    assert p_design.values["pid.kp"] / transducer == pytest.approx(0.0463, rel=0.01)  # the value
    assert p_design.success and p_design.iterations > 0 and p_design.wall_time_s > 0


def test_appendix1_certified_margin_is_tight(p_design):
    """6.0 ± 0.1 dB, measured by the independent analysis — not conservative."""
    margin = p_design.worst("gain_margin")
    assert margin.value == pytest.approx(6.0, abs=0.1)
    assert "gain_margin @ x = 0.5 m" in p_design.active_constraints


def test_appendix1_stiffness_requirement_is_reported_failed(p_design):
    """Kc0 = 1.2e-11: the soft 5e6 N/m requirement fails at ≈ 4.0e6 N/m (Appendix 1, slide c2)."""
    stiffness = p_design.worst("static_stiffness")
    assert not stiffness.passed
    assert stiffness.value == pytest.approx(4.0e6, rel=0.01)


def test_verdicts_come_from_the_independent_analysis(p_design):
    controller = P_ONLY.with_values(p_design.values)
    servo = appendix1()
    analysis = analyse_loop(servo, controller, servo.operating_point(position=0.5))
    assert p_design.worst("gain_margin").value == analysis.gain_margin.value_db
    assert p_design.worst("static_stiffness").value == analysis.static_stiffness


def test_conflicting_hard_specs_are_named_with_a_compromise():
    """P control cannot give both Am ≥ 6 dB and 5e6 N/m with Kc0 = 1.2e-11: no crash, both specs named;
    the compromise keeps the margin (6.0 dB) and reports the stiffness failed at ≈ 4.0e6 N/m."""
    problem = TuningProblem(controller=P_ONLY, scenarios=(Scenario.at(appendix1(), 0.5),),
                            specs=(GainMarginSpec(limit=6.0), StaticStiffnessSpec(limit=5e6)))
    result = CasadiTuner().tune(problem)
    assert not result.success
    assert result.conflicting == ("static_stiffness @ x = 0.5 m", "gain_margin @ x = 0.5 m")
    assert "infeasible" in result.message
    assert result.worst("gain_margin").value == pytest.approx(6.0, abs=0.1)
    assert result.worst("static_stiffness").value == pytest.approx(4.0e6, rel=0.01)


LOW_LEAKAGE_SPECS = (GainMarginSpec(limit=6.0), PhaseMarginSpec(limit=45.0), BandwidthSpec(limit=12.0),
                     StaticStiffnessSpec(limit=5e6))


@pytest.mark.parametrize("feedback", [
    PressureFeedback(gain=1e-10, high_pass_time=0.05, bounds={"gain": (1e-12, 1e-7)}),
    AccelerationFeedback(gain=1e-4, bounds={"gain": (1e-6, 1e-1)}),
], ids=["dynamic-pressure-feedback", "acceleration-feedback"])
def test_low_leakage_valve_with_stabilising_feedback_meets_every_spec(feedback):
    """Appendix 1, slide c3: Kc0 = 0.6e-11 plus a stabilising feedback (valve lag ωv = 200 rad/s, §7.1):
    Am ≥ 6 dB, φm ≥ 45°, ωb ≥ 12 rad/s and Sc ≥ 5e6 N/m all certified."""
    servo = appendix1(0.6e-11, FirstOrderValve(bandwidth=200.0))
    controller = ServoController(pid=PID(kp=0.2, bounds={"kp": (0.01, 10.0)}), feedbacks=(feedback,))
    result = CasadiTuner().tune(TuningProblem(controller=controller, scenarios=(Scenario.at(servo, 0.5),),
                                              specs=LOW_LEAKAGE_SPECS))
    assert result.success, result.message
    assert all(v.passed for v in result.verdicts)
    assert result.values[f"{feedback.name}.gain"] > feedback.bounds["gain"][0]
    assert result.active_constraints  # the optimum is limited by a margin, not by nothing


def asymmetric_servo():
    """Single-rod cylinder with a long hose on the bore side: the worst margin is at 0.3 m, not mid-stroke."""
    return ValveControlledServo(
        valve=FourWayValve(rated_flow=0.002, rated_current=0.05, centre_leakage=1.0e-11),
        actuator=AsymmetricCylinder(piston_area=0.003, area_ratio=0.5, stroke=1.0, line_volume_a=1.5e-3,
                                    line_volume_b=1e-4),
        load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)


STROKE = (0.1, 0.3, 0.5, 0.7, 0.9)


def test_robust_design_meets_the_margin_at_every_stroke_position():
    servo = asymmetric_servo()
    scenarios = tuple(Scenario.at(servo, x) for x in STROKE)
    robust = CasadiTuner().tune(TuningProblem(controller=P_ONLY, scenarios=scenarios,
                                              specs=(GainMarginSpec(limit=6.0),)))
    assert robust.success
    margins = [v for v in robust.verdicts if v.kind == "gain_margin"]
    assert len(margins) == 5 and all(v.value >= 6.0 - 1e-6 for v in margins)
    assert min(v.value for v in margins) == pytest.approx(6.0, abs=0.1)  # tight at the worst position

    mid_only = CasadiTuner().tune(TuningProblem(controller=P_ONLY, scenarios=(Scenario.at(servo, 0.5),),
                                                specs=(GainMarginSpec(limit=6.0),)))
    check = TuningProblem(controller=P_ONLY, scenarios=scenarios, specs=(GainMarginSpec(limit=6.0),))
    verdicts = [v for v in check.certify(P_ONLY.with_values(mid_only.values)) if v.kind == "gain_margin"]
    assert any(not v.passed for v in verdicts)
    assert min(verdicts, key=lambda v: v.value).scenario == "x = 0.3 m"


def test_monte_carlo_pass_rate_of_the_robust_design():
    """Bulk modulus 0.8–1.2 GPa and mass 800–1000 kg: the nominal-limited design passes only part of the draws."""
    servo = asymmetric_servo()
    problem = TuningProblem(controller=P_ONLY, scenarios=tuple(Scenario.at(servo, x) for x in STROKE),
                            specs=(GainMarginSpec(limit=6.0),))
    result = CasadiTuner().tune(problem)

    def sample(rng):
        drawn = {"bulk_modulus": rng.uniform(0.8e9, 1.2e9), "mass": rng.uniform(800.0, 1000.0)}
        return dataclasses.replace(servo, fluid=Fluid(bulk_modulus=drawn["bulk_modulus"]),
                                   load=MassLoad(mass=drawn["mass"])), drawn

    study = monte_carlo(problem, result.values, sample, positions=(0.3, 0.5), draws=12, seed=1)
    assert study.draws == 12
    assert 0 < study.pass_rate < 1  # the design sits on the nominal limit, so draws fall either side
    assert study.worst["gain_margin"] > 1.0
    assert not study.meets_requirement  # the default requires every draw to pass
    worst = study.worst_draw
    assert not worst.passed and any(name.startswith("gain_margin") for name in worst.failed)
    assert worst.normalized == max(draw.normalized for draw in study.outcomes if not draw.passed)
    low, high = study.confidence_interval()
    assert low < study.pass_rate < high


def test_tradeoff_front_of_margin_against_loop_gain():
    """Raising the required margin lowers the achievable Kv: Kv ∝ 10^(−Am/20) for the P loop."""
    problem = TuningProblem(controller=P_ONLY, scenarios=(Scenario.at(appendix1(), 0.5),),
                            specs=(GainMarginSpec(limit=6.0),))
    front = tradeoff(problem, "gain_margin", [4.0, 6.0, 8.0])
    assert all(point.success for point in front)
    kv = [point.objective for point in front]
    assert kv[0] > kv[1] > kv[2]
    assert kv[0] / kv[2] == pytest.approx(10 ** (4 / 20), rel=0.01)


def test_any_lti_plant_can_stand_in():
    """L = K/(s(1 + s/10)(1 + s/50)): critical K = 60, so Am = 6 dB at K = 60·10^(−6/20)."""
    plant = control.ss(control.tf([1.0], [1 / 500, 1 / 10 + 1 / 50, 1.0, 0.0]), inputs=["current"],
                       outputs=["position"])
    result = CasadiTuner().tune(TuningProblem(controller=ServoController(pid=PID(kp=1.0, bounds={"kp": (0.1, 1e3)})),
                                              scenarios=(Scenario(name="lti", plant=plant),),
                                              specs=(GainMarginSpec(limit=6.0),)))
    assert result.success
    assert result.values["pid.kp"] == pytest.approx(60 * 10 ** (-6 / 20), rel=1e-4)


def test_result_round_trips_through_json(p_design):
    again = TuningResult.from_json(p_design.to_json())
    assert again == p_design


@pytest.mark.parametrize("build, name", [
    (lambda: GainMarginSpec(limit=-3.0), "limit"),
    (lambda: PhaseMarginSpec(limit=120.0), "limit"),
    (lambda: PID(kp=1.0, bounds={"kp": (2.0, 1.0)}), "bounds"),
    (lambda: CasadiTuner().tune(TuningProblem(controller=ServoController(pid=PID(kp=1.0)),
                                              scenarios=(Scenario.at(appendix1(), 0.5),),
                                              specs=(GainMarginSpec(limit=6.0),))), "controller"),
    (lambda: TuningProblem(controller=dataclasses.replace(P_ONLY, sample_time=0.01),
                           scenarios=(Scenario.at(appendix1(), 0.5),), specs=(BandwidthSpec(limit=400.0),)),
     "Nyquist"),
    (lambda: TuningProblem(controller=P_ONLY, scenarios=(), specs=()), "scenarios"),
])
def test_impossible_problems_raise_clear_errors(build, name):
    with pytest.raises(ParameterError, match=name):
        build()
