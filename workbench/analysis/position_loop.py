"""The proportional position loop of a valve-controlled servo (Rydberg §4.2.1, §7.1, Appendix 1).

The book's loop is ``i = Ksa·(uc − Kf·xp)``, i.e. a P controller with ``kp = Ksa·Kf`` (A/m),
analysed with the general machinery of :mod:`workbench.analysis.closed_loop`. The static
error budget of Appendix 1 (slides c1–c4) lives here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workbench.analysis.closed_loop import ClosedLoop, LoopAnalysis, analyse_loop, closed_loop
from workbench.controllers import PID, ServoController
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_positive


def proportional_controller(servo: ValveControlledServo, amplifier_gain: float) -> ServoController:
    """The book's P controller: ``kp = Ksa·Kf`` (A/m) from the amplifier gain Ksa (A/V)."""
    require_positive("proportional_controller", "amplifier_gain", amplifier_gain, "A/V")
    return ServoController(pid=PID(kp=amplifier_gain * servo.transducer_gain))


def position_loop(servo: ValveControlledServo, amplifier_gain: float, point: OperatingPoint) -> ClosedLoop:
    """The proportional position loop of ``servo`` about ``point`` (``.open_loop`` is ``Ksa·Kf·Xp/I``)."""
    return closed_loop(servo, proportional_controller(servo, amplifier_gain), point)


def analyse_position_loop(servo: ValveControlledServo, amplifier_gain: float, point: OperatingPoint) -> LoopAnalysis:
    """Margins, Kv, bandwidth and stiffness of the proportional position loop about ``point``.

    Examples
    --------
    The §7.1 base servo has Kv = 20 1/s and Am ≈ 6 dB (see ``tests/analysis``).
    """
    return analyse_loop(servo, proportional_controller(servo, amplifier_gain), point)


@dataclass(frozen=True)
class ErrorBudget:
    """Static position-error budget of a proportional position servo (Appendix 1, slides c1–c4).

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


def error_budget(analysis: LoopAnalysis, load_force: float, threshold_current: float, amplifier_gain: float,
                 transducer_gain: float, allowed_error: float | None = None) -> ErrorBudget:
    """Combine the load-force error of an analysed loop with the threshold error of its P gain."""
    load = analysis.load_error(load_force)
    threshold = threshold_position_error(threshold_current, amplifier_gain, transducer_gain)
    if not math.isfinite(load + threshold):
        raise ValueError("error budget is not finite: the loop has no static stiffness")
    return ErrorBudget(load, threshold, load + threshold, allowed_error)
