"""Linear closed loops of any servo controller with a linearized servo plant.

The plant is linearized at an operating point (and sampled with a zero-order hold when the
controller is sampled); controller and plant are connected by signal name with python-control.
Named loop-breaking points:

* ``valve_input`` — all loops broken at the valve current: the margins of the servo (the valve
  is the single actuator, so this is the loop every feedback shares);
* ``position_feedback`` — only the position measurement broken, stabilising feedbacks closed:
  its ``lim s·L(s)`` is the loop gain ``K_v′`` of Rydberg §7.4 and §7.9.1, and its margins are
  the ones the textbook designs the position loop for;
* each inner feedback by its element's name (``pressure_feedback``, ``velocity_feedback``, …) — only
  that measurement broken, every other loop closed;
* the closed loop from ``reference`` (tracking) and from ``load_force`` (stiffness).

A margin holds for the servo only if it holds at every point: a stabilising feedback can leave the
valve-input loop with 6 dB while the position loop it encloses has much less (or the reverse).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import control
import numpy as np
from scipy.optimize import minimize_scalar

from workbench.analysis.frequency import (
    POINTS_PER_DECADE,
    GainMargin,
    PhaseMargin,
    bandwidth,
    continuous_poles_and_zeros,
    evaluate,
    gain_margin,
    phase_margin,
    sample_time,
)
from workbench.controllers.blocks import PID
from workbench.controllers.protocol import Controller
from workbench.controllers.servo_controller import ServoController
from workbench.plants.base import OperatingPoint
from workbench.plants.modes import pole_pair_near
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_current_input
from workbench.plants.valve_dynamics import StaticValve


def _renamed(system: control.StateSpace, inputs=None, outputs=None) -> control.StateSpace:
    return control.ss(system.A, system.B, system.C, system.D, dt=system.dt,
                      inputs=inputs or list(system.input_labels), outputs=outputs or list(system.output_labels),
                      states=list(system.state_labels) or None)


def siso(system: control.StateSpace, output: str, input: str, sign: float = 1.0) -> control.StateSpace:
    """The SISO channel ``output ← input`` of a named MIMO system, times ``sign``."""
    i, o = list(system.input_labels).index(input), list(system.output_labels).index(output)
    return control.ss(system.A, system.B[:, [i]], sign * system.C[[o], :], sign * system.D[[o], :][:, [i]],
                      dt=system.dt)


VALVE_INPUT = "valve_input"
POSITION_FEEDBACK = "position_feedback"
#: a margin spec's ``at`` that certifies every loop-breaking point and keeps the smallest margin
EVERY = "every"


def loop_points(controller: Controller) -> tuple[tuple[str, str], ...]:
    """(point, measured signal) of every loop-breaking point of ``controller``, the valve input first.

    The valve input breaks every measured signal at once (signal ``""``); the position feedback
    breaks ``position``; every other measured signal is named by the feedback element that reads it
    (a :class:`~workbench.controllers.ServoController`'s ``pressure_feedback``, …) or ``<signal>_feedback``.
    """
    names = {}
    for element in getattr(controller, "elements", ()):
        for signal in element.signals:
            if signal not in ("reference", "position"):
                names.setdefault(signal, element.name)
    measured = [name for name in controller.signals if name != "reference"]
    points = [(VALVE_INPUT, "")]
    points += [(POSITION_FEEDBACK if signal == "position" else names.get(signal, f"{signal}_feedback"), signal)
               for signal in measured]
    return tuple(points)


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
    points: tuple[tuple[str, str], ...] = ((VALVE_INPUT, ""), (POSITION_FEEDBACK, "position"))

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

    @property
    def point_names(self) -> tuple[str, ...]:
        """The loop-breaking points of this loop, the valve input first."""
        return tuple(name for name, _ in self.points)

    def broken_at(self, at: str) -> control.StateSpace:
        """``L`` in the negative-feedback convention, broken at one of :attr:`point_names`.

        ``valve_input`` is the series product −K_m·P_m of the measured channels (reference at zero);
        a measured signal's point closes every other measured feedback around the plant first. With
        the position as the only measured signal the two points are one loop (the same object).
        """
        return self._broken(self.signal_of(at))

    def signal_of(self, at: str) -> str:
        """The measured signal broken at ``at`` (``""`` for the valve input, and for the position feedback
        when the position is the only measured signal: the same loop)."""
        signals = dict(self.points)
        if at not in signals:
            raise ValueError(f"unknown loop-breaking point {at!r}; this loop has {list(self.point_names)}")
        measured = [signal for _, signal in self.points if signal]
        return "" if measured == [signals[at]] else signals[at]

    @functools.cached_property
    def _loops(self) -> dict:
        return {}

    def _broken(self, signal: str) -> control.StateSpace:
        """The loop broken at the measured ``signal`` (``""``: at the valve input), built once."""
        if signal not in self._loops:
            measured = [name for name in self.controller.input_labels if name != "reference"]
            if not signal:
                self._loops[signal] = -(self._controller_from(measured) * self._plant_to(measured))
            else:
                self._loops[signal] = -self._through(signal, [name for name in measured if name != signal])
        return self._loops[signal]

    def _through(self, signal: str, closed: list[str]) -> control.StateSpace:
        """The map from the controller's ``signal`` input to the plant's ``signal`` output with the
        ``closed`` measurements fed back (reference at zero): ``P_s·K_s/(1 − Σ K_j·P_j)`` in state space."""
        plant = self._plant_to([signal] + closed)
        if np.any(plant.D):
            raise ValueError("measured signals with direct feed-through from the valve current form an algebraic loop")
        controller = self._controller_from([signal] + closed)
        a, b, c = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
        ac, bc, cc, dc = (np.asarray(m, dtype=float) for m in (controller.A, controller.B, controller.C, controller.D))
        c_signal, c_closed = c[:1], c[1:]
        a_loop = np.block([[a + b @ dc[:, 1:] @ c_closed, b @ cc], [bc[:, 1:] @ c_closed, ac]])
        b_loop = np.vstack([b @ dc[:, :1], bc[:, :1]])
        c_loop = np.hstack([c_signal, np.zeros((1, ac.shape[0]))])
        return control.ss(a_loop, b_loop, c_loop, np.zeros((1, 1)), dt=self.plant.dt)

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
    return ClosedLoop(plant=plant, controller=controller.to_statespace(), points=loop_points(controller))


def _with_force_input(plant: control.StateSpace) -> control.StateSpace:
    """A plant without a disturbance input gets a zero ``load_force`` column (stiffness is then zero)."""
    b = np.hstack([plant.B, np.zeros((plant.nstates, 1))])
    d = np.hstack([plant.D, np.zeros((plant.noutputs, 1))])
    return control.ss(plant.A, b, plant.C, d, dt=plant.dt, inputs=list(plant.input_labels) + ["load_force"],
                      outputs=list(plant.output_labels), states=list(plant.state_labels) or None)


@dataclass(frozen=True)
class LoopMargins:
    """Gain and phase margin of the loop broken at one point."""

    point: str
    gain: GainMargin
    phase: PhaseMargin


class LoopAnalysis:
    """Certified linear measures of a servo loop (exact, from the assembled closed loop).

    Each measure is computed on first access and then kept, so a caller that needs only the
    margins (the tuner between retries) does not pay for the rest.

    Attributes
    ----------
    K_v : float
        ``lim s·L(s)`` with ``L`` broken at the position feedback, 1/s (K_v′ with stabilising feedbacks).
    gain_margin, phase_margin : GainMargin, PhaseMargin
        At the valve input; :meth:`margins` gives them at every point of :attr:`loop_points`.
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
        return self.margins(VALVE_INPUT).gain

    @functools.cached_property
    def phase_margin(self) -> PhaseMargin:
        return self.margins(VALVE_INPUT).phase

    @property
    def loop_points(self) -> tuple[str, ...]:
        """The loop-breaking points, the valve input first."""
        return self.loop.point_names

    def margins(self, at: str) -> LoopMargins:
        """Gain and phase margin with the loop broken at ``at`` (one of :attr:`loop_points`)."""
        if at not in self._margins:
            loop = self.loop.broken_at(at)
            self._margins[at] = LoopMargins(at, gain_margin(loop), phase_margin(loop))
        return self._margins[at]

    @functools.cached_property
    def _margins(self) -> dict:
        return {}

    @functools.cached_property
    def bandwidth(self) -> float:
        return bandwidth(self.loop.channel("position", "reference"))

    @functools.cached_property
    def feedback_bandwidth(self) -> float:
        """−3 dB bandwidth of the complementary sensitivity ``L/(1 + L)`` of the loop broken at the position
        feedback (inner feedbacks closed, feed-forward and set-point weights excluded), rad/s."""
        return bandwidth(control.feedback(self.loop.broken_at(POSITION_FEEDBACK), 1))

    @functools.cached_property
    def has_load_input(self) -> bool:
        """The load force acts on the plant (a plant given without one, such as an LTI model, is connected with a
        zero ``load_force`` column): only then is a stiffness defined."""
        compliance = self.loop.channel("position", "load_force")
        return bool(np.any(compliance.B) or np.any(compliance.D))

    @functools.cached_property
    def static_stiffness(self) -> float:
        """N/m; NaN (not defined) without a load input, so that no stiffness spec can pass on it."""
        if not self.has_load_input:
            return math.nan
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
        """|ΔF_L/ΔXp|(jω) with the loop closed, N/m (NaN without a load input)."""
        if not self.has_load_input:
            return np.full(np.shape(np.atleast_1d(omega)), math.nan)
        return 1.0 / np.abs(evaluate(self.loop.channel("position", "load_force"), omega))

    def minimum_stiffness(self, low: float, high: float) -> tuple[float, float]:
        """(min |ΔF_L/ΔXp|(jω) over ``low ≤ ω ≤ high``, the ω where it is smallest), N/m and rad/s; ``low = 0``
        includes the static value. NaN without a load input."""
        if not self.has_load_input:
            return math.nan, math.nan
        return minimum_stiffness(self.loop.channel("position", "load_force"), low, high)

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


def minimum_stiffness(compliance: control.StateSpace, low: float, high: float) -> tuple[float, float]:
    """(min over ``low ≤ ω ≤ high`` of ``1/|G(jω)|`` for the compliance ``G = Xp/F_L``, its ω), N/m and rad/s.

    The largest compliance is bracketed on a dense log grid (with ``low = 0`` from far below every pole
    and zero, the static value included) and refined by a bounded scalar search.
    """
    if not np.any(compliance.B) and not np.any(compliance.D):
        return math.inf, math.nan
    bottom = low if low > 0 else min(high, _far_below(compliance)[0] * 1e5)
    count = max(2, int(math.ceil(math.log10(high / bottom) * POINTS_PER_DECADE)) + 1) if high > bottom else 1
    grid = np.logspace(math.log10(bottom), math.log10(high), count)
    magnitudes = np.abs(evaluate(compliance, grid))
    k = int(np.argmax(magnitudes))
    worst, omega = float(magnitudes[k]), float(grid[k])
    if 0 < k < grid.size - 1:
        result = minimize_scalar(lambda w: -abs(evaluate(compliance, w)[0]), bounds=(grid[k - 1], grid[k + 1]),
                                 method="bounded", options={"xatol": 1e-10 * grid[k]})
        if -result.fun > worst:
            worst, omega = float(-result.fun), float(result.x)
    if low == 0:
        static = static_stiffness(compliance)
        if 1.0 / static >= worst:
            return static, 0.0
    return (1.0 / worst if worst > 0 else math.inf), omega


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
