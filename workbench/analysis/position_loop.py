"""The proportional position loop of a valve-controlled servo (Rydberg §4.2.1, §7.1, Appendix 1).

The loop is ``i = Ksa·(uc − Kf·xp)`` around the plant linearized at an operating point. It is
broken at the valve input for margins (``L(s) = Ksa·Kf·Xp(s)/I(s)``), closed for bandwidth
(``Xp/Xref``, with ``uc = Kf·Xref``), and driven by the load force for stiffness
(``S(s) = −ΔF_L/ΔXp``, eq. 7.1.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from workbench.analysis.frequency import GainMargin, PhaseMargin, bandwidth, evaluate, gain_margin, phase_margin
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_positive


@dataclass(frozen=True)
class PositionLoop:
    """Linear models of a proportional position loop.

    Attributes
    ----------
    plant : control.StateSpace
        The servo linearized at the operating point (inputs: valve drive, load force).
    open_loop : control.StateSpace
        ``L(s)``, loop broken at the valve input (dimensionless).
    closed_loop : control.StateSpace
        Inputs ``position_command`` (m) and ``load_force`` (N); outputs the plant outputs plus
        ``drive`` (the valve input, A or V).
    amplifier_gain : float
        Ksa, from error voltage to the plant's first input.
    """

    plant: control.StateSpace
    open_loop: control.StateSpace
    closed_loop: control.StateSpace
    amplifier_gain: float

    def channel(self, output: str, input: str) -> control.StateSpace:
        """The SISO closed-loop channel from ``input`` to ``output``."""
        sys = self.closed_loop
        return control.ss(sys.A, sys.B[:, [sys.input_labels.index(input)]],
                          sys.C[[sys.output_labels.index(output)], :],
                          sys.D[[sys.output_labels.index(output)], :][:, [sys.input_labels.index(input)]])


def position_loop(servo: ValveControlledServo, amplifier_gain: float, point: OperatingPoint) -> PositionLoop:
    """Assemble the proportional position loop of ``servo`` about ``point``.

    Parameters
    ----------
    servo : ValveControlledServo
    amplifier_gain : float
        Ksa in A/V (or V/V when the servo input is already a voltage).
    point : OperatingPoint
    """
    require_positive("position_loop", "amplifier_gain", amplifier_gain, "A/V")
    plant = servo.linearize(point)
    a, b, c, d = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    position = list(plant.output_labels).index("position")
    gain = amplifier_gain * servo.transducer_gain
    drive, force = b[:, [0]], b[:, [1]]
    c_x = c[[position], :]
    open_loop = control.ss(a, gain * drive, c_x, 0.0)
    closed_a = a - gain * drive @ c_x
    closed_b = np.hstack([gain * drive, force])
    closed_c = np.vstack([c, -gain * c_x])
    closed_d = np.vstack([np.hstack([np.zeros((c.shape[0], 1)), d[:, [1]]]), [[gain, 0.0]]])
    closed = control.ss(closed_a, closed_b, closed_c, closed_d, inputs=["position_command", "load_force"],
                        outputs=list(plant.output_labels) + ["drive"], states=list(plant.state_labels))
    return PositionLoop(plant=plant, open_loop=open_loop, closed_loop=closed, amplifier_gain=amplifier_gain)


@dataclass(frozen=True)
class PositionLoopAnalysis:
    """Certified measures of a proportional position loop (all from the exact linear model).

    Attributes
    ----------
    K_v : float
        Steady-state loop gain ``lim s·L(s)``, 1/s (eq. 4-24).
    gain_margin : GainMargin
        Exact amplitude margin Am and its frequency.
    phase_margin : PhaseMargin
        Exact phase margin and the crossover frequency ωc.
    bandwidth : float
        Closed-loop −3 dB bandwidth ωb of Xp/Xref, rad/s.
    static_stiffness : float
        ``−ΔF_L/ΔXp`` at DC with the loop closed, N/m (N·m/rad).
    loop : PositionLoop
        The linear models the measures were taken from.
    """

    K_v: float
    gain_margin: GainMargin
    phase_margin: PhaseMargin
    bandwidth: float
    static_stiffness: float
    loop: PositionLoop

    def dynamic_stiffness(self, omega: np.ndarray | float) -> np.ndarray:
        """|ΔF_L/ΔXp|(jω) with the loop closed, N/m (Rydberg §7.1.2, exact form)."""
        compliance = evaluate(self.loop.channel("position", "load_force"), omega)
        return 1.0 / np.abs(compliance)

    def load_error(self, load_force: float) -> float:
        """Static position error caused by a load force step, m (ΔXp = ΔF_L/S_c)."""
        return abs(load_force) / self.static_stiffness


def velocity_constant(loop: control.StateSpace) -> float:
    """``K_v = lim_{s→0} s·L(s)`` of a type-1 loop, evaluated at a frequency far below every pole, 1/s."""
    poles = np.abs(loop.poles())
    scale = poles[poles > 1e-9 * max(poles.max(), 1.0)].min()
    omega = 1e-7 * scale
    return float(abs(1j * omega * evaluate(loop, omega)[0]))


def analyse_position_loop(servo: ValveControlledServo, amplifier_gain: float,
                          point: OperatingPoint) -> PositionLoopAnalysis:
    """Margins, bandwidth and stiffness of the proportional position loop about ``point``.

    Examples
    --------
    The §7.1 base servo has Kv = 20 1/s and Am ≈ 6 dB (see ``tests/analysis``).
    """
    loop = position_loop(servo, amplifier_gain, point)
    compliance = loop.channel("position", "load_force")
    static = -1.0 / float(np.real(evaluate(compliance, 0.0)[0]))
    return PositionLoopAnalysis(
        K_v=velocity_constant(loop.open_loop),
        gain_margin=gain_margin(loop.open_loop),
        phase_margin=phase_margin(loop.open_loop),
        bandwidth=bandwidth(loop.channel("position", "position_command")),
        static_stiffness=static,
        loop=loop,
    )


@dataclass(frozen=True)
class ErrorBudget:
    """Static position-error budget of a position servo (Appendix 1, slides c1–c4).

    Attributes
    ----------
    load_force_error : float
        ΔXp,FL = ΔF_L/S_c, m.
    threshold_error : float
        ΔXp,TH = Δi_TH/(Ksa·Kf), m (§7.1.2).
    total_error : float
        Their sum, m.
    allowed_error : float or None
        The requirement, m; ``passed`` compares against it.
    """

    load_force_error: float
    threshold_error: float
    total_error: float
    allowed_error: float | None = None

    @property
    def passed(self) -> bool | None:
        """True if the total error is within the allowed error (None without a requirement)."""
        return None if self.allowed_error is None else self.total_error <= self.allowed_error


def threshold_position_error(threshold_current: float, amplifier_gain: float, transducer_gain: float) -> float:
    """Position error caused by a valve threshold Δi_TH: ``Δi_TH/(Ksa·Kf)``, m."""
    return threshold_current / (amplifier_gain * transducer_gain)


def threshold_current_for_error(position_error: float, amplifier_gain: float, transducer_gain: float) -> float:
    """The largest valve threshold that keeps the threshold error below ``position_error``: ``Kf·Ksa·ΔXp``, A."""
    return transducer_gain * amplifier_gain * position_error


def error_budget(analysis: PositionLoopAnalysis, load_force: float, threshold_current: float,
                 transducer_gain: float, allowed_error: float | None = None) -> ErrorBudget:
    """Combine the load-force and threshold errors of an analysed loop."""
    load = analysis.load_error(load_force)
    threshold = threshold_position_error(threshold_current, analysis.loop.amplifier_gain, transducer_gain)
    if not math.isfinite(load + threshold):
        raise ValueError("error budget is not finite: the loop has no static stiffness")
    return ErrorBudget(load, threshold, load + threshold, allowed_error)
