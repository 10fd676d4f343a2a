"""Reference and disturbance profiles of time: step, ramp, sine, trapezoidal motion profile.

Each profile evaluates on floats and on CasADi symbols (so a whole rollout can live inside
CasADi) and lists its ``breakpoints``, the times where it is not smooth, at which the
simulator restarts its integrator. The same classes serve as load-force disturbances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from workbench.plants.validation import require_non_negative, require_positive


@dataclass(frozen=True)
class Constant:
    """A constant ``level``."""

    level: float = 0.0

    breakpoints: tuple[float, ...] = ()

    def value(self, time):
        return self.level + 0.0 * time


class _Onset:
    """Mixin of profiles that hold ``initial`` until ``time`` (s) and then change."""

    def __post_init__(self) -> None:
        require_non_negative(type(self).__name__, "time", self.time, "s")

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return (self.time,) if self.time > 0 else ()


@dataclass(frozen=True)
class Step(_Onset):
    """``initial`` before ``time``, ``initial + amplitude`` from ``time`` on."""

    amplitude: float
    time: float = 0.0
    initial: float = 0.0

    def value(self, time):
        if isinstance(time, (ca.SX, ca.MX)):
            return self.initial + self.amplitude * ca.if_else(time >= self.time, 1.0, 0.0)
        return self.initial + (self.amplitude if time >= self.time else 0.0)


@dataclass(frozen=True)
class Ramp(_Onset):
    """``initial + slope·(t − time)`` after ``time`` (slope in unit/s)."""

    slope: float
    time: float = 0.0
    initial: float = 0.0

    def value(self, time):
        return self.initial + self.slope * ca.fmax(time - self.time, 0.0)


@dataclass(frozen=True)
class Sine:
    """``offset + amplitude·sin(ω·t + phase)``, ω in rad/s."""

    amplitude: float
    frequency: float
    offset: float = 0.0
    phase: float = 0.0

    breakpoints: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        require_positive("Sine", "frequency", self.frequency, "rad/s")

    def value(self, time):
        return self.offset + self.amplitude * ca.sin(self.frequency * time + self.phase)


@dataclass(frozen=True)
class TrapezoidalProfile:
    """Point-to-point motion over ``distance`` with limited velocity and acceleration, starting at ``time``.

    Accelerates at ``max_acceleration`` to ``max_velocity`` (or a triangular profile if the
    distance is too short), cruises, and decelerates to rest at ``initial + distance``.
    """

    distance: float
    max_velocity: float
    max_acceleration: float
    time: float = 0.0
    initial: float = 0.0

    def __post_init__(self) -> None:
        require_positive("TrapezoidalProfile", "max_velocity", self.max_velocity, "m/s")
        require_positive("TrapezoidalProfile", "max_acceleration", self.max_acceleration, "m/s^2")
        require_non_negative("TrapezoidalProfile", "time", self.time, "s")

    @property
    def peak_velocity(self) -> float:
        return min(self.max_velocity, math.sqrt(abs(self.distance) * self.max_acceleration))

    @property
    def phases(self) -> tuple[float, float, float]:
        """Durations of acceleration, cruise and deceleration, s."""
        ramp = self.peak_velocity / self.max_acceleration
        cruise = abs(self.distance) / self.peak_velocity - ramp
        return ramp, max(cruise, 0.0), ramp

    @property
    def breakpoints(self) -> tuple[float, ...]:
        ramp, cruise, _ = self.phases
        t0 = self.time
        return tuple(t for t in (t0, t0 + ramp, t0 + ramp + cruise, t0 + 2 * ramp + cruise) if t > 0)

    def value(self, time):
        ramp, cruise, _ = self.phases
        a, v = self.max_acceleration, self.peak_velocity
        sign = 1.0 if self.distance >= 0 else -1.0
        t = ca.fmax(time - self.time, 0.0)
        accelerating = ca.fmin(t, ramp)
        cruising = ca.fmin(ca.fmax(t - ramp, 0.0), cruise)
        braking = ca.fmin(ca.fmax(t - ramp - cruise, 0.0), ramp)
        travelled = 0.5 * a * accelerating**2 + v * cruising + v * braking - 0.5 * a * braking**2
        return self.initial + sign * travelled


Profile = Constant | Step | Ramp | Sine | TrapezoidalProfile
