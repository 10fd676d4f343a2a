"""Nonlinear closed-loop simulation of a servo plant with a continuous or sampled controller.

The plant's nonlinear ODE and the controller law are joined in CasADi and integrated with
CVODES (BDF, tolerances ``rtol``/``atol`` on scaled states):

* continuous controller — one augmented ODE, the integrator restarted at every breakpoint
  of the reference and disturbance profiles;
* sampled controller — a zero-order hold: at each sample the controller reads the plant
  outputs and updates, the plant is integrated over one sample with the current held; the
  whole rollout is a single CasADi ``mapaccum`` over the samples. By default each sample takes
  a fixed number of substeps of RK4, or of the L-stable Rosenbrock method Rodas3 for a stiff
  plant, the count chosen from the plant's fastest mode at the start (:func:`fixed_step_scheme`),
  and the rollout is compiled to C where that pays (:class:`SampledRollout`); CVODES over each
  sample (``method="cvodes"``) is the certifying reference.

Disturbances (load force) are evaluated continuously for a continuous controller and held
per sample for a sampled one.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import re
import shutil
import tempfile
from collections import OrderedDict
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
    method: str | None = None,
    jit: bool | None = None,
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
        CVODES tolerances (``atol`` applies to states scaled by the plant's ``state_scale``); ``rtol`` also
        sets the accuracy of the fixed-step scheme (:func:`fixed_step_scheme`).
    method : {"fixed_step", "cvodes"}, optional
        How a sampled loop is integrated between its samples: ``"fixed_step"``, the default, is one
        :class:`SampledRollout` of the :func:`fixed_step_scheme` chosen at the start point; ``"cvodes"`` is
        CVODES over each sample, the certifying reference. The default takes CVODES for a plant that would
        need more than :data:`MAX_SUBSTEPS` substeps per sample, and a fixed-step run that leaves the finite
        numbers (a plant much stiffer along the run than at its start) is repeated by CVODES. A continuous
        controller is always integrated by CVODES.
    jit : bool, optional
        Compile the fixed-step rollout to C (see :class:`SampledRollout`; no effect without a C compiler):
        by default when the run's own work pays for the compile, ``True`` always, ``False`` never.

    Returns
    -------
    TimeResponse

    Raises
    ------
    ParameterError
        An unknown ``method``, ``"fixed_step"`` for a continuous controller or for a plant that needs more
        than :data:`MAX_SUBSTEPS` substeps per sample.
    """
    initial = start_point("simulate", servo, reference, load_force, duration,
                          controller.sample_time if controller.sampled else None, initial)
    if method not in (None, *SAMPLED_METHODS):
        raise ParameterError("method", method, f"one of {SAMPLED_METHODS}", "simulate")
    if method == "fixed_step" and not controller.sampled:
        raise ParameterError("method", method, "'cvodes' for a continuous controller (a fixed-step scheme is for "
                             "sampled loops)", "simulate")
    options = cvodes_options(rtol, atol)
    start = start_state(servo, controller, initial, reference, load_force)
    unit = getattr(getattr(servo, "actuator", None), "position_unit", "")
    with solver_errors(f"the nonlinear simulation from x = {float(initial.state[0]):g}{f' {unit}' if unit else ''} "
                       f"over {duration:g} s"):
        if controller.sampled:
            return _simulate_sampled(servo, controller, reference, load_force, duration, start, options, initial,
                                     rtol, method, jit)
        trajectory, times = _integrate_continuous(_closed_loop_dae(servo, controller, reference, load_force),
                                                  reference, load_force, duration, start, options,
                                                  output_interval or duration / 1000)
        return _response(servo, controller, reference, load_force, times, trajectory)


def _closed_loop_dae(servo, controller, reference, load_force) -> dict:
    """The continuous closed loop as a CasADi ODE in the scaled plant states and the controller states."""
    scale = servo.state_scale
    xs, xc, t = ca.SX.sym("x", len(servo.state_names)), ca.SX.sym("xc", len(controller.state_names)), ca.SX.sym("t")
    x = xs * scale  # integrate scaled plant states
    force = load_force.value(t)
    outputs = servo.function(x, ca.vertcat(0.0, force))[1]
    signals = controller_signals(servo, controller, outputs, reference.value(t))
    controller_next, current, _ = controller.function(xc, signals, controller.parameter_vector)
    plant_rate = servo.function(x, ca.vertcat(current, force))[0] / scale
    return {"t": t, "x": ca.vertcat(xs, xc), "ode": ca.vertcat(plant_rate, controller_next)}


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
    is bounded by ``max_num_steps``, and neither SUNDIALS' warnings nor CasADi's (a NaN in the right-hand side or its
    Jacobian) are printed: a failure raises instead."""
    return {"abstol": atol, "reltol": rtol, "max_num_steps": 100000, "disable_internal_warnings": True,
            "show_eval_warnings": False}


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


#: how a sampled loop is integrated between its samples (:func:`simulate`)
SAMPLED_METHODS = ("fixed_step", "cvodes")
#: the most substeps per sample of a fixed-step rollout (the sample function grows with them)
MAX_SUBSTEPS = 256
#: a mode that decays by more than e^-STIFF_DECAY within one sample is stiff: the implicit scheme need not resolve it
STIFF_DECAY = 10.0
#: the largest |hλ| of a substep on a resolved mode: well inside RK4's stability region, which holds the left
#: half-disk |hλ| ≤ 2.5
MAX_SUBSTEP_REACH = 1.0
#: local error C·|hλ|^q of each scheme on a linear mode (its stability function against e^z): C and q
SCHEME_ERRORS = {"rk4": (1 / 120, 5), "rodas3": (1 / 48, 4)}
#: the interpreted work (CasADi instructions × samples) that pays for compiling a rollout: about one compile time
#: (~1 s) at the interpreter's ~10 ns per instruction
JIT_WORK = 1e8
#: C compiler flags of the rollout JIT: no errno and algebraic rewrites (pow(x, 0.25) → sqrt(sqrt(x))); NaN and
#: infinity keep their meaning (no -ffinite-math-only)
JIT_FLAGS = ["-O3", "-march=native", "-fno-math-errno", "-funsafe-math-optimizations"]


@dataclass(frozen=True)
class FixedStepScheme:
    """How a fixed-step rollout integrates the plant over one sample with its inputs held.

    Attributes
    ----------
    method : {"rk4", "rodas3"}
        The classical explicit Runge–Kutta method of order 4, or Rodas3, the linearly implicit, stiffly accurate
        and L-stable Rosenbrock method of order 3 (Sandu et al. 1997; Hairer & Wanner, *Solving ODEs II*, §IV.7):
        one exact Jacobian and one linear system per substep, no Newton iteration.
    substeps : int
        Substeps per sample.
    fastest_mode : float
        |λ| of the plant's fastest mode at the start point, rad/s.
    resolved_mode : float
        |λ| of the fastest mode the substeps resolve, rad/s: every mode for RK4, the non-stiff ones for Rodas3.
    """

    method: str
    substeps: int
    fastest_mode: float
    resolved_mode: float


def fixed_step_scheme(servo: ValveControlledServo, point: OperatingPoint, step: float,
                      rtol: float = 1e-8) -> FixedStepScheme:
    """The fixed-step scheme of a sampled rollout with sample time ``step`` that starts at ``point``.

    The eigenvalues λ of the plant's exact Jacobian at ``point`` (inputs held) set it. A scheme's substep
    h = step/k keeps its local error on each mode it resolves, C·|hλ|^q (:data:`SCHEME_ERRORS`), below ``rtol``
    and |hλ| below :data:`MAX_SUBSTEP_REACH`, so RK4 stays inside its stability region with a margin for
    modes that grow faster along the run (a valve opening, a chamber emptying). RK4 resolves every mode;
    Rodas3 leaves the stiff ones (:data:`STIFF_DECAY`) to its L-stability. The cheaper of the two in
    right-hand-side evaluations is taken: 4 per RK4 substep, 3 and a Jacobian (about n) per Rodas3 substep.

    Parameters
    ----------
    servo : ValveControlledServo
    point : OperatingPoint
        The start: state and held inputs.
    step : float
        Sample time, s.
    rtol : float
        Local error per substep relative to the scaled states.

    Returns
    -------
    FixedStepScheme

    Examples
    --------
    The Appendix-1 servo at mid-stroke, sampled at 1 kHz: its fastest mode is the hydraulic resonance.

    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
    ...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> scheme = fixed_step_scheme(servo, servo.operating_point(position=0.5), 1e-3)
    >>> scheme.method, scheme.substeps, round(scheme.fastest_mode, 1)
    ('rk4', 2, 94.3)
    """
    require_positive("fixed_step_scheme", "step", step, "s")
    require_positive("fixed_step_scheme", "rtol", rtol, "(dimensionless)")
    eigenvalues = np.linalg.eigvals(servo.jacobians(point)[0])
    fastest = float(np.max(np.abs(eigenvalues)))
    slow = np.abs(eigenvalues[-eigenvalues.real * step < STIFF_DECAY])
    resolved = float(np.max(slow)) if slow.size else 0.0

    def substeps(method: str, mode: float) -> int:
        constant, order = SCHEME_ERRORS[method]
        reach = min((rtol / constant) ** (1 / order), MAX_SUBSTEP_REACH)
        return max(1, math.ceil(mode * step / reach - 1e-9))

    explicit, implicit = substeps("rk4", fastest), substeps("rodas3", resolved)
    if implicit * (3 + len(servo.state_names)) < 4 * explicit:
        return FixedStepScheme("rodas3", implicit, fastest, resolved)
    return FixedStepScheme("rk4", explicit, fastest, fastest)


class SampledRollout:
    """A sampled loop's whole fixed-step rollout as one CasADi function.

    One sample is the controller update from the plant outputs, then ``scheme.substeps`` substeps of the plant
    with the current and the load force held, symbolic in the plant's scaled states; a ``mapaccum`` chains the
    samples. The function is evaluated in place through CasADi buffers (no conversion of its result). Built
    rollouts are kept for the process, keyed by the serialized sample function (the controller's parameters are
    an input) and the sample count, and one is compiled to C by CasADi's ``jit`` with the shell compiler where a
    C compiler exists and ``jit`` asks for it: by default once the interpreted work of the rollouts built for it
    (instructions × samples, one rollout per :func:`simulate` run) reaches :data:`JIT_WORK`, about one compile
    time, so compiling at most doubles the cost of the better choice. A compiler that fails leaves rollouts
    interpreted.

    Parameters
    ----------
    servo, controller, reference, load_force
        As for :func:`simulate`.
    times : ndarray
        The sample instants, :func:`sample_times` of the controller's sample time.
    scheme : FixedStepScheme
    jit : bool, optional
        Compile: ``True`` now, ``False`` never, default once it pays.

    Attributes
    ----------
    scheme : FixedStepScheme
    times : ndarray
    compiled : bool
        Whether the rollout runs as compiled C.
    """

    def __init__(self, servo: ValveControlledServo, controller: Controller, reference: Profile, load_force: Profile,
                 times: np.ndarray, scheme: FixedStepScheme, jit: bool | None = None):
        self.scheme, self.times, self._servo = scheme, np.asarray(times, dtype=float), servo
        sample = _sample_function(servo, controller, reference, load_force, scheme)
        count = self.times.size  # a sample at every instant, the last one's signals read and its step dropped
        self._function, self.compiled = _rollout(sample, count, jit)
        self._buffer, self._evaluate = self._function.buffer()

    def __call__(self, start: np.ndarray, parameters: np.ndarray) -> np.ndarray:
        """The trajectory from ``start`` (scaled plant states, then controller states) with the controller's
        ``parameters``: one row per sample instant."""
        return self._run(start, parameters)[0]

    def response(self, start: np.ndarray, parameters: np.ndarray) -> TimeResponse:
        """The :class:`TimeResponse` from ``start``: the trajectory and, at every sample, the current, the load
        force, the reference and the plant outputs, all from one evaluation."""
        trajectory, signals = self._run(start, parameters)
        servo, n = self._servo, len(self._servo.state_names)
        return TimeResponse(
            time=self.times, states=trajectory[:, :n] * servo.state_scale, controller_states=trajectory[:, n:],
            inputs=signals[:, :2], outputs=signals[:, 3:], reference=signals[:, 2], state_names=servo.state_names,
            output_names=servo.output_names)

    def _run(self, start, parameters) -> tuple[np.ndarray, np.ndarray]:
        start = np.ascontiguousarray(start, dtype=float)
        parameters = np.ascontiguousarray(parameters, dtype=float)
        if start.shape != (self._function.size1_in(0),) or parameters.shape != (self._function.size1_in(2),):
            raise ValueError(f"SampledRollout needs {self._function.size1_in(0)} start states and "
                             f"{self._function.size1_in(2)} parameters, not {start.shape} and {parameters.shape}")
        # row-major (samples, values) arrays are CasADi's column-major (values, samples) matrices
        states = np.empty((self.times.size, start.size))
        signals = np.empty((self.times.size, self._function.size1_out(1)))
        for k, argument in enumerate((start, self.times, parameters)):
            self._buffer.set_arg(k, memoryview(argument))
        self._buffer.set_res(0, memoryview(states))
        self._buffer.set_res(1, memoryview(signals))
        self._evaluate()
        return np.vstack([start, states[:-1]]), signals


def _sample_function(servo, controller, reference, load_force, scheme: FixedStepScheme) -> ca.Function:
    """``(z, t, p) -> (z⁺, (current, load force, reference, outputs))``: one sample of the loop from ``z`` (scaled
    plant states, then controller states) at ``t`` with the controller's parameters ``p``, and its signals at t."""
    n, scale = len(servo.state_names), ca.DM(servo.state_scale)
    z, t = ca.SX.sym("z", n + len(controller.state_names)), ca.SX.sym("t")
    p = ca.SX.sym("p", controller.parameter_vector.size)
    force, target = load_force.value(t), reference.value(t)
    measured = servo.function(z[:n] * scale, ca.vertcat(0.0, force))[1]
    ctrl_next, current, _ = controller.function(z[n:], controller_signals(servo, controller, measured, target), p)
    held = ca.vertcat(current, force)
    outputs = servo.function(z[:n] * scale, held)[1]
    substep = _substep(servo, scheme.method, controller.sample_time / scheme.substeps)
    plant = z[:n]
    for _ in range(scheme.substeps):
        plant = substep(plant, held)
    return ca.Function("sample", [z, t, p], [ca.vertcat(plant, ctrl_next), ca.vertcat(held, target, outputs)])


def _substep(servo, method: str, h: float) -> ca.Function:
    """``(x, u) -> x⁺``: one step of length ``h`` of the plant in scaled states with its inputs ``u`` held."""
    x, u, scale = ca.SX.sym("x", len(servo.state_names)), ca.SX.sym("u", 2), ca.DM(servo.state_scale)
    rate = servo.function(x * scale, u)[0] / scale
    f = ca.Function("rate", [x, u], [rate])
    if method == "rk4":
        k2 = f(x + h / 2 * rate, u)
        k3 = f(x + h / 2 * k2, u)
        k4 = f(x + h * k3, u)
        return ca.Function("rk4", [x, u], [x + h / 6 * (rate + 2 * k2 + 2 * k3 + k4)])
    # Rodas3: W = (I/(γh) − J)⁻¹ with γ = 1/2; stages K_i = W·(f(Y_i) + Σ_j c_ij/h·K_j), x⁺ = x + 2K1 + K3 + K4
    w = ca.inv(ca.SX.eye(x.numel()) / (0.5 * h) - ca.jacobian(rate, x))
    k1 = w @ rate
    k2 = w @ (rate + 4 / h * k1)
    k3 = w @ (f(x + 2 * k1, u) + (k1 - k2) / h)
    k4 = w @ (f(x + 2 * k1 + k3, u) + (k1 - k2 - 8 / 3 * k3) / h)
    return ca.Function("rodas3", [x, u], [x + 2 * k1 + k3 + k4])


def _rollout_function(sample: ca.Function, count: int, options: dict | None = None) -> ca.Function:
    """``(z0, t, p) -> (states after each sample, signals at each)``: ``sample`` chained over the ``count`` sample
    instants ``t`` (a row)."""
    z0, times = ca.MX.sym("z0", sample.size1_in(0)), ca.MX.sym("t", 1, count)
    p = ca.MX.sym("p", sample.size1_in(2))
    states, signals = sample.mapaccum("samples", count)(z0, times, ca.repmat(p, 1, count))
    return ca.Function("rollout", [z0, times, p], [states, signals], options or {})


@dataclass
class _Built:
    """A built rollout: interpreted, compiled once it pays, and the interpreted work of its runs so far."""

    interpreted: ca.Function | None = None
    compiled: ca.Function | None = None
    work: float = 0.0


#: rollouts built in this process by (sample function digest, sample count), the least recently used dropped
_BUILT: OrderedDict[tuple[str, int], _Built] = OrderedDict()
#: how many built rollouts are kept
BUILT_KEPT = 16
#: the JIT's C compiler once looked up (None: none, or it failed)
_JIT: dict[str, str | None] = {}


def _c_compiler() -> str | None:
    """The C compiler of the rollout JIT: ``$CC``, else cc, gcc or clang on the PATH; None without one."""
    if "compiler" not in _JIT:
        names = (os.environ.get("CC"), "cc", "gcc", "clang")
        _JIT["compiler"] = next((path for name in names if name and (path := shutil.which(name))), None)
    return _JIT["compiler"]


def _rollout(sample: ca.Function, count: int, jit: bool | None) -> tuple[ca.Function, bool]:
    """The rollout of ``sample`` over ``count`` samples (built once per process) and whether it is compiled C."""
    key = (hashlib.sha256(sample.serialize().encode()).hexdigest(), count)
    built = _BUILT.setdefault(key, _Built())
    _BUILT.move_to_end(key)
    if len(_BUILT) > BUILT_KEPT:
        _BUILT.popitem(last=False)
    if jit is not False and built.compiled is None and _c_compiler() is not None:
        built.work += sample.n_instructions() * count
        if jit or built.work >= JIT_WORK:
            options = {"jit": True, "compiler": "shell", "jit_name": "workbench_rollout",
                       "jit_options": {"compiler": _c_compiler(), "linker": _c_compiler(), "flags": JIT_FLAGS,
                                       "directory": tempfile.gettempdir() + os.sep}}
            try:
                built.compiled = _rollout_function(sample, count, options)
            except RuntimeError:  # the compiler cannot build CasADi's code: stay interpreted from now on
                _JIT["compiler"] = None
    if jit is not False and built.compiled is not None:
        return built.compiled, True
    if built.interpreted is None:
        built.interpreted = _rollout_function(sample, count)
    return built.interpreted, False


def _simulate_sampled(servo, controller, reference, load_force, duration, start, options, initial, rtol, method,
                      jit) -> TimeResponse:
    """The sampled run of :func:`simulate`: the fixed-step rollout, or CVODES over each sample."""
    times = sample_times(duration, controller.sample_time)
    if method != "cvodes":
        scheme = fixed_step_scheme(servo, initial, controller.sample_time, rtol)
        if scheme.substeps <= MAX_SUBSTEPS:
            response = SampledRollout(servo, controller, reference, load_force, times, scheme, jit).response(
                start, controller.parameter_vector)
            if np.all(np.isfinite(response.states)) and np.all(np.isfinite(response.controller_states)):
                return response
        elif method == "fixed_step":
            raise ParameterError("method", method, f"'cvodes' for this plant: its fastest mode, "
                                 f"{scheme.fastest_mode:.3g} rad/s, needs {scheme.substeps} > {MAX_SUBSTEPS} "
                                 "substeps per sample", "simulate")
    trajectory = _rollout_cvodes(servo, controller, reference, load_force, times, start, options)
    return _response(servo, controller, reference, load_force, times, trajectory)


def _rollout_cvodes(servo, controller, reference, load_force, times, start, options) -> np.ndarray:
    """The sampled rollout with CVODES over each sample: one ``mapaccum`` of :func:`hold_integrator`."""
    count = times.size - 1
    n = len(servo.state_names)
    scale = servo.state_scale
    flow = hold_integrator(servo, controller.sample_time, options)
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
    return np.vstack([start, result.T])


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
