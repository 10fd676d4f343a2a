"""1 s of the nonlinear Appendix-1 servo under a 1 kHz sampled PID: CasADi rollout against scipy ``solve_ivp``.

Run ``python benchmarks/sampled_pid_rollout.py``. Both integrate the same plant (the compiled
nonlinear servo model) with the same zero-order-hold PID: workbench's ``simulate`` builds one
CasADi ``mapaccum`` over the 1000 samples with CVODES inside; the baseline is what a user would
write, a Python loop of ``scipy.integrate.solve_ivp`` calls, one per sample, with LSODA and with
BDF. The script prints each time, the speed-up over the faster scipy method, and the largest
relative difference of the final plant states
(relative to each state, or to its typical scale where the state is near zero).
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp

from workbench.analysis.references import Step
from workbench.analysis.simulation import simulate
from workbench.controllers import PID, ServoController
from workbench.plants import Fluid, FourWayValve, MassLoad, SymmetricCylinder, ValveControlledServo

SERVO = ValveControlledServo(
    valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    fluid=Fluid(bulk_modulus=1.0e9), supply_pressure=21e6, transducer_gain=10.0)
CONTROLLER = ServoController(pid=PID(kp=0.4, ki=1.0, kd=0.001, derivative_filter_time=0.002),
                             output_limits=(-0.05, 0.05), sample_time=1e-3)
REFERENCE = Step(0.01, initial=0.5)
DURATION = 1.0
TOLERANCE = 1e-10  # rtol and (scaled) atol of every integrator


def scipy_rollout(method: str) -> np.ndarray:
    """The baseline: one ``solve_ivp`` per sample with the current held, same controller law."""
    point = SERVO.operating_point(position=0.5)
    state, ctrl = point.state.copy(), np.zeros(len(CONTROLLER.state_names))
    params = CONTROLLER.parameter_vector
    for k in range(int(round(DURATION / CONTROLLER.sample_time))):
        t = k * CONTROLLER.sample_time
        y = SERVO.outputs(state, [0.0, 0.0])
        signals = [REFERENCE.value(t) if name == "reference" else y[SERVO.output_names.index(name)]
                   for name in CONTROLLER.signals]
        nxt, current, _ = CONTROLLER.function(ctrl, signals, params)
        ctrl, current = np.asarray(nxt).ravel(), float(current)
        solution = solve_ivp(lambda _, x: SERVO.derivatives(x, [current, 0.0]), (t, t + CONTROLLER.sample_time),
                             state, method=method, rtol=TOLERANCE, atol=TOLERANCE * SERVO.state_scale)
        state = solution.y[:, -1]
    return state


def main() -> None:
    simulate(SERVO, CONTROLLER, REFERENCE, 0.01)  # warm-up of the CasADi plugins
    start = time.perf_counter()
    response = simulate(SERVO, CONTROLLER, REFERENCE, DURATION, rtol=TOLERANCE, atol=TOLERANCE)
    ours = time.perf_counter() - start
    final = response.states[-1]
    times, differences = {}, {}
    for method in ("LSODA", "BDF"):
        start = time.perf_counter()
        reference = scipy_rollout(method)
        times[method] = time.perf_counter() - start
        # relative to each state's magnitude, or its typical scale where it passes near zero (velocity at rest)
        differences[method] = float(np.max(np.abs(final - reference) / np.maximum(np.abs(reference), SERVO.state_scale)))
    print(f"workbench simulate (CasADi mapaccum + CVODES): {ours * 1e3:8.1f} ms")
    for method in times:
        print(f"scipy solve_ivp {method:5s} per-sample loop:      {times[method] * 1e3:8.1f} ms,"
              f" final-state relative difference {differences[method]:.1e}")
    fastest = min(times.values())
    print(f"speed-up over the faster scipy method: {fastest / ours:.1f}x")


if __name__ == "__main__":
    main()
