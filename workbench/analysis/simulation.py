"""Nonlinear closed-loop simulation of a servo plant with a continuous or sampled controller.

The plant's nonlinear ODE and the controller law are joined in CasADi and integrated with
CVODES (BDF, tolerances ``rtol``/``atol`` on scaled states):

* continuous controller — one augmented ODE, the integrator restarted at every breakpoint
  of the reference and disturbance profiles;
* sampled controller — a zero-order hold: at each sample the controller reads the plant
  outputs and updates, the plant is integrated over one sample with the current held; the
  whole rollout is a single CasADi ``mapaccum`` over the samples.

Disturbances (load force) are evaluated continuously for a continuous controller and held
per sample for a sampled one.
"""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.analysis.references import Constant, Profile
from workbench.controllers.protocol import Controller
from workbench.errors import ParameterError, SolverError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_current_input, require_positive


@dataclass(frozen=True)
class StepMetrics:
    """Step-response measures of one output (SI units, times in s).

    Attributes
    ----------
    rise_time : float
        10 % → 90 % of the change.
    overshoot : float
        Peak beyond the final target, as a fraction of the change (0 if none).
    settling_time : float
        Last time the output is outside ±``band`` of the change around the target.
    steady_state_error : float
        Target minus the final value.
    peak : float
        Extreme value in the direction of the change.
    """

    rise_time: float
    overshoot: float
    settling_time: float
    steady_state_error: float
    peak: float


@dataclass(frozen=True)
class TimeResponse:
    """A simulated closed-loop response.

    Attributes
    ----------
    time : ndarray, shape (N,)
    states : ndarray, shape (N, n)
        Plant states, named ``state_names``.
    controller_states : ndarray, shape (N, m)
    inputs : ndarray, shape (N, 2)
        Valve current (after saturation) and load force.
    outputs : ndarray, shape (N, p)
        Plant outputs, named ``output_names``.
    reference : ndarray, shape (N,)
    """

    time: np.ndarray
    states: np.ndarray
    controller_states: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    reference: np.ndarray
    state_names: tuple[str, ...]
    output_names: tuple[str, ...]

    def output(self, name: str) -> np.ndarray:
        """One output (or ``current`` / ``load_force``) over time."""
        if name == "current":
            return self.inputs[:, 0]
        if name == "load_force":
            return self.inputs[:, 1]
        return self.outputs[:, self.output_names.index(name)]

    def step_metrics(self, initial: float, target: float, output: str = "position", band: float = 0.02) -> StepMetrics:
        """Rise, overshoot, settling and steady-state error of ``output`` for a step ``initial → target``."""
        y = self.output(output)
        change = target - initial
        if change == 0:
            raise ValueError("step_metrics needs a non-zero step")
        progress = (y - initial) / change
        rise_start = np.argmax(progress >= 0.1)
        rise_end = np.argmax(progress >= 0.9)
        rise = self.time[rise_end] - self.time[rise_start] if progress.max() >= 0.9 else np.inf
        outside = np.nonzero(np.abs(progress - 1.0) > band)[0]
        settling = self.time[outside[-1] + 1] if outside.size and outside[-1] + 1 < y.size else (
            np.inf if outside.size else self.time[0])
        return StepMetrics(
            rise_time=float(rise), overshoot=float(max(progress.max() - 1.0, 0.0)),
            settling_time=float(settling), steady_state_error=float(target - y[-1]),
            peak=float(initial + progress.max() * change),
        )


#: the instant the start of a run is taken at: just before t = 0, so a step at t = 0 starts from its initial value
BEFORE = -1e-12


def controller_signals(servo: ValveControlledServo, controller: Controller, outputs, reference):
    """The controller's signals, in its order (reference first), from the plant ``outputs`` (numbers or CasADi)."""
    values = {name: outputs[servo.output_names.index(name)] for name in controller.signals if name != "reference"}
    values["reference"] = reference
    return ca.vertcat(*[values[name] for name in controller.signals])


def simulate(
    servo: ValveControlledServo,
    controller: Controller,
    reference: Profile,
    duration: float,
    *,
    load_force: Profile = Constant(0.0),
    initial: OperatingPoint | None = None,
    output_interval: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
) -> TimeResponse:
    """Simulate ``controller`` on the nonlinear ``servo`` for ``duration`` seconds.

    Parameters
    ----------
    servo : ValveControlledServo
        Its first input must be the valve current.
    controller : Controller
        E.g. :class:`~workbench.controllers.ServoController`.
    reference : profile
        Position command, m.
    duration : float
        s.
    load_force : profile
        External load force, N.
    initial : OperatingPoint, optional
        Plant start; default the steady state at the reference's initial value and load.
    output_interval : float, optional
        Output spacing for a continuous controller (default duration/1000); a sampled
        controller reports every sample.
    rtol, atol : float
        CVODES tolerances (``atol`` applies to states scaled by the plant's ``state_scale``).

    Returns
    -------
    TimeResponse
    """
    initial = start_point("simulate", servo, reference, load_force, duration,
                          controller.sample_time if controller.sampled else None, initial)
    scale = servo.state_scale
    n, m = len(servo.state_names), len(controller.state_names)
    p = controller.parameter_vector

    xs, xc, t = ca.SX.sym("x", n), ca.SX.sym("xc", m), ca.SX.sym("t")
    x = xs * scale  # integrate scaled plant states
    force = load_force.value(t)
    outputs = servo.function(x, ca.vertcat(0.0, force))[1]
    signals = controller_signals(servo, controller, outputs, reference.value(t))
    controller_next, current, _ = controller.function(xc, signals, p)
    plant_rate = servo.function(x, ca.vertcat(current, force))[0] / scale
    options = cvodes_options(rtol, atol)
    start = start_state(servo, controller, initial, reference, load_force)
    unit = getattr(getattr(servo, "actuator", None), "position_unit", "")
    with solver_errors(f"the nonlinear simulation from x = {float(initial.state[0]):g}{f' {unit}' if unit else ''} "
                       f"over {duration:g} s"):
        if controller.sampled:
            trajectory, times = _rollout_sampled(servo, controller, reference, load_force, duration, start, options)
        else:
            dae = {"t": t, "x": ca.vertcat(xs, xc), "ode": ca.vertcat(plant_rate, controller_next)}
            trajectory, times = _integrate_continuous(dae, reference, load_force, duration, start, options,
                                                      output_interval or duration / 1000)
        return _response(servo, controller, reference, load_force, times, trajectory)


#: what a CVODES return flag means for a closed-loop run
_CVODES_FLAGS = {
    "CV_TOO_MUCH_WORK": "more internal steps than max_num_steps in one output interval: the closed loop is too stiff "
                        "or too fast for its duration (check ωh, the valve bandwidth and the gains)",
    "CV_CONV_FAILURE": "the corrector failed to converge repeatedly: the state left the plant's valid region (a "
                       "pressure beyond the supply, an empty chamber)",
    "CV_ERR_FAILURE": "the error test failed repeatedly: the solution is not smooth enough to follow (check the gains "
                      "and the current limits)",
    "CV_TOO_CLOSE": "the output interval is too short for CVODES",
}


@contextlib.contextmanager
def solver_errors(run: str):
    """Raise :class:`~workbench.errors.SolverError` naming ``run`` and CVODES' status for a CasADi solver failure
    inside the block (CasADi raises RuntimeError; its text names the flag)."""
    try:
        yield
    except RuntimeError as error:
        flag = re.search(r'returned "(\w+)"', str(error))
        status = flag.group(1) if flag else "failed"
        raise SolverError(f"{run}: CVODES {status}: {_CVODES_FLAGS.get(status, str(error).splitlines()[-1])}") from error


def start_point(owner: str, servo: ValveControlledServo, reference: Profile, load_force: Profile, duration: float,
                sample_time: float | None, initial: OperatingPoint | None) -> OperatingPoint:
    """Check a closed-loop run and return where the plant starts: ``initial``, or by default the steady state at
    the reference's and the load's values just before t = 0 (so a step at t = 0 starts from its initial value)."""
    require_positive(owner, "duration", duration, "s")
    require_current_input(servo, owner)
    if sample_time is not None and sample_time > duration:
        raise ParameterError("sample_time", sample_time, f"<= the duration {duration:g} s", owner)
    return initial if initial is not None else rest_point(servo, reference, load_force)


def rest_point(servo: ValveControlledServo, reference: Profile, load_force: Profile) -> OperatingPoint:
    """The steady state at the reference's and the load's values just before t = 0."""
    return servo.operating_point(position=float(reference.value(BEFORE)), load_force=float(load_force.value(BEFORE)))


def start_state(servo: ValveControlledServo, controller: Controller, initial: OperatingPoint, reference: Profile,
                load_force: Profile) -> np.ndarray:
    """Scaled plant states at ``initial`` and the controller's :meth:`initial_state` for the signals just before
    t = 0: the start vector of the closed-loop ODE."""
    outputs = servo.function(initial.state, ca.vertcat(0.0, float(load_force.value(BEFORE))))[1]
    signals = controller_signals(servo, controller, outputs, float(reference.value(BEFORE)))
    at_rest = np.asarray(controller.initial_state(np.asarray(signals, dtype=float).ravel()), dtype=float)
    return np.concatenate([initial.state / servo.state_scale, at_rest])


def _integrate_continuous(dae, reference, load_force, duration, start, options, interval):
    times = np.linspace(0.0, duration, int(round(duration / interval)) + 1)
    cuts = sorted({0.0, duration, *[b for b in (*reference.breakpoints, *load_force.breakpoints) if 0 < b < duration]})
    grid = np.unique(np.concatenate([times, cuts]))
    states, state = [start], start
    for low, high in zip(cuts[:-1], cuts[1:]):
        segment = grid[(grid > low) & (grid <= high)]
        integrator = ca.integrator("segment", "cvodes", dae, low, segment, options)
        result = np.asarray(integrator(x0=state)["xf"])
        states.extend(result.T)
        state = result[:, -1]
    return np.array(states), grid


def integrate_ode(x: ca.SX, ode: ca.SX, x0: np.ndarray, times: np.ndarray, rtol: float = 1e-9,
                  atol: float = 1e-10) -> np.ndarray:
    """States (columns, in the variables ``x``) of ``ẋ = ode(x)`` from ``x0`` at ``times`` (from 0) by CVODES: the
    open-loop runs of the examples, with the inputs held inside ``ode``."""
    flow = ca.integrator("flow", "cvodes", {"x": x, "ode": ode}, 0.0, np.asarray(times)[1:],
                         {**cvodes_options(rtol, atol), "max_num_steps": 1_000_000})
    with solver_errors(f"the open-loop run over {float(np.asarray(times)[-1]):g} s"):
        return np.hstack([np.asarray(x0, dtype=float)[:, None], np.asarray(flow(x0=x0)["xf"])])


def cvodes_options(rtol: float, atol: float) -> dict:
    """CVODES settings of the closed-loop simulators (``atol`` on the scaled states): the work per output interval
    is bounded by ``max_num_steps``, and SUNDIALS' own warnings are not printed (a failure raises instead)."""
    return {"abstol": atol, "reltol": rtol, "max_num_steps": 100000, "disable_internal_warnings": True}


#: the most samples one sampled run may have (a sampled rollout is one CasADi mapaccum over them)
MAX_SAMPLES = 1_000_000


def sample_times(duration: float, step: float) -> np.ndarray:
    """The sample instants 0, Ts, … of a sampled run of ``duration`` s (the last one at or just before it).

    Raises
    ------
    ParameterError
        More than :data:`MAX_SAMPLES` samples.
    """
    count = int(np.floor(duration / step + 1e-9))
    if not count <= MAX_SAMPLES:
        raise ParameterError("duration", duration, f"at most {MAX_SAMPLES} samples of {step:g} s "
                             f"({MAX_SAMPLES * step:g} s)", "sampled simulation")
    return np.arange(count + 1) * step


def hold_integrator(servo: ValveControlledServo, step: float, options: dict) -> ca.Function:
    """CVODES over one sample of the servo in scaled states with its inputs ``p = (current, load force)`` held."""
    xs, u = ca.SX.sym("x", len(servo.state_names)), ca.SX.sym("u", 2)
    ode = servo.function(xs * servo.state_scale, u)[0] / servo.state_scale
    return ca.integrator("hold", "cvodes", {"x": xs, "p": u, "ode": ode}, 0.0, step, options)


def _rollout_sampled(servo, controller, reference, load_force, duration, start, options):
    step = controller.sample_time
    times = sample_times(duration, step)
    count = times.size - 1
    n = len(servo.state_names)
    scale = servo.state_scale
    flow = hold_integrator(servo, step, options)
    augmented, time = ca.MX.sym("z", start.size), ca.MX.sym("t")
    plant, ctrl = augmented[:n], augmented[n:]
    force = load_force.value(time)
    outputs = servo.function(plant * scale, ca.vertcat(0.0, force))[1]
    signals = controller_signals(servo, controller, outputs, reference.value(time))
    ctrl_next, current, _ = controller.function(ctrl, signals, controller.parameter_vector)
    plant_next = flow(x0=plant, p=ca.vertcat(current, force))["xf"]
    one = ca.Function("sample", [augmented, time], [ca.vertcat(plant_next, ctrl_next)])
    rollout = one.mapaccum("rollout", count)
    result = np.asarray(rollout(start, times[:-1].reshape(1, -1)))
    return np.vstack([start, result.T]), times


def _response(servo, controller, reference, load_force, times, trajectory) -> TimeResponse:
    """Outputs, current and profiles along a trajectory, evaluated in one mapped CasADi call."""
    n = len(servo.state_names)
    scale = servo.state_scale
    states = trajectory[:, :n] * scale
    x, xc, t = ca.SX.sym("x", n), ca.SX.sym("xc", len(controller.state_names)), ca.SX.sym("t")
    force, ref = load_force.value(t), reference.value(t)
    measured = servo.function(x, ca.vertcat(0.0, force))[1]
    current = controller.function(xc, controller_signals(servo, controller, measured, ref), controller.parameter_vector)[1]
    outputs = servo.function(x, ca.vertcat(current, force))[1]
    evaluate = ca.Function("along", [x, xc, t], [ca.vertcat(current, force, ref), outputs]).map(len(times))
    signals, outputs = (np.asarray(v).T for v in evaluate(states.T, trajectory[:, n:].T, np.reshape(times, (1, -1))))
    return TimeResponse(
        time=np.asarray(times), states=states, controller_states=trajectory[:, n:], inputs=signals[:, :2],
        outputs=outputs, reference=signals[:, 2], state_names=servo.state_names, output_names=servo.output_names,
    )
