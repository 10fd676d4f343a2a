"""Spool dynamics of a servo valve, in normalised spool position (1 = rated opening).

Rydberg §3.8: a valve slower than 50 Hz is modelled as first order, ``Ksv/(1 + s/ωv)``; a
faster one as second order, ``Ksv/(1 + 2δv s/ωv + s²/ωv²)``; when the valve is much faster
than the hydraulic resonance it may be taken as static. The command is the normalised current
``i/iN``, already saturated by the valve (see :class:`~workbench.plants.valves.ServoValve`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from workbench.plants.validation import require_positive


@dataclass(frozen=True)
class StaticValve:
    """No spool dynamics: the spool follows the command instantly."""

    state_names: ClassVar[tuple[str, ...]] = ()

    def spool_position(self, states: list, command):
        """Normalised spool position given the dynamic states and the command."""
        return command

    def derivatives(self, states: list, command) -> list:
        """Time derivatives of the dynamic states."""
        return []


@dataclass(frozen=True)
class FirstOrderValve:
    """First-order spool dynamics ``1/(1 + s/ωv)`` (Rydberg eq. 4-23, §3.8).

    Attributes
    ----------
    bandwidth : float
        Break frequency ωv in rad/s (−45° and −3 dB point of this model).
    """

    bandwidth: float

    state_names: ClassVar[tuple[str, ...]] = ("spool",)

    def __post_init__(self) -> None:
        require_positive("FirstOrderValve", "bandwidth", self.bandwidth, "rad/s")

    def spool_position(self, states: list, command):
        return states[0]

    def derivatives(self, states: list, command) -> list:
        return [self.bandwidth * (command - states[0])]


@dataclass(frozen=True)
class SecondOrderValve:
    """Second-order spool dynamics ``1/(1 + 2δv s/ωv + s²/ωv²)`` (Rydberg §3.8).

    The second state is the spool velocity divided by ωv, so both states are of order one.

    Attributes
    ----------
    natural_frequency : float
        ωv in rad/s; the phase is −90° there, the book's definition of valve bandwidth.
    damping : float
        Damping ratio δv (> 0).
    """

    natural_frequency: float
    damping: float = 0.7

    state_names: ClassVar[tuple[str, ...]] = ("spool", "spool_rate")

    def __post_init__(self) -> None:
        require_positive("SecondOrderValve", "natural_frequency", self.natural_frequency, "rad/s")
        require_positive("SecondOrderValve", "damping", self.damping, "(dimensionless)")

    def spool_position(self, states: list, command):
        return states[0]

    def derivatives(self, states: list, command) -> list:
        w = self.natural_frequency
        return [w * states[1], w * (command - states[0]) - 2.0 * self.damping * w * states[1]]


ValveDynamics = StaticValve | FirstOrderValve | SecondOrderValve
