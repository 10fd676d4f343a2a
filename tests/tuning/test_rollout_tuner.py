"""The rollout tuner: time-domain tuning on the nonlinear servo, certified by the CVODES simulation.

Plant: the Appendix-1 servo (rydberg_ch8-9_appendix.md §3.0, static valve); reference 0.05 m at 1 Hz about
mid-stroke starting at rest. The numbers next to the assertions were measured when the tests were written;
the tolerances are stated with them. Wall times are never asserted.
"""

import dataclasses
import math
from types import SimpleNamespace

import casadi as ca
import pytest

from workbench.analysis.comparison import with_model_errors
from workbench.analysis.references import Sine
from workbench.analysis.tracking import simulate_tracking, tracking_metrics
from workbench.controllers import PID, ServoController
from workbench.controllers.adaptive_sliding_mode import AdaptiveBacksteppingSlidingMode
from workbench.controllers.parameters import Parameter
from workbench.controllers.sliding_mode import BacksteppingSlidingMode
from workbench.errors import ConvergenceError, ParameterError
from workbench.plants import Fluid, FourWayValve, MassLoad, SymmetricCylinder, ValveControlledServo
from workbench.tuning.rollout_tuner import RolloutResult, RolloutTuner

SERVO = ValveControlledServo(
    valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)
SINE = Sine(amplitude=0.05, frequency=2 * math.pi, offset=0.5, phase=-math.pi / 2)
#: the hand gains of tests/controllers/test_sliding_mode.py (k₁, k₂, k₃ 1/s, η N/s, φ N) ...
HAND = dict(k1=20.0, k2=40.0, k3=200.0, switching_gain=1e5, boundary_layer=500.0)
#: ... and the tuner's start, k₁..k₃ five times too low, with bounds five times above the hand gains
POOR = {**HAND, "k1": 4.0, "k2": 8.0, "k3": 40.0}
BOUNDS = {"k1": (1.0, 100.0), "k2": (1.0, 200.0), "k3": (1.0, 1000.0)}
#: 1 s, 2 ms samples of 4 RK4 steps (refined to 5 for the tuned gains)
TUNER = RolloutTuner(horizon=1.0, sample_time=2e-3, substeps=4)
PID_TUNER = RolloutTuner(horizon=2.0, sample_time=2e-3, substeps=2)


def pid(kp_upper: float) -> ServoController:
    """A poor PID start (kp = 0.1 A/m, ki = 0.05 A/(m·s)); the margin-tuned kp is 0.46 A/m, critical 0.93 A/m."""
    return ServoController(pid=PID(kp=0.1, ki=0.05, bounds={"kp": (0.01, kp_upper), "ki": (1e-3, 10.0)}),
                           output_limits=(-0.05, 0.05))


@pytest.fixture(scope="module")
def bsmc_result():
    start = BacksteppingSlidingMode(model=SERVO, reference=SINE, bounds=BOUNDS, **POOR)
    return TUNER.tune(SERVO, start)


@pytest.fixture(scope="module")
def pid_result():
    return PID_TUNER.tune(SERVO, pid(0.8), SINE)


# -- BSMC -------------------------------------------------------------------------------------------------------
def test_bsmc_certified_rms_error_falls_from_the_poor_start(bsmc_result):
    """Certified RMS over 1 s: 4.86e-4 m → 5.1e-7 m, a factor 956 (asserted ≥ 500), 34 IPOPT iterations."""
    assert bsmc_result.success, bsmc_result.message
    assert bsmc_result.initial_certified.rms_error == pytest.approx(4.86e-4, rel=0.01)
    assert bsmc_result.improvement >= 500.0
    assert bsmc_result.iterations > 0 and bsmc_result.wall_time_s > 0


def test_bsmc_tuned_gains_beat_the_hand_gains(bsmc_result):
    """The hand gains give 2.04e-5 m RMS over 1 s on the CVODES simulation; the tuned ones 40× less (asserted 10×)."""
    hand = BacksteppingSlidingMode(model=SERVO, reference=SINE, **HAND)
    measured = tracking_metrics(simulate_tracking(SERVO, hand, 1.0, output_interval=2e-3)).rms_error
    assert bsmc_result.certified.rms_error * 10.0 <= measured


def test_bsmc_rollout_agrees_with_the_certificate(bsmc_result):
    """Rollout ISE 2.58098e-13 vs certified 2.58090e-13 m²·s (asserted within 1 %); both reported, side by side."""
    assert bsmc_result.rollout_ise == pytest.approx(bsmc_result.certified.ise, rel=0.01)
    assert bsmc_result.rollout_objective >= bsmc_result.rollout_ise
    assert bsmc_result.initial_rollout_objective > bsmc_result.rollout_objective


def test_bsmc_rollout_is_refined_for_the_faster_tuned_loop(bsmc_result):
    """Higher gains speed the loop up: 4 substeps resolve the start, the tuned loop needs 5 (re-solved)."""
    assert bsmc_result.substeps == 5


def test_bsmc_ends_at_the_gain_bounds_and_keeps_the_fixed_parameters(bsmc_result):
    """Model = plant: higher gains only help, so k₁..k₃ end at their upper bounds; η and φ are not tuned."""
    assert set(bsmc_result.at_bounds) == {"bsmc.k1", "bsmc.k2", "bsmc.k3"}
    assert bsmc_result.values["bsmc.k3"] == pytest.approx(1000.0, rel=1e-3)
    assert bsmc_result.values["bsmc.switching_gain"] == HAND["switching_gain"]
    assert all(row["passed"] for row in bsmc_result.requested_vs_achieved())


def test_adaptive_bsmc_is_tuned_too():
    """The adaptive variant (estimates as controller states), 0.5 s: certified RMS 6.05e-4 → 7.0e-7 m
    (asserted < 1e-5 m); the faster tuned loop refines the rollout to 10 substeps."""
    start = AdaptiveBacksteppingSlidingMode(model=SERVO, reference=SINE, bulk_modulus_range=(0.5e9, 2e9),
                                            leakage_range=(0.5, 2.0), bulk_modulus_adaptation=1e-5,
                                            leakage_adaptation=1e-5, bounds=BOUNDS, **POOR)
    result = dataclasses.replace(TUNER, horizon=0.5, substeps=5).tune(SERVO, start)
    assert result.success, result.message
    assert result.certified.rms_error < 1e-5 < result.initial_certified.rms_error


# -- PID: the same tuner, another controller -------------------------------------------------------------------------
def test_pid_certified_rms_error_falls(pid_result):
    """kp ≤ 0.8 A/m (below the 0.93 A/m critical gain): RMS over 2 s 36.5 mm → 10.3 mm, factor 3.5 (asserted ≥ 3);
    kp at its bound, ki at its lower bound (integral action does not help a 1 Hz sine within 2 s)."""
    assert pid_result.success, pid_result.message
    assert pid_result.improvement >= 3.0
    assert pid_result.values["pid.kp"] == pytest.approx(0.8, rel=1e-3)
    assert pid_result.certified.locally_stable


def test_certificate_rejects_a_design_unstable_in_its_local_linearization():
    """kp up to 10 A/m: the rollout ISE prefers kp = 1.84 A/m (RMS 4.7 mm over 2 s, a bounded limit cycle), but the
    linearized loop is unstable: success is False and the message says why."""
    result = PID_TUNER.tune(SERVO, pid(10.0), SINE)
    assert result.values["pid.kp"] > 0.93
    assert not result.certified.locally_stable and not result.success
    assert "local linearization is unstable" in result.message


def test_unmet_rms_target_is_reported_from_the_certificate():
    """Requested 1 mm RMS; the certified 10.3 mm fails the row, so the result is not a success."""
    result = dataclasses.replace(PID_TUNER, target_rms_error=1e-3).tune(SERVO, pid(0.8), SINE)
    row = next(row for row in result.requested_vs_achieved() if row["quantity"] == "rms_error")
    assert row["requested"] == 1e-3 and row["achieved"] == result.certified.rms_error and not row["passed"]
    assert not result.success and "rms_error" in result.message


def test_result_round_trips_through_json(pid_result):
    assert RolloutResult.from_json(pid_result.to_json()) == pid_result


# -- bad input --------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("changes, field", [
    ({"horizon": 0.0}, "horizon"), ({"horizon": -1.0}, "horizon"), ({"sample_time": 0.0}, "sample_time"),
    ({"sample_time": 0.6}, "sample_time"), ({"substeps": 0}, "substeps"), ({"substeps": 1.5}, "substeps"),
    ({"current_weight": -1.0}, "current_weight"), ({"current_limit": 0.0}, "current_limit"),
    ({"max_iterations": 0}, "max_iterations"),
])
def test_bad_settings_raise_parameter_error(changes, field):
    with pytest.raises(ParameterError, match=field):
        RolloutTuner(**{"horizon": 1.0, "sample_time": 1e-3, **changes})


def test_no_tunable_parameter_raises_parameter_error():
    with pytest.raises(ParameterError, match="at least one parameter with tuning bounds"):
        TUNER.tune(SERVO, BacksteppingSlidingMode(model=SERVO, reference=SINE, **HAND))


def test_bounds_lower_above_upper_raise_parameter_error():
    """The controllers refuse such bounds themselves; the tuner checks any Controller's parameters again."""
    controller = SimpleNamespace(parameters=(Parameter("k", 1.0, 2.0, 1.0, "1/s"),))
    with pytest.raises(ParameterError, match="bounds of k"):
        TUNER.tune(SERVO, controller, SINE)


def test_too_coarse_rollout_step_names_the_step_and_the_stable_limit():
    start = BacksteppingSlidingMode(model=SERVO, reference=SINE, bounds=BOUNDS, **POOR)
    coarse = RolloutTuner(horizon=1.0, sample_time=0.02, substeps=1)
    with pytest.raises(ParameterError, match=r"sample_time/substeps = 0\.02 .*<= [0-9.e-]+ s, 0\.5/\|λ\|max"):
        coarse.tune(SERVO, start)


def test_reference_other_than_the_carried_one_raises_parameter_error():
    start = BacksteppingSlidingMode(model=SERVO, reference=SINE, bounds=BOUNDS, **POOR)
    with pytest.raises(ParameterError, match="reference"):
        TUNER.tune(SERVO, start, dataclasses.replace(SINE, amplitude=0.1))


def test_missing_reference_raises_parameter_error():
    with pytest.raises(ParameterError, match="reference"):
        TUNER.tune(SERVO, pid(0.8))


def test_sampled_controller_raises_parameter_error():
    with pytest.raises(ParameterError, match="sample_time"):
        TUNER.tune(SERVO, dataclasses.replace(pid(0.8), sample_time=1e-3), SINE)


@dataclasses.dataclass(frozen=True)
class _BrokenProfile:
    """At rest at 0.5 m, then not a number from 0.5 s on."""

    breakpoints = ()

    def value(self, time):
        return 0.5 + ca.if_else(time < 0.5, 0.0, math.nan)


def test_rollout_that_is_not_finite_raises_convergence_error():
    with pytest.raises(ConvergenceError, match="not finite"):
        TUNER.tune(SERVO, pid(0.8), _BrokenProfile())


def test_robust_tuning_certifies_every_plant():
    """BSMC tuned over the nominal servo and two ±30 % plants (βe and leakage): one certificate per extra plant,
    and the requested-vs-achieved rows (no worse than the start) hold on each."""
    plants = (with_model_errors(SERVO, 1.3, 0.7), with_model_errors(SERVO, 0.7, 1.3))
    start = BacksteppingSlidingMode(model=SERVO, reference=SINE, bounds=BOUNDS, **POOR)
    result = RolloutTuner(horizon=0.5, sample_time=2e-3, substeps=4).tune(SERVO, start, plants=plants)
    assert len(result.scenario_certified) == 2
    assert result.success, result.message
    assert all(c.rms_error < result.initial_certified.rms_error / 10 for c in result.scenario_certified)
    assert sum(row["quantity"].startswith("rms_error") for row in result.requested_vs_achieved()) == 3
    assert RolloutResult.from_json(result.to_json()) == result
