"""Backstepping sliding-mode control (manipulator_bsmc.md §1.6–1.7) and its adaptive variant.

Plants: the Appendix-1 servo (static valve) and the manipulator-joint cylinder of
``designs/examples/manipulator_joint.py`` (digest §3 illustrative plant, with the chapter's 600 rad/s
second-order valve with hysteresis and limits, which the BSMC does not model). Model errors are
injected by building the plant with ``dataclasses.replace`` while the controller keeps the nominal
model. The tolerances are stated next to the numbers measured when the tests were written.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from workbench.analysis import analyse_loop
from workbench.analysis.comparison import with_model_errors
from workbench.analysis.references import Constant, Sine, Step, TrapezoidalProfile
from workbench.analysis.simulation import TimeResponse, simulate
from workbench.analysis.tracking import (
    SmoothedTrapezoidalProfile,
    simulate_tracking,
    tracking_metrics,
)
from workbench.controllers import PID, AccelerationFeedback, ServoController
from workbench.controllers.adaptive_sliding_mode import AdaptiveBacksteppingSlidingMode
from workbench.controllers.sliding_mode import BacksteppingSlidingMode, force_rate_terms, reference_derivatives
from workbench.errors import ParameterError
from workbench.plants import (
    FirstOrderValve,
    Fluid,
    FourWayValve,
    MassLoad,
    SymmetricCylinder,
    ThreeWayValve,
    ValveControlledServo,
)
from workbench.reproduction import load_example

SERVO = ValveControlledServo(
    valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)
#: 0.05 m at 1 Hz about mid-stroke, starting at rest (phase −π/2)
SINE = Sine(amplitude=0.05, frequency=2 * math.pi, offset=0.5, phase=-math.pi / 2)
#: 0.2 m at 0.4 m/s, 2 m/s², corners rounded over 50 ms
TRAPEZOID = SmoothedTrapezoidalProfile(
    TrapezoidalProfile(distance=0.2, max_velocity=0.4, max_acceleration=2.0, initial=0.4), smoothing_time=0.05)
DURATIONS = {"sine": 2.0, "trapezoid": 1.5}
PROFILES = {"sine": SINE, "trapezoid": TRAPEZOID}
GAINS = dict(k1=20.0, k2=40.0, k3=200.0, switching_gain=1e5, boundary_layer=500.0)
#: PID + acceleration feedback: the CasADi tuner's result for A_m ≥ 6 dB, φ_m ≥ 45° at mid-stroke with the
#: 200 rad/s valve lag of designs/rydberg_appendix1_acceleration_feedback.toml (kp bounds 0.01–100 A/m)
BASELINE = ServoController(pid=PID(kp=10.0), feedbacks=(AccelerationFeedback(gain=1.66e-3),),
                           output_limits=(-0.05, 0.05))
ERRORS = [(1.3, 1.3), (1.3, 0.7), (0.7, 1.3), (0.7, 0.7)]  # (bulk modulus, leakage) plant over model

JOINT = load_example(Path(__file__).parents[2] / "designs" / "examples" / "manipulator_joint.py")
#: digest §3's 0.02·sin(πt) m about mid-stroke (starting at rest), and a 40 mm smoothed trapezoid
JOINT_PROFILES = {
    "sine": Sine(amplitude=0.02, frequency=math.pi, offset=JOINT.STROKE / 2, phase=-math.pi / 2),
    "trapezoid": SmoothedTrapezoidalProfile(
        TrapezoidalProfile(distance=0.04, max_velocity=0.1, max_acceleration=1.0, initial=0.03), smoothing_time=0.05),
}
JOINT_DURATIONS = {"sine": 2.0, "trapezoid": 1.0}
#: high gains: the unmodelled 600 rad/s valve with 1 % hysteresis must be overpowered
JOINT_GAINS = dict(k1=300.0, k2=300.0, k3=1000.0, switching_gain=1e5, boundary_layer=50.0)


def bsmc(reference, model=SERVO, **changes):
    return BacksteppingSlidingMode(model=model, reference=reference, **{**GAINS, **changes})


def track(plant, controller, duration, start=0.0):
    return tracking_metrics(simulate_tracking(plant, controller, duration, output_interval=1e-3), start=start)


@pytest.fixture(scope="module")
def baseline_errors():
    return {name: tracking_metrics(simulate(SERVO, BASELINE, PROFILES[name], DURATIONS[name], output_interval=1e-3))
            for name in PROFILES}


@pytest.fixture(scope="module")
def joint():
    return JOINT.cylinder_joint()


# -- profiles and the model split ------------------------------------------------------------------------
def test_smoothed_trapezoid_keeps_distance_peak_velocity_and_acceleration():
    """Ends at rest at 0.6 m; peak 0.4 m/s and 2 m/s² kept (phases ≥ τ), jerk ≤ 1.875·a/τ = 75 m/s³ (1e-9)."""
    times = np.linspace(0.0, TRAPEZOID.profile.time + TRAPEZOID.duration, 1501)
    jet = np.array([reference_derivatives(TRAPEZOID, t) for t in times])
    assert jet[-1, 0] == pytest.approx(0.6, abs=1e-12) and abs(jet[-1, 1]) < 1e-12
    assert jet[:, 1].max() == pytest.approx(0.4, rel=1e-9)
    assert np.abs(jet[:, 2]).max() == pytest.approx(2.0, rel=1e-9)
    assert np.abs(jet[:, 3]).max() <= 1.875 * 2.0 / 0.05 * (1 + 1e-9)


def test_smoothed_trapezoid_acceleration_is_continuous_at_its_breakpoints():
    """C² acceleration: acceleration and jerk agree on both sides of every breakpoint within 1e-6."""
    for t in TRAPEZOID.breakpoints:
        before, after = reference_derivatives(TRAPEZOID, t - 1e-9), reference_derivatives(TRAPEZOID, t + 1e-9)
        assert after[2] == pytest.approx(before[2], abs=1e-6) and after[3] == pytest.approx(before[3], abs=1e-6)


def test_reference_derivatives_of_a_sine_are_exact():
    t, w = 0.3, 2 * math.pi
    expected = [0.5 - 0.05 * math.cos(w * t), 0.05 * w * math.sin(w * t), 0.05 * w**2 * math.cos(w * t),
                -0.05 * w**3 * math.sin(w * t)]
    assert reference_derivatives(SINE, t) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("spool", [0.4, -0.4])
def test_force_rate_split_equals_the_model(spool):
    """β·(x̂·G± − Φ_v + Φ_L) is A₁ṗ_A − A₂ṗ_B of the servo's ODE, within 1e-9 relative (smooth switch)."""
    state = [0.3, 0.2, 14e6, 6e6]
    terms = force_rate_terms(SERVO, *state)
    rates = SERVO.derivatives(state, [spool * SERVO.valve.rated_current, 0.0])
    model = 0.002 * (rates[2] - rates[3])
    gain = terms["opening"] if spool > 0 else terms["closing"]
    split = SERVO.fluid.bulk_modulus * (spool * gain - terms["displacement"] + terms["leakage"])
    assert split == pytest.approx(model, rel=1e-9)


# -- BSMC on the Appendix-1 servo -----------------------------------------------------------------------------
@pytest.mark.parametrize("switching", ["tanh", "saturation"])
def test_bsmc_tracks_the_sine_on_appendix1(switching):
    """Measured (tanh; saturation within 3 %): RMS 1.4e-5 m, max 7.9e-5 m over 2 s (the start transient: the
    reference starts at 1.97 m/s² from rest), RMS 2.5e-9 m after 0.5 s; limits 3e-5, 1.5e-4 and 1e-7 m;
    chattering (current energy above 50 Hz) measured 4.7e-5, limit 1e-3."""
    controller = bsmc(SINE, switching=switching)
    whole, settled = (track(SERVO, controller, 2.0, start) for start in (0.0, 0.5))
    assert whole.rms_error < 3e-5 and whole.max_error < 1.5e-4
    assert settled.rms_error < 1e-7
    assert whole.high_frequency_fraction < 1e-3


def test_bsmc_tracks_the_trapezoid_on_appendix1():
    """Model = plant: the error is numerical, measured RMS 6.8e-9 m, max 3.6e-8 m; limit 1e-7, 5e-7 m."""
    metrics = track(SERVO, bsmc(TRAPEZOID), 1.5)
    assert metrics.rms_error < 1e-7 and metrics.max_error < 5e-7


@pytest.mark.parametrize("name", ["sine", "trapezoid"])
@pytest.mark.parametrize("bulk_modulus, leakage", ERRORS)
def test_bsmc_keeps_tracking_with_30_percent_model_errors(name, bulk_modulus, leakage):
    """±30 % in βe and leakage: measured RMS 3.0–3.2e-5 m (sine after 0.5 s), 2.1–2.3e-5 m (trapezoid), max ≤ 6.1e-5 m;
    limits 5e-5 m RMS and 1e-4 m max."""
    plant = with_model_errors(SERVO, bulk_modulus, leakage)
    metrics = track(plant, bsmc(PROFILES[name]), DURATIONS[name], start=0.5 if name == "sine" else 0.0)
    assert metrics.rms_error < 5e-5 and metrics.max_error < 1e-4


def test_pid_baseline_is_a_tuned_design():
    """The baseline meets A_m ≥ 6 dB and φ_m ≥ 45° (± 0.1°) on the design model with the 200 rad/s valve lag."""
    lagged = dataclasses.replace(SERVO, valve=dataclasses.replace(SERVO.valve, dynamics=FirstOrderValve(200.0)))
    analysis = analyse_loop(lagged, BASELINE, lagged.operating_point(position=0.5))
    assert analysis.stable and analysis.gain_margin.value_db >= 6.0
    assert analysis.phase_margin.value_deg == pytest.approx(45.0, abs=0.1)


@pytest.mark.parametrize("name, ratio", [("sine", 50.0), ("trapezoid", 1e4)])
def test_bsmc_beats_pid_with_acceleration_feedback_on_appendix1(baseline_errors, name, ratio):
    """RMS error ratio PID+acceleration feedback / BSMC, whole run: measured 62 (sine: 0.90 mm vs 14 µm) and
    1.3e5 (trapezoid: 0.86 mm vs 7 nm, model = plant); asserted ≥ 50 and ≥ 1e4."""
    metrics = track(SERVO, bsmc(PROFILES[name]), DURATIONS[name])
    assert baseline_errors[name].rms_error / metrics.rms_error >= ratio


@pytest.mark.parametrize("name", ["sine", "trapezoid"])
def test_bsmc_beats_pid_with_acceleration_feedback_under_model_error(baseline_errors, name):
    """With βe +30 % and leakage −30 % in the plant the ratio stays ≥ 25 (measured 31 sine, 41 trapezoid)."""
    metrics = track(with_model_errors(SERVO, 1.3, 0.7), bsmc(PROFILES[name]), DURATIONS[name])
    assert baseline_errors[name].rms_error / metrics.rms_error >= 25.0


def test_local_linearization_of_bsmc_gives_a_stable_loop():
    """to_statespace: the law linearized at rest (0.45 m); the loop with the linearized servo is stable, φ_m > 60°."""
    analysis = analyse_loop(SERVO, bsmc(SINE), SERVO.operating_point(position=0.45))
    assert analysis.stable and analysis.phase_margin.value_deg > 60.0


# -- BSMC on the manipulator joint ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["sine", "trapezoid"])
def test_bsmc_tracks_on_the_manipulator_joint(joint, name):
    """Valve dynamics unmodelled: measured RMS 1.1e-5 m (sine), 3.5e-5 m (trapezoid), max 2.2e-5 / 9.8e-5 m;
    limits 2e-5 / 5e-5 m RMS, 5e-5 / 1.5e-4 m max."""
    controller = BacksteppingSlidingMode(model=joint, reference=JOINT_PROFILES[name], **JOINT_GAINS)
    metrics = track(joint, controller, JOINT_DURATIONS[name])
    rms, peak = {"sine": (2e-5, 5e-5), "trapezoid": (5e-5, 1.5e-4)}[name]
    assert metrics.rms_error < rms and metrics.max_error < peak


@pytest.mark.parametrize("bulk_modulus, leakage", ERRORS)
def test_bsmc_keeps_tracking_on_the_joint_with_30_percent_model_errors(joint, bulk_modulus, leakage):
    """Sine, ±30 % βe and C_leak: measured RMS 1.12–1.13e-5 m, max ≤ 2.2e-5 m; limits 2e-5, 5e-5 m."""
    controller = BacksteppingSlidingMode(model=joint, reference=JOINT_PROFILES["sine"], **JOINT_GAINS)
    metrics = track(with_model_errors(joint, bulk_modulus, leakage), controller, JOINT_DURATIONS["sine"])
    assert metrics.rms_error < 2e-5 and metrics.max_error < 5e-5


@pytest.mark.parametrize("name, ratio", [("sine", 2.5), ("trapezoid", 2.5)])
def test_bsmc_beats_the_tuned_pid_on_the_joint(joint, name, ratio):
    """Against the example's CasADi-tuned PID (A_m ≥ 6 dB, φ_m ≥ 45°, integral action): RMS ratio measured 3.2
    (sine: 36 µm vs 11 µm) and 2.9 (trapezoid: 100 µm vs 35 µm); asserted ≥ 2.5."""
    pid = JOINT.tuned_pid(joint)
    reference, duration = JOINT_PROFILES[name], JOINT_DURATIONS[name]
    baseline = tracking_metrics(simulate(joint, pid, reference, duration, output_interval=1e-3))
    controller = BacksteppingSlidingMode(model=joint, reference=reference, **JOINT_GAINS)
    assert baseline.rms_error / track(joint, controller, duration).rms_error >= ratio


# -- adaptive variant -------------------------------------------------------------------------------------------------
ADAPTIVE_RANGES = dict(bulk_modulus_range=(0.5e9, 2e9), leakage_range=(0.5, 2.0))


def adaptive(reference=SINE, **changes):
    options = {**GAINS, **ADAPTIVE_RANGES, "bulk_modulus_adaptation": 1e-5, "leakage_adaptation": 1e-5, **changes}
    return AdaptiveBacksteppingSlidingMode(model=SERVO, reference=reference, **options)


@pytest.fixture(scope="module", params=[(1.3, 0.7), (0.7, 1.3)], ids=["stiff-tight", "soft-leaky"])
def adaptive_run(request):
    bulk_modulus, leakage = request.param
    plant = with_model_errors(SERVO, bulk_modulus, leakage)
    controller = adaptive()
    response = simulate_tracking(plant, controller, 4.0, output_interval=1e-3)
    return request.param, controller, response


def test_adaptive_estimates_stay_inside_their_projection_bounds(adaptive_run):
    """The start transient drives β̂ onto its lower bound 0.5e9 Pa (and λ̂ onto 2.0 in one case); it never leaves
    the range by more than the integrator's error (measured overshoot ≤ 6e-8 relative; tolerance 1e-6)."""
    _, controller, response = adaptive_run
    estimates = controller.estimates(response.controller_states)
    low, high = ADAPTIVE_RANGES["bulk_modulus_range"]
    assert np.all(estimates.bulk_modulus >= low * (1 - 1e-6)) and np.all(estimates.bulk_modulus <= high * (1 + 1e-6))
    assert estimates.bulk_modulus.min() == pytest.approx(low, rel=1e-6)  # the projection did act
    low, high = ADAPTIVE_RANGES["leakage_range"]
    assert np.all(estimates.leakage_factor >= low * (1 - 1e-6)) and np.all(estimates.leakage_factor <= high * (1 + 1e-6))


def test_adaptive_estimates_converge_to_the_plant(adaptive_run):
    """Sine excitation is rich enough: after 4 s β̂ and λ̂ are within 3 % of the plant's (measured ≤ 0.9 %, ≤ 0.04 %)."""
    (bulk_modulus, leakage), controller, response = adaptive_run
    estimates = controller.estimates(response.controller_states)
    assert estimates.bulk_modulus[-1] == pytest.approx(bulk_modulus * 1e9, rel=0.03)
    assert estimates.leakage_factor[-1] == pytest.approx(leakage, rel=0.03)


def test_adaptive_tracks_no_worse_than_the_fixed_bsmc(adaptive_run):
    """30 % model error, RMS after 1 s: measured 2.7e-6 (adaptive) vs 3.0e-5 m (fixed), and 1.3e-6 vs 3.2e-5 m."""
    (bulk_modulus, leakage), controller, response = adaptive_run
    fixed = track(with_model_errors(SERVO, bulk_modulus, leakage), bsmc(SINE), 4.0, start=1.0)
    assert tracking_metrics(response, start=1.0).rms_error <= fixed.rms_error


# -- metrics and bad input --------------------------------------------------------------------------------------------
def test_chattering_measure_sees_a_switching_current():
    """A ±1 mA square wave at 200 Hz has nearly all its energy above 50 Hz (> 0.95), a 1 Hz sine none (< 1e-6)."""
    time = np.linspace(0.0, 1.0, 2001)

    def response(current):
        return TimeResponse(time=time, states=np.zeros((time.size, 1)), controller_states=np.zeros((time.size, 0)),
                            inputs=np.column_stack([current, 0 * time]), outputs=np.zeros((time.size, 1)),
                            reference=np.zeros(time.size), state_names=("position",), output_names=("position",))

    square = tracking_metrics(response(1e-3 * np.sign(np.sin(2 * np.pi * 200 * time + 0.1))))
    smooth = tracking_metrics(response(1e-3 * np.sin(2 * np.pi * time)))
    assert square.high_frequency_fraction > 0.95 and smooth.high_frequency_fraction < 1e-6
    assert square.current_variation > 100 * smooth.current_variation


@pytest.mark.parametrize("changes", [{"boundary_layer": 0.0}, {"boundary_layer": -1.0}, {"k1": 0.0},
                                     {"k3": -5.0}, {"switching_gain": -1.0}, {"switching": "sign"},
                                     {"bounds": {"k1": (0.0, 10.0)}}])
def test_bad_gains_raise_parameter_error(changes):
    with pytest.raises(ParameterError):
        bsmc(SINE, **changes)


def test_with_values_checks_the_new_gains():
    with pytest.raises(ParameterError, match="boundary_layer"):
        bsmc(SINE).with_values({"bsmc.boundary_layer": 0.0})


@pytest.mark.parametrize("changes", [{"bulk_modulus_range": (1.2e9, 2e9)}, {"leakage_range": (0.5, 0.9)},
                                     {"bulk_modulus_adaptation": -1.0}, {"projection_width": 0.0}])
def test_bad_adaptation_settings_raise_parameter_error(changes):
    with pytest.raises(ParameterError):
        adaptive(**changes)


@pytest.mark.parametrize("model", [
    dataclasses.replace(SERVO, valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, underlap_ratio=0.05)),
    dataclasses.replace(SERVO, valve=ThreeWayValve(rated_flow=0.0015, rated_current=0.05)),
    dataclasses.replace(SERVO, amplifier_gain=0.01),
], ids=["open-centre", "three-way", "voltage-input"])
def test_unsupported_models_raise_parameter_error(model):
    with pytest.raises(ParameterError, match="model"):
        bsmc(SINE, model=model)


def test_load_estimate_rejects_a_load_step_without_steady_error():
    """Holding 0.5 m against a 5 kN step at 0.2 s: with γ_F = 3e6 N/m the estimate reaches the load (measured
    5000 N) and the position returns (final error < 1 µm, measured 0); without it the law sags 8.3 mm."""
    reference = Constant(0.5)
    load = Step(5e3, time=0.2)
    ends = {}
    for gain in (0.0, 3e6):
        controller = BacksteppingSlidingMode(model=SERVO, reference=reference, **GAINS, load_adaptation=gain)
        response = simulate(SERVO, controller, reference, 1.0, load_force=load)
        ends[gain] = (response.output("position")[-1] - 0.5, response.controller_states[-1, 1])
    assert abs(ends[3e6][0]) < 1e-6 and ends[3e6][1] == pytest.approx(5e3, rel=1e-3)
    assert ends[0.0][0] < -5e-3 and ends[0.0][1] == 0.0


def test_a_negative_load_adaptation_is_refused():
    with pytest.raises(ParameterError, match="load_adaptation"):
        bsmc(SINE, load_adaptation=-1.0)
