"""Closed-loop simulation of a controller written as a Python step function on the nonlinear servo.

A receding-horizon controller (an MPC solving a QP or an NLP each sample) cannot be traced into
one CasADi graph like the laws :func:`~workbench.analysis.simulation.simulate` rolls out, so here
the sample loop runs in Python: at each sample ``t_k = k·Ts`` the controller reads the full plant
state and the reference and returns a current, which is held (zero-order hold) while CVODES
integrates the nonlinear servo over one sample, exactly as the sampled rollout of
:mod:`workbench.analysis.simulation` does (same scaled states and tolerances). The load force is
held per sample, as for a sampled controller there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import casadi as ca
import numpy as np

from workbench.analysis.references import Constant, Profile
from workbench.analysis.simulation import (
    TimeResponse,
    cvodes_options,
    hold_integrator,
    sample_times,
    start_point,
)
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo

OWNER = "simulate_receding_horizon"


class StepResult(Protocol):
    """What a step function returns: at least the valve current, A."""

    current: float


class SteppedController(Protocol):
    """A sampled controller driven from Python, e.g. :class:`~workbench.controllers.mpc.LinearMPC`.

    ``reset()`` forgets the memory of a previous run (previous current, estimates, warm start);
    ``step(state, reference)`` reads the plant state (SI, ordered as the servo's ``state_names``)
    and the position reference (m) and returns the current to hold over the next sample; a
    controller whose ``settings.preview`` is true is called with ``preview=`` the reference at the
    next ``settings.horizon`` samples.
    """

    sample_time: float

    def reset(self) -> None: ...

    def step(self, state: np.ndarray, reference: float) -> StepResult: ...


@dataclass(frozen=True)
class RecedingHorizonResponse(TimeResponse):
    """A :class:`~workbench.analysis.simulation.TimeResponse` plus what the controller returned each sample.

    Attributes
    ----------
    steps : tuple
        The controller's step result at every sample time (``len(time)`` entries; the last one,
        at the final time, gives the current reported there and is never applied).
    """

    steps: tuple

    @property
    def solve_times(self) -> np.ndarray:
        """The ``solve_time`` of each step result, s (NaN where a result has none)."""
        return np.array([getattr(step, "solve_time", np.nan) for step in self.steps], dtype=float)


def simulate_receding_horizon(
    servo: ValveControlledServo,
    controller: SteppedController,
    reference: Profile,
    duration: float,
    *,
    load_force: Profile = Constant(0.0),
    initial: OperatingPoint | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
) -> RecedingHorizonResponse:
    """Simulate a step-function controller on the nonlinear ``servo`` for ``duration`` seconds.

    Parameters
    ----------
    servo : ValveControlledServo
        Its first input must be the valve current.
    controller : SteppedController
        Reset before the run, then stepped once per ``controller.sample_time``.
    reference : profile
        Position command, m, sampled at the sample times.
    duration : float
        s; the run has ``floor(duration/Ts)`` samples.
    load_force : profile
        External load force, N, held per sample.
    initial : OperatingPoint, optional
        Plant start; default the steady state at the reference's and the load's initial values.
    rtol, atol : float
        CVODES tolerances (``atol`` on the states scaled by ``servo.state_scale``).

    Returns
    -------
    RecedingHorizonResponse
        A ``TimeResponse`` (``step_metrics`` and ``output`` work as usual) with no controller
        states, and the step results.

    Examples
    --------
    A 10 mm step of the Appendix-1 servo under linear MPC:

    >>> from workbench.analysis.references import Step
    >>> from workbench.controllers.mpc import LinearMPC
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
    ...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> mpc = LinearMPC(servo, servo.operating_point(position=0.5))
    >>> response = simulate_receding_horizon(servo, mpc, Step(0.01, initial=0.5), 0.5)
    >>> abs(response.step_metrics(0.5, 0.51).steady_state_error) < 1e-6  # m
    True
    """
    step = controller.sample_time
    initial = start_point(OWNER, servo, reference, load_force, duration, step, initial)
    times = sample_times(duration, step)
    count = times.size - 1
    scale = servo.state_scale
    hold = hold_integrator(servo, step, cvodes_options(rtol, atol))

    controller.reset()
    # a controller that previews the reference gets its next `horizon` samples as well
    settings = getattr(controller, "settings", None)
    ahead = settings.horizon if getattr(settings, "preview", False) else 0
    states, inputs, refs, results = [np.asarray(initial.state, dtype=float)], [], [], []
    for k, time in enumerate(times):
        state, target, force = states[-1], float(reference.value(time)), float(load_force.value(time))
        if ahead:
            future = np.array([float(reference.value(time + j * step)) for j in range(1, ahead + 1)])
            result = controller.step(state, target, preview=future)
        else:
            result = controller.step(state, target)
        results.append(result)
        inputs.append((float(result.current), force))
        refs.append(target)
        if k < count:
            scaled = hold(x0=state / scale, p=ca.DM(inputs[-1]))["xf"]
            states.append(np.asarray(scaled).ravel() * scale)
    states, inputs = np.array(states), np.array(inputs)
    outputs = np.asarray(servo.function.map(times.size)(states.T, inputs.T)[1], dtype=float).T  # one mapped call
    return RecedingHorizonResponse(
        time=times, states=states, controller_states=np.zeros((times.size, 0)), inputs=inputs, outputs=outputs,
        reference=np.array(refs), state_names=servo.state_names, output_names=servo.output_names,
        steps=tuple(results))
