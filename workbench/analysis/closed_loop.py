"""Linear closed loops of any servo controller with a linearized servo plant.

The plant is linearized at an operating point (and sampled with a zero-order hold when the
controller is sampled); controller and plant are connected by signal name with python-control.
Named loop-breaking points:

* ``valve_input`` — all loops broken at the valve current: the margins of the servo (the valve
  is the single actuator, so this is the loop every feedback shares);
* ``position_feedback`` — only the position measurement broken, stabilising feedbacks closed:
  its ``lim s·L(s)`` is the loop gain ``K_v′`` of Rydberg §7.4 and §7.9.1;
* the closed loop from ``reference`` (tracking) and from ``load_force`` (stiffness).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import control
import numpy as np

from workbench.analysis.frequency import (
    GainMargin, PhaseMargin, bandwidth, continuous_poles_and_zeros, evaluate, gain_margin, phase_margin, sample_time,
)
from workbench.controllers.blocks import PID
from workbench.controllers.protocol import Controller
from workbench.controllers.servo_controller import ServoController
from workbench.plants.base import OperatingPoint
from workbench.plants.modes import pole_pair_near
from workbench.plants.servo import ValveControlledServo
from workbench.plants.valve_dynamics import StaticValve
from workbench.plants.validation import require_current_input


def _renamed(system: control.StateSpace, inputs=None, outputs=None) -> control.StateSpace:
    return control.ss(system.A, system.B, system.C, system.D, dt=system.dt,
                      inputs=inputs or list(system.input_labels), outputs=outputs or list(system.output_labels),
                      states=list(system.state_labels) or None)


def siso(system: control.StateSpace, output: str, input: str, sign: float = 1.0) -> control.StateSpace:
    """The SISO channel ``output ← input`` of a named MIMO system, times ``sign``."""
    i, o = list(system.input_labels).index(input), list(system.output_labels).index(output)
    return control.ss(system.A, system.B[:, [i]], sign * system.C[[o], :], sign * system.D[[o], :][:, [i]],
                      dt=system.dt)


@dataclass(frozen=True)
class ClosedLoop:
    """A servo plant and controller connected, with its loop-breaking points.

    Attributes
    ----------
    plant : control.StateSpace
        The linearized plant (sampled with ZOH for a sampled controller).
    controller : control.StateSpace
        The linear controller.
    system : control.StateSpace
        Inputs ``reference``, ``load_force``; outputs the plant outputs and ``current``.
    """

    plant: control.StateSpace
    controller: control.StateSpace

    @functools.cached_property
    def system(self) -> control.StateSpace:
        outputs = list(self.plant.output_labels) + ["current"]
        return control.interconnect([self.plant, self.controller], inplist=["reference", "load_force"],
                                    outlist=outputs, outputs=outputs, inputs=["reference", "load_force"],
                                    check_unused=False)

    def channel(self, output: str, input: str) -> control.StateSpace:
        """A SISO closed-loop channel, e.g. ``("position", "load_force")``."""
        return siso(self.system, output, input)

    @functools.cached_property
    def open_loop(self) -> control.StateSpace:
        """``L(s)`` broken at the valve input (the loop of the margins)."""
        return self.broken_at("valve_input")

    def broken_at(self, at: str) -> control.StateSpace:
        """``L(s)`` in the negative-feedback convention, broken at ``valve_input`` or ``position_feedback``.

        ``valve_input`` is the series product −K_m·P_m of the measured channels (reference at zero);
        ``position_feedback`` closes the other measured feedbacks around the plant first.
        """
        if at == "valve_input":
            measured = [name for name in self.controller.input_labels if name != "reference"]
            return -(self._controller_from(measured) * self._plant_to(measured))
        if at == "position_feedback":
            inputs = ["position_measured" if name == "position" else name for name in self.controller.input_labels]
            controller = _renamed(self.controller, inputs=inputs)
            loop = control.interconnect([self.plant, controller], inplist=["position_measured"], outlist=["position"],
                                        inputs=["position_measured"], outputs=["position"], check_unused=False)
            return siso(loop, "position", "position_measured", sign=-1.0)
        raise ValueError(f"unknown loop-breaking point {at!r}; use 'valve_input' or 'position_feedback'")

    def _plant_to(self, outputs: list[str]) -> control.StateSpace:
        """The plant from the valve current to ``outputs``."""
        rows = [list(self.plant.output_labels).index(name) for name in outputs]
        column = [list(self.plant.input_labels).index("current")]
        return control.ss(self.plant.A, self.plant.B[:, column], self.plant.C[rows, :],
                          self.plant.D[rows, :][:, column], dt=self.plant.dt)

    def _controller_from(self, inputs: list[str]) -> control.StateSpace:
        """The controller from ``inputs`` to the current command."""
        columns = [list(self.controller.input_labels).index(name) for name in inputs]
        c = self.controller
        return control.ss(c.A, c.B[:, columns], c.C, c.D[:, columns], dt=c.dt)


def closed_loop(servo: ValveControlledServo, controller: Controller, point: OperatingPoint) -> ClosedLoop:
    """Connect ``controller`` to ``servo`` linearized at ``point``."""
    require_current_input(servo, "closed_loop")
    return connect(servo.linearize(point), controller)


def connect(plant: control.StateSpace, controller: Controller) -> ClosedLoop:
    """Connect ``controller`` to any continuous LTI ``plant`` with an input ``current`` (and optionally
    ``load_force``) and outputs named as the controller's measured signals (at least ``position``)."""
    if controller.sampled:
        labels = (list(plant.input_labels), list(plant.output_labels))
        plant = _renamed(control.sample_system(plant, controller.sample_time, method="zoh"), *labels)
    if "load_force" not in plant.input_labels:
        plant = _with_force_input(plant)
    return ClosedLoop(plant=plant, controller=controller.to_statespace())


def _with_force_input(plant: control.StateSpace) -> control.StateSpace:
    """A plant without a disturbance input gets a zero ``load_force`` column (stiffness is then zero)."""
    b = np.hstack([plant.B, np.zeros((plant.nstates, 1))])
    d = np.hstack([plant.D, np.zeros((plant.noutputs, 1))])
    return control.ss(plant.A, b, plant.C, d, dt=plant.dt, inputs=list(plant.input_labels) + ["load_force"],
                      outputs=list(plant.output_labels), states=list(plant.state_labels) or None)


class LoopAnalysis:
    """Certified linear measures of a servo loop (exact, from the assembled closed loop).

    Each measure is computed on first access and then kept, so a caller that needs only the
    margins (the tuner between retries) does not pay for the rest.

    Attributes
    ----------
    K_v : float
        ``lim s·L(s)`` with ``L`` broken at the position feedback, 1/s (K_v′ with stabilising feedbacks).
    gain_margin, phase_margin : GainMargin, PhaseMargin
        At the valve input.
    bandwidth : float
        −3 dB bandwidth of position/reference, rad/s.
    static_stiffness : float
        ``−ΔF_L/ΔXp`` at DC, N/m (``inf`` with integral action).
    omega_h, delta_h : float
        The hydraulic mode with the stabilising feedbacks closed and the position loop open
        (ωh′, δh′ of Rydberg §7.4, §7.9.1), valve taken static; ``nan`` for controllers that are
        not a :class:`~workbench.controllers.ServoController` (no separate position loop).
    stable : bool
        All closed-loop poles in the open left half-plane (inside the unit circle if sampled).
    loop : ClosedLoop
    """

    def __init__(self, loop: ClosedLoop, omega_h: float = math.nan, delta_h: float = math.nan):
        self.loop, self.omega_h, self.delta_h = loop, omega_h, delta_h

    @functools.cached_property
    def K_v(self) -> float:
        return velocity_constant(self.loop.broken_at("position_feedback"))

    @functools.cached_property
    def gain_margin(self) -> GainMargin:
        return gain_margin(self.loop.open_loop)

    @functools.cached_property
    def phase_margin(self) -> PhaseMargin:
        return phase_margin(self.loop.open_loop)

    @functools.cached_property
    def bandwidth(self) -> float:
        return bandwidth(self.loop.channel("position", "reference"))

    @functools.cached_property
    def static_stiffness(self) -> float:
        return static_stiffness(self.loop.channel("position", "load_force"))

    @functools.cached_property
    def stable(self) -> bool:
        poles = self.loop.system.poles()
        return bool(np.all(np.abs(poles) < 1.0)) if sample_time(self.loop.plant) else bool(np.all(poles.real < 0))

    def __repr__(self) -> str:
        return (f"LoopAnalysis(K_v={self.K_v!r}, gain_margin={self.gain_margin!r}, phase_margin={self.phase_margin!r}, "
                f"bandwidth={self.bandwidth!r}, static_stiffness={self.static_stiffness!r}, omega_h={self.omega_h!r}, "
                f"delta_h={self.delta_h!r}, stable={self.stable!r})")

    def dynamic_stiffness(self, omega) -> np.ndarray:
        """|ΔF_L/ΔXp|(jω) with the loop closed, N/m."""
        return 1.0 / np.abs(evaluate(self.loop.channel("position", "load_force"), omega))

    def load_error(self, load_force: float) -> float:
        """Static position error caused by a load-force step, m."""
        return abs(load_force) / self.static_stiffness


def _far_below(system: control.StateSpace) -> tuple[float, float]:
    """Two frequencies 10⁶ and 10⁷ times below the slowest non-zero pole or zero, rad/s: a DC limit's probes."""
    magnitudes = np.abs(continuous_poles_and_zeros(system))
    scale = magnitudes[magnitudes > 1e-9 * max(magnitudes.max(), 1.0)].min()
    return 1e-6 * scale, 1e-7 * scale


def velocity_constant(loop: control.StateSpace) -> float:
    """``K_v = lim_{s→0} s·L(s)``, evaluated far below every pole, 1/s: 0 for a type-0 loop, ``inf`` above type 1."""
    low, lower = _far_below(loop)
    value, smaller = (float(abs(1j * w * evaluate(loop, w)[0])) for w in (low, lower))
    if smaller > 5 * value:
        return math.inf
    if smaller < value / 5:
        return 0.0
    return smaller


def static_gain(system: control.StateSpace) -> float:
    """DC gain of a SISO system (``s = 0`` or ``z = 1``)."""
    a, b, c, d = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    if sample_time(system):
        a = a - np.eye(a.shape[0])
    try:
        return float((d - c @ np.linalg.solve(a, b))[0, 0])
    except np.linalg.LinAlgError:
        return math.inf


def static_stiffness(compliance: control.StateSpace) -> float:
    """``−1/G(0)`` of the compliance ``Xp/F_L``, N/m; ``inf`` when ``G`` has a zero at the origin (integral action)
    or is identically zero (a plant without a load-force input)."""
    if not np.any(compliance.B) and not np.any(compliance.D):
        return math.inf
    low, lower = (abs(evaluate(compliance, w)[0]) for w in _far_below(compliance))
    gain = static_gain(compliance)
    if lower < low / 5 or gain == 0:
        return math.inf
    return -1.0 / gain


def stabilised_mode(servo: ValveControlledServo, controller: ServoController, point: OperatingPoint) -> tuple[float, float]:
    """ωh′, δh′: the hydraulic pole pair with the stabilising feedbacks closed, position loop open, valve static."""
    static = replace(servo, valve=replace(servo.valve, dynamics=StaticValve()))
    inner = replace(controller, pid=PID(kp=0.0, name=controller.pid.name), feedforward=(), prefilter=None,
                    sample_time=None)
    reduced = OperatingPoint(point.state[:len(static.state_names)], point.input)
    spring = math.sqrt(servo.hydraulic_spring(float(point.state[0])) / servo.load.mass)
    poles = np.linalg.eigvals(closed_loop(static, inner, reduced).system.A)
    # the feedbacks can move the mode far (velocity feedback: ×√Kvfv); take the least damped oscillatory pair
    oscillatory = poles[poles.imag > 0]
    if oscillatory.size:
        target = oscillatory[np.argmin(-oscillatory.real / np.abs(oscillatory))]
        return float(abs(target)), float(-target.real / abs(target))
    return pole_pair_near(poles, spring)


def analyse_loop(servo: ValveControlledServo, controller: Controller, point: OperatingPoint) -> LoopAnalysis:
    """Margins, loop gain, bandwidth, stiffness and the stabilised hydraulic mode of a servo loop.

    Examples
    --------
    See ``tests/analysis/test_closed_loop.py`` for the §7.9.1 and §7.2 cross-checks.
    """
    mode = (stabilised_mode(servo, controller, point) if isinstance(controller, ServoController)
            else (math.nan, math.nan))
    return _analysed(closed_loop(servo, controller, point), mode)


def analyse_plant_loop(plant: control.StateSpace, controller: Controller) -> LoopAnalysis:
    """The same measures for any LTI plant (see :func:`connect`); the stabilised mode is ``nan``."""
    return _analysed(connect(plant, controller), (math.nan, math.nan))


def _analysed(loop: ClosedLoop, mode: tuple[float, float]) -> LoopAnalysis:
    return LoopAnalysis(loop, *mode)
