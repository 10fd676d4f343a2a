"""Specs: measures equal independent computations; normalized verdicts; proxies agree with the measure."""

import math

import casadi as ca
import control
import numpy as np
import pytest

from workbench.analysis import analyse_loop, evaluate
from workbench.controllers import PID, PressureFeedback, ServoController
from workbench.errors import ParameterError
from workbench.plants import FirstOrderValve
from workbench.specs import (
    BandwidthSpec,
    CavitationSpec,
    DampingSpec,
    DiskMarginSpec,
    DynamicComplianceSpec,
    GainMarginSpec,
    MaximumBandwidthSpec,
    OvershootSpec,
    PeakCurrentSpec,
    PhaseMarginSpec,
    SensitivityPeakSpec,
    StaticStiffnessSpec,
    VelocityErrorSpec,
)
from workbench.tuning import Scenario
from workbench.tuning.symbolic_loop import symbolic_loop

CONTROLLER = ServoController(pid=PID(kp=0.4, ki=0.5), feedbacks=(PressureFeedback(gain=3e-10, high_pass_time=0.05),))


@pytest.fixture(scope="module")
def scenario(section_7_1_builder):
    """The §7.1 servo with its 200 rad/s valve."""
    servo = section_7_1_builder(dynamics=FirstOrderValve(bandwidth=200.0))
    return Scenario.at(servo, 0.2, step=1e-3, duration=0.6)


@pytest.fixture(scope="module")
def evidence(scenario):
    return scenario.evidence(CONTROLLER, simulate_step=True)


def test_margins_equal_python_control(evidence):
    gm, pm, *_ = control.stability_margins(evidence.analysis.loop.open_loop)
    assert GainMarginSpec(limit=6.0, at="valve_input").measure(evidence) == pytest.approx(20 * math.log10(gm), abs=1e-6)
    assert PhaseMarginSpec(limit=45.0, at="valve_input").measure(evidence) == pytest.approx(pm, abs=1e-6)


def test_margins_at_every_point_are_the_smallest_over_the_broken_loops(evidence):
    """With pressure feedback the three loop points are three loops; ``every`` keeps the worst and names it."""
    loop = evidence.analysis.loop
    assert loop.point_names == ("valve_input", "position_feedback", "pressure_feedback")
    by_point = {}
    for point in loop.point_names:
        gm, pm, *_ = control.stability_margins(loop.broken_at(point))
        by_point[point] = (20 * math.log10(gm), pm)
    gain, phase = GainMarginSpec(limit=6.0).verdict(evidence), PhaseMarginSpec(limit=45.0).verdict(evidence)
    worst_gain = min(by_point, key=lambda point: by_point[point][0])
    worst_phase = min(by_point, key=lambda point: by_point[point][1])
    assert (gain.value, gain.at) == (pytest.approx(by_point[worst_gain][0], abs=1e-6), worst_gain)
    assert (phase.value, phase.at) == (pytest.approx(by_point[worst_phase][1], abs=1e-6), worst_phase)
    assert gain.value < by_point["valve_input"][0] - 1.0  # the position loop holds less than the valve input


def test_a_single_measured_signal_is_one_loop_point(scenario):
    """P control: the valve input and the position feedback are the same loop, certified once."""
    analysis = scenario.evidence(ServoController(pid=PID(kp=0.4)), simulate_step=False).analysis
    assert analysis.loop.broken_at("valve_input") is analysis.loop.broken_at("position_feedback")
    assert GainMarginSpec(limit=6.0).points(analysis) == ("valve_input",)


def test_sensitivity_peak_and_disk_margin_equal_dense_evaluation(evidence):
    loop = evidence.analysis.loop.open_loop
    omega = np.logspace(-1, 4, 40001)
    value = evaluate(loop, omega)
    assert SensitivityPeakSpec(limit=2.0, at="valve_input").measure(evidence) == pytest.approx(np.max(1 / np.abs(1 + value)), rel=1e-5)
    disk, *_ = control.disk_margins(loop, omega, skew=0.0)
    assert DiskMarginSpec(limit=0.5, at="valve_input").measure(evidence) == pytest.approx(disk, rel=1e-4)


def test_linear_specs_read_the_analysis(evidence):
    analysis = evidence.analysis
    assert BandwidthSpec(limit=10.0, channel="reference").measure(evidence) == analysis.bandwidth
    assert BandwidthSpec(limit=10.0).measure(evidence) == analysis.feedback_bandwidth
    assert VelocityErrorSpec(limit=1e-3, velocity=0.1).measure(evidence) == 0.0  # integral action: type 2


def test_dynamic_compliance_is_the_band_maximum(evidence):
    spec = DynamicComplianceSpec(limit=1e-6, band=(50.0, 300.0))
    omega = np.logspace(math.log10(50.0), math.log10(300.0), 200)
    assert spec.measure(evidence) == pytest.approx(np.max(1 / evidence.analysis.dynamic_stiffness(omega)), rel=1e-12)


def test_damping_of_closed_loop_poles(evidence):
    poles = evidence.analysis.loop.system.poles()
    oscillatory = poles[poles.imag > 0]
    assert DampingSpec(limit=0.1).measure(evidence) == pytest.approx(np.min(-oscillatory.real / np.abs(oscillatory)))


def test_time_specs_read_the_nonlinear_step(evidence):
    metrics = evidence.response.step_metrics(*evidence.step)
    assert OvershootSpec(limit=0.1).measure(evidence) == metrics.overshoot
    assert PeakCurrentSpec(limit=0.05).measure(evidence) == pytest.approx(np.max(np.abs(evidence.response.output("current"))))
    assert CavitationSpec().measure(evidence) > 0


@pytest.mark.parametrize("spec, value, normalized, passed", [
    (GainMarginSpec(limit=6.0), 12.0, 0.5, True),
    (GainMarginSpec(limit=6.0), 3.0, 2.0, False),
    (GainMarginSpec(limit=6.0), math.inf, 0.0, True),
    (GainMarginSpec(limit=6.0), -2.0, math.inf, False),
    (MaximumBandwidthSpec(limit=100.0), 50.0, 0.5, True),
    (SensitivityPeakSpec(limit=2.0), 2.5, 1.25, False),
])
def test_normalized_is_at_most_one_when_met(spec, value, normalized, passed):
    assert spec.normalized(value) == normalized
    assert (spec.normalized(value) <= 1) == passed


def proxy_values(spec, scenario, evidence):
    p = ca.SX.sym("p", len(CONTROLLER.parameters))
    loop = symbolic_loop(scenario.linear_plant(), CONTROLLER, p, CONTROLLER.parameter_vector)
    proxy = spec.proxy(loop, evidence)
    extra = [v[0] for v in proxy.variables]
    f = ca.Function("proxy", [p, *extra], [ca.vertcat(*proxy.inequalities)])
    return np.asarray(f(CONTROLLER.parameter_vector, *[v[1] for v in proxy.variables])).ravel()


def test_gain_margin_proxy_is_exact_at_the_crossover(scenario, evidence):
    """−Re L(jω180)·10^(limit/20) − 1 = 10^((limit − GM)/20) − 1 at the worst of the three loop points."""
    measured = GainMarginSpec(limit=6.0).measure(evidence)
    values = proxy_values(GainMarginSpec(limit=6.0), scenario, evidence)
    assert max(values) == pytest.approx(10 ** ((6.0 - measured) / 20) - 1, rel=1e-6)


def test_stiffness_and_bandwidth_proxies_agree_with_the_measure(scenario, evidence):
    plain = ServoController(pid=PID(kp=0.4))
    analysis = analyse_loop(scenario.servo, plain, scenario.point)
    p = ca.SX.sym("p", len(plain.parameters))
    loop = symbolic_loop(scenario.linear_plant(), plain, p, plain.parameter_vector)
    stiffness = StaticStiffnessSpec(limit=1e6).proxy(loop, evidence).inequalities[0]
    value = float(ca.Function("s", [p], [stiffness])(plain.parameter_vector))
    assert value == pytest.approx(1e6 / analysis.static_stiffness - 1, rel=1e-6)
    bandwidth = BandwidthSpec(limit=analysis.bandwidth).proxy(loop, evidence).inequalities[0]
    at_limit = np.asarray(ca.Function("b", [p], [bandwidth])(plain.parameter_vector)).ravel()[-1]
    assert at_limit == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("build", [
    lambda: GainMarginSpec(limit=0.0),
    lambda: PhaseMarginSpec(limit=-10.0),
    lambda: SensitivityPeakSpec(limit=0.9),
    lambda: DiskMarginSpec(limit=2.5),
    lambda: DynamicComplianceSpec(limit=1e-6, band=(100.0, 10.0)),
    lambda: VelocityErrorSpec(limit=1e-3, velocity=0.0),
    lambda: CavitationSpec(limit=-1.0),
    lambda: BandwidthSpec(limit=math.nan),
])
def test_impossible_limits_are_rejected(build):
    with pytest.raises(ParameterError):
        build()
