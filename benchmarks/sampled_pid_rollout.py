"""1 s of the nonlinear Appendix-1 servo under a 1 kHz sampled PID: the compiled fixed-step rollout against scipy.

Run ``python benchmarks/sampled_pid_rollout.py``. Both sides run the same closed loop, a 10 mm step
at mid-stroke: the four-state servo (critical-centre valve with its smooth orifice law, symmetric
cylinder, 900 kg) and a Tustin PID with a filtered derivative on the position and the current
limited to ±50 mA, started at rest (the derivative filter charged, the integral empty).

* ours: :func:`~workbench.analysis.simulation.simulate` with its default fixed-step scheme (the
  whole rollout one CasADi function), timed as the bare compiled rollout (:class:`SampledRollout`,
  what replaces the scipy loop), and as ``simulate`` end to end, compiled (``jit=True``, the rollout
  built once per process) and interpreted (``jit=False``; a first run by default: one run does not pay
  for a compile);
* baseline: what a competent engineer writes — the same equations by hand on plain floats
  (checked against the model's right-hand side to 1e-12 at random states), the PID by hand (checked
  against the controller's law), and a Python loop over the samples of ``scipy.integrate.odeint``
  (LSODA, rtol 1e-8, atol 1e-10 of each state's scale) and of ``solve_ivp`` with each explicit method
  and LSODA (the problem is not stiff: the fastest mode is the 94 rad/s hydraulic resonance).

Accuracy: every sample's states against a DOP853 reference at rtol 1e-13 (at least ten steps per
sample) on the same hand-written loop, scaled by the plant's state scales; ours also against CVODES at
rtol 1e-10. Times are medians of interleaved repeats after a warm-up; the script prints the load
average, since the machine may be shared (ratios are within one run).
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
from scipy.integrate import odeint, solve_ivp

from workbench.analysis.references import Constant, Step
from workbench.analysis.simulation import (
    SampledRollout,
    fixed_step_scheme,
    rest_point,
    sample_times,
    simulate,
    start_state,
)
from workbench.controllers import PID, ServoController
from workbench.plants import (
    Fluid,
    FourWayValve,
    MassLoad,
    SymmetricCylinder,
    ValveControlledServo,
)

SERVO = ValveControlledServo(
    valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)
CONTROLLER = ServoController(pid=PID(kp=0.4, ki=1.0, kd=0.001, derivative_filter_time=0.002),
                             output_limits=(-0.05, 0.05), sample_time=1e-3)
REFERENCE = Step(0.01, initial=0.5)
DURATION = 1.0
SAMPLES = round(DURATION / CONTROLLER.sample_time)
SCALE = SERVO.state_scale
BASELINE_RTOL = 1e-8
REPEATS = 7


# -- the baseline: the Appendix-1 servo and the PID by hand, on plain floats ------------------------------------------
PS, BETA, MASS, AREA, STROKE = 21e6, 1.0e9, 900.0, 0.002, 1.0
RATED_CURRENT, LEAKAGE = 0.05, 1.2e-11
EDGE = 0.0015 / math.sqrt(70e5 / 2)  # m³/(s·√Pa): 90 L/min through two edges in series at 70 bar
PRESSURE_WIDTH, SPOOL_WIDTH = 1e4, 1e-5  # the model's regularisation widths (Pa; fraction of the rated stroke)
TS, KP, KI, KD, TF, LIMIT = 1e-3, 0.4, 1.0, 0.001, 0.002, 0.05


def _ramp(x: float) -> float:
    return 0.5 * (x + math.sqrt(x * x + SPOOL_WIDTH * SPOOL_WIDTH))


def _edge_flow(spool: float, supply_drop: float, tank_drop: float) -> float:
    """Flow into a port: the supply or the tank edge open (switched smoothly at null), plus centre leakage."""
    on_supply = 0.5 * (1.0 + math.tanh(spool / SPOOL_WIDTH))
    drop = on_supply * supply_drop + (1.0 - on_supply) * tank_drop
    return EDGE * spool * drop / (drop * drop + PRESSURE_WIDTH**2) ** 0.25 + LEAKAGE * (supply_drop - tank_drop)


def servo_rate(_t: float, x: np.ndarray, current: float) -> np.ndarray:
    """dx/dt of (position, velocity, pA, pB) with the current held."""
    position, velocity, pressure_a, pressure_b = x
    command = current / RATED_CURRENT
    spool = command - _ramp(command - 1.0) + _ramp(-command - 1.0)  # the valve saturates at the rated current
    into_a = _edge_flow(spool, PS - pressure_a, pressure_a)
    out_of_b = -_edge_flow(-spool, PS - pressure_b, pressure_b)
    return np.array([velocity, AREA * (pressure_a - pressure_b) / MASS,
                     BETA / (AREA * position) * (into_a - AREA * velocity),
                     BETA / (AREA * (STROKE - position)) * (AREA * velocity - out_of_b)])


# Tustin PID with the derivative filtered on the measurement; the integral stops while the current is clamped and
# the error pushes it further
_HALF = 0.5 * TS / TF
FILTER_POLE = (1 - _HALF) / (1 + _HALF)
FILTER_INPUT = -TS / TF / (1 + _HALF)


def pid_step(filtered: float, integral: float, reference: float, position: float) -> tuple[float, float, float]:
    """(filter state, integral, current) → the next filter state and integral, and the current now."""
    error = reference - position
    proportional_derivative = KP * error - KD / TF / (1 + _HALF) * (filtered + position)
    candidate = proportional_derivative + integral + 0.5 * TS * KI * error
    rate = 0.0 if (candidate > LIMIT and error > 0) or (candidate < -LIMIT and error < 0) else KI * error
    current = min(max(proportional_derivative + integral + 0.5 * TS * rate, -LIMIT), LIMIT)
    return FILTER_POLE * filtered + FILTER_INPUT * position, integral + TS * rate, current


def at_rest(position: float) -> tuple[float, float]:
    """The filter charged at ``position``, the integral empty."""
    return FILTER_INPUT * position / (1 - FILTER_POLE), 0.0


def scipy_rollout(integrate) -> np.ndarray:
    """Plant states at every sample: the PID by hand, ``integrate(state, t, current)`` over each sample."""
    state = SERVO.operating_point(position=0.5).state.copy()
    filtered, integral = at_rest(float(state[0]))
    states = [state]
    for k in range(SAMPLES):
        t = k * TS
        filtered, integral, current = pid_step(filtered, integral, float(REFERENCE.value(t)), float(state[0]))
        state = integrate(state, t, current)
        states.append(state)
    return np.array(states)


def with_odeint(state, t, current):
    """One sample by odeint (LSODA), atol 1e-10 of each state's scale like ours."""
    return odeint(servo_rate, state, [t, t + TS], args=(current,), rtol=BASELINE_RTOL, atol=1e-10 * SCALE,
                  tfirst=True)[-1]


def with_solve_ivp(method: str, rtol: float = BASELINE_RTOL, atol: float = 1e-10, max_step: float = math.inf):
    """One sample by ``solve_ivp`` with ``method``."""
    def integrate(state, t, current):
        return solve_ivp(servo_rate, (t, t + TS), state, method=method, args=(current,), rtol=rtol,
                         atol=atol * SCALE, max_step=max_step).y[:, -1]
    return integrate


# -- checks that both sides run the same loop ---------------------------------------------------------------------
def check_same_equations() -> float:
    """Largest relative difference of the hand right-hand side from the model's at random states and currents."""
    generator = np.random.default_rng(1)
    worst = 0.0
    for _ in range(1000):
        x = np.array([generator.uniform(0.05, 0.95), generator.uniform(-1.5, 1.5), *generator.uniform(0.2e6, 20.8e6, 2)])
        current = generator.uniform(-0.07, 0.07)
        ours, hand = SERVO.derivatives(x, [current, 0.0]), servo_rate(0.0, x, current)
        worst = max(worst, float(np.max(np.abs(hand - ours) / np.maximum(np.abs(ours), 1e-300))))
    return worst


def check_same_controller() -> float:
    """Largest difference (A) of the hand PID's current and states from the controller's law at random points,
    and of the start state."""
    generator = np.random.default_rng(2)
    p = CONTROLLER.parameter_vector
    worst = 0.0
    for _ in range(1000):
        filtered, integral = generator.uniform(-0.2, 0.2), generator.uniform(-0.06, 0.06)
        reference, position = generator.uniform(0.4, 0.6, 2)
        signals = [reference if name == "reference" else position for name in CONTROLLER.signals]
        following, current, _ = CONTROLLER.function([filtered, integral], signals, p)
        hand = pid_step(filtered, integral, reference, position)
        worst = max(worst, float(np.max(np.abs(np.r_[np.asarray(following).ravel(), float(current)] - hand))))
    start = start_state(SERVO, CONTROLLER, rest_point(SERVO, REFERENCE, Constant(0.0)), REFERENCE, Constant(0.0))
    return max(worst, float(np.max(np.abs(start[len(SCALE):] - at_rest(0.5)))))


def error(states: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """(position, worst state) error over the samples, scaled by the plant's state scales."""
    scaled = np.abs(states - reference) / SCALE
    return float(scaled[:, 0].max()), float(scaled.max())


def mean_time(function, repeats: int = 1) -> float:
    start = time.perf_counter()
    for _ in range(repeats):
        function()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    print(f"load average before: {os.getloadavg()[0]:.2f} (2-core machine: ratios are within this run)")
    print(f"hand right-hand side vs the model's, 1000 random states: largest relative difference "
          f"{check_same_equations():.1e}")
    print(f"hand PID vs the controller's law and start state, 1000 random points: largest difference "
          f"{check_same_controller():.1e} A")

    reference = scipy_rollout(with_solve_ivp("DOP853", rtol=1e-13, atol=1e-13, max_step=TS / 10))
    cvodes = simulate(SERVO, CONTROLLER, REFERENCE, DURATION, method="cvodes", rtol=1e-10, atol=1e-10).states
    times = sample_times(DURATION, CONTROLLER.sample_time)
    point = rest_point(SERVO, REFERENCE, Constant(0.0))
    scheme = fixed_step_scheme(SERVO, point, CONTROLLER.sample_time)
    start = start_state(SERVO, CONTROLLER, point, REFERENCE, Constant(0.0))
    rollout = SampledRollout(SERVO, CONTROLLER, REFERENCE, Constant(0.0), times, scheme, jit=True)
    parameters = CONTROLLER.parameter_vector
    contenders = {
        "ours: compiled rollout": (lambda: rollout(start, parameters), 200),
        "ours: simulate, compiled": (lambda: simulate(SERVO, CONTROLLER, REFERENCE, DURATION, jit=True), 10),
        "ours: simulate, interpreted": (lambda: simulate(SERVO, CONTROLLER, REFERENCE, DURATION, jit=False), 10),
        "odeint (LSODA) per sample": (lambda: scipy_rollout(with_odeint), 1),
        **{f"solve_ivp {m} per sample": (lambda m=m: scipy_rollout(with_solve_ivp(m)), 1)
           for m in ("RK45", "DOP853", "LSODA")},
    }
    results = {name: function() for name, (function, _) in contenders.items()}  # warm-up (and the compile)
    samples = {name: [] for name in contenders}
    for _ in range(REPEATS):  # interleaved
        for name, (function, repeats) in contenders.items():
            samples[name].append(mean_time(function, repeats))
    medians = {name: float(np.median(values)) for name, values in samples.items()}

    plant_states = {name: result.states if hasattr(result, "states") else result for name, result in results.items()}
    ours_states = plant_states["ours: compiled rollout"] = results["ours: compiled rollout"][:, :len(SCALE)] * SCALE
    accuracy = {name: error(states, reference) for name, states in plant_states.items()}
    print(f"\nours: {scheme.method} x {scheme.substeps} substeps per 1 ms sample (fastest mode "
          f"{scheme.fastest_mode:.1f} rad/s), compiled: {rollout.compiled}; against CVODES rtol 1e-10: "
          f"position {error(ours_states, cvodes)[0]:.1e}, worst state {error(ours_states, cvodes)[1]:.1e}")
    print(f"{'':40s} {'median':>10s} {'real time':>10s} {'position err':>13s} {'worst err':>10s}")
    for name in contenders:
        position, worst = accuracy[name]
        print(f"{name:40s} {medians[name] * 1e3:8.2f} ms {DURATION / medians[name]:9.0f}x "
              f"{position:13.1e} {worst:10.1e}")
    odeint_time = medians["odeint (LSODA) per sample"]
    best_scipy = min((medians[n], n) for n in contenders if not n.startswith("ours"))
    for name in (n for n in contenders if n.startswith("ours")):
        print(f"{name}: {odeint_time / medians[name]:.1f}x odeint, {best_scipy[0] / medians[name]:.1f}x the "
              f"fastest scipy loop ({best_scipy[1]})")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
