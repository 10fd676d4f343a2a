"""Fixed-step sampled rollouts: agreement with CVODES, the scheme chosen from the fastest mode, order, the JIT."""

import math
import shutil
from dataclasses import replace

import numpy as np
import pytest

from workbench.analysis.references import Constant, Step
from workbench.analysis.simulation import (
    MAX_SUBSTEP_REACH,
    FixedStepScheme,
    SampledRollout,
    fixed_step_scheme,
    rest_point,
    sample_times,
    simulate,
    start_state,
)
from workbench.controllers import PID, ServoController
from workbench.errors import ParameterError
from workbench.plants.valve_dynamics import FirstOrderValve, SecondOrderValve

PID_1KHZ = ServoController(pid=PID(kp=0.4, ki=1.0, kd=0.001, derivative_filter_time=0.002),
                           output_limits=(-0.05, 0.05), sample_time=1e-3)
PI_CLAMPED = ServoController(pid=PID(kp=0.4619, ki=2.0), output_limits=(-0.05, 0.05), anti_windup="clamping",
                             sample_time=1e-3)


def with_valve(servo, dynamics):
    return replace(servo, valve=replace(servo.valve, dynamics=dynamics))


def scaled_error(servo, ours, reference):
    """Largest difference of each plant state over the run, relative to the plant's state scale."""
    return np.max(np.abs(ours.states - reference.states), axis=0) / servo.state_scale


@pytest.mark.parametrize("case, dynamics, controller, step, duration, scheme, position_tolerance, state_tolerance", [
    ("small step", None, PID_1KHZ, Step(0.01, initial=0.5), 1.0, ("rk4", 2), 1e-7, 1e-6),
    ("saturating step", None, PI_CLAMPED, Step(0.4, initial=0.3), 1.5, ("rk4", 2), 1e-6, 1e-4),
    ("stiff valve", FirstOrderValve(1e5), PID_1KHZ, Step(0.01, initial=0.5), 0.5, ("rodas3", 4), 1e-6, 1e-5),
], ids=["small-step", "saturating-step", "stiff-valve"])
def test_fixed_step_rollout_agrees_with_cvodes(appendix1_servo, case, dynamics, controller, step, duration, scheme,
                                               position_tolerance, state_tolerance):
    """The default (fixed-step) rollout against CVODES at rtol = atol = 1e-10 on the nonlinear Appendix-1 servo.

    Measured, relative to the state scales: a 10 mm step under the 1 kHz PID (RK4, 2 substeps) 1e-9 on the
    position, 6e-8 at worst (velocity); a 0.4 m step that saturates the valve for 0.3 s under a clamped PI
    (RK4, 2 substeps — the open valve makes the pressures stiffer than at the start) 4e-8 on the position,
    1.3e-5 on pA; a 1e5 rad/s first-order valve (Rodas3, 4 substeps, h·λ = 25 on the valve mode) 4e-8 on the
    position, 3e-6 on the spool. The currents agree to 1e-4 of the rated current.
    """
    servo = appendix1_servo if dynamics is None else with_valve(appendix1_servo, dynamics)
    chosen = fixed_step_scheme(servo, servo.operating_point(position=float(step.value(-1e-12))), 1e-3)
    assert (chosen.method, chosen.substeps) == scheme
    ours = simulate(servo, controller, step, duration)
    reference = simulate(servo, controller, step, duration, method="cvodes", rtol=1e-10, atol=1e-10)
    error = scaled_error(servo, ours, reference)
    assert error[0] < position_tolerance
    assert np.max(error) < state_tolerance
    assert np.max(np.abs(ours.output("current") - reference.output("current"))) < 1e-4 * 0.05
    if case == "saturating step":
        assert np.mean(np.abs(ours.output("current")) >= 0.05 - 1e-12) > 0.1  # the run visits the open valve


def test_substeps_follow_the_fastest_mode(appendix1_servo):
    """At 1 kHz the Appendix-1 servo's fastest mode is its 94.3 rad/s hydraulic resonance (2 RK4 substeps); a
    100 Hz second-order valve (628 rad/s) gets 10; a 1e5 rad/s valve, which decays by e^-100 within a
    sample, gets Rodas3 with the substeps of the slow modes (4). A tighter rtol or a longer sample takes more."""
    point = appendix1_servo.operating_point(position=0.5)
    plain = fixed_step_scheme(appendix1_servo, point, 1e-3)
    assert (plain.method, plain.substeps) == ("rk4", 2)
    assert plain.fastest_mode == pytest.approx(94.3, abs=0.05)

    valve = with_valve(appendix1_servo, SecondOrderValve(2 * math.pi * 100, 0.7))
    faster = fixed_step_scheme(valve, valve.operating_point(position=0.5), 1e-3)
    assert faster.method == "rk4" and faster.substeps == 10 > plain.substeps
    assert faster.fastest_mode == pytest.approx(2 * math.pi * 100, rel=1e-9)

    stiff = with_valve(appendix1_servo, FirstOrderValve(1e5))
    implicit = fixed_step_scheme(stiff, stiff.operating_point(position=0.5), 1e-3)
    assert implicit.method == "rodas3" and implicit.substeps == 4
    assert implicit.fastest_mode == pytest.approx(1e5, rel=1e-9)
    assert implicit.resolved_mode == pytest.approx(plain.fastest_mode, rel=1e-9)

    assert fixed_step_scheme(appendix1_servo, point, 1e-3, rtol=1e-12).substeps > plain.substeps
    assert fixed_step_scheme(appendix1_servo, point, 1e-2).substeps > plain.substeps


@pytest.mark.parametrize("dynamics", [None, SecondOrderValve(2 * math.pi * 100, 0.7), FirstOrderValve(200.0)])
def test_rk4_substeps_stay_inside_the_stability_region_with_margin(appendix1_servo, dynamics):
    """Every mode's h·λ per RK4 substep has |R(h·λ)| ≤ 1 for R the RK4 stability polynomial, and so has
    2.5·h·λ: a mode may become 2.5 times faster along the run."""
    servo = appendix1_servo if dynamics is None else with_valve(appendix1_servo, dynamics)
    point = servo.operating_point(position=0.5)
    scheme = fixed_step_scheme(servo, point, 1e-3)
    assert scheme.method == "rk4"
    z = np.linalg.eigvals(servo.jacobians(point)[0]) * 1e-3 / scheme.substeps
    assert np.max(np.abs(z)) <= MAX_SUBSTEP_REACH
    for reach in (1.0, 2.5):
        zz = reach * z
        assert np.all(np.abs(1 + zz + zz**2 / 2 + zz**3 / 6 + zz**4 / 24) <= 1 + 1e-12)


@pytest.mark.parametrize("method, order", [("rk4", 4), ("rodas3", 3)])
def test_schemes_converge_at_their_order(appendix1_servo, method, order):
    """Halving the substep of a 0.2 s run (10 mm step, 1 kHz PID) divides the largest scaled state error
    against CVODES (rtol 1e-12) by 2^order: measured 15.9 for RK4 (1 → 2 substeps), 7.97 for Rodas3."""
    reference_step, load = Step(0.01, initial=0.5), Constant(0.0)
    exact = simulate(appendix1_servo, PID_1KHZ, reference_step, 0.2, method="cvodes", rtol=1e-12, atol=1e-12)
    point = rest_point(appendix1_servo, reference_step, load)
    start = start_state(appendix1_servo, PID_1KHZ, point, reference_step, load)
    times = sample_times(0.2, 1e-3)
    n = len(appendix1_servo.state_names)
    errors = []
    for substeps in (1, 2):
        rollout = SampledRollout(appendix1_servo, PID_1KHZ, reference_step, load, times,
                                 FixedStepScheme(method, substeps, 0.0, 0.0), jit=False)
        errors.append(np.max(np.abs(rollout(start, PID_1KHZ.parameter_vector)[:, :n]
                                    - exact.states / appendix1_servo.state_scale)))
    assert errors[0] / errors[1] == pytest.approx(2**order, rel=0.1)


@pytest.mark.skipif(not any(shutil.which(name) for name in ("cc", "gcc", "clang")), reason="no C compiler for the JIT")
def test_compiled_rollout_matches_the_interpreted_one_and_leaves_no_files(appendix1_servo, tmp_path, monkeypatch):
    """The JIT (C, -O3 with algebraic rewrites) gives the interpreted trajectory to 1e-12 of the state scales and
    writes nothing into the working directory."""
    monkeypatch.chdir(tmp_path)
    reference_step, load = Step(0.01, initial=0.5), Constant(0.0)
    point = rest_point(appendix1_servo, reference_step, load)
    start = start_state(appendix1_servo, PID_1KHZ, point, reference_step, load)
    times = sample_times(0.3, 1e-3)
    scheme = fixed_step_scheme(appendix1_servo, point, 1e-3)
    compiled = SampledRollout(appendix1_servo, PID_1KHZ, reference_step, load, times, scheme, jit=True)
    interpreted = SampledRollout(appendix1_servo, PID_1KHZ, reference_step, load, times, scheme, jit=False)
    assert compiled.compiled and not interpreted.compiled
    gains = PID_1KHZ.parameter_vector
    np.testing.assert_allclose(compiled(start, gains), interpreted(start, gains), rtol=0, atol=1e-12)
    softer = gains * np.where([p.name == "pid.kp" for p in PID_1KHZ.parameters], 0.5, 1.0)  # parameters are inputs
    np.testing.assert_allclose(compiled(start, softer), interpreted(start, softer), rtol=0, atol=1e-12)
    assert not np.allclose(compiled(start, softer), compiled(start, gains))
    assert list(tmp_path.iterdir()) == []


def test_a_plant_beyond_the_substep_limit_runs_on_cvodes(appendix1_servo):
    """A barely damped 5 kHz valve (δ = 0.05) must be resolved by either scheme: it needs more than 256 substeps
    per 1 ms sample, so the default runs CVODES and an explicit ``fixed_step`` is refused."""
    servo = with_valve(appendix1_servo, SecondOrderValve(2 * math.pi * 5000, 0.05))
    step = Step(1e-3, initial=0.5)
    assert fixed_step_scheme(servo, servo.operating_point(position=0.5), 1e-3).substeps > 256
    default = simulate(servo, PID_1KHZ, step, 0.02)
    np.testing.assert_array_equal(default.states, simulate(servo, PID_1KHZ, step, 0.02, method="cvodes").states)
    with pytest.raises(ParameterError, match="method.*substeps per sample"):
        simulate(servo, PID_1KHZ, step, 0.02, method="fixed_step")


def test_bad_methods_are_rejected(appendix1_servo):
    with pytest.raises(ParameterError, match="one of"):
        simulate(appendix1_servo, PID_1KHZ, Constant(0.5), 0.01, method="rk45")
    with pytest.raises(ParameterError, match="continuous controller"):
        simulate(appendix1_servo, ServoController(pid=PID(kp=0.4)), Constant(0.5), 0.01, method="fixed_step")
    rollout = SampledRollout(appendix1_servo, PID_1KHZ, Constant(0.5), Constant(0.0), sample_times(0.01, 1e-3),
                             FixedStepScheme("rk4", 1, 0.0, 0.0), jit=False)
    with pytest.raises(ValueError, match="start states"):
        rollout(np.zeros(3), PID_1KHZ.parameter_vector)
