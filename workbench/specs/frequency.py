"""Frequency-domain and linear specs: margins, sensitivity, disk margin, bandwidth, stiffness, damping.

Measures come from the exact analysis (:mod:`workbench.analysis`); proxies are the smooth
constraints the CasADi tuner uses, written on real and imaginary parts (CasADi has no complex
type) at frequencies taken from the certified analysis of the current design — the crossover
frequencies become decision variables so the margin constraints are exact at the optimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from workbench.analysis.frequency import frequency_grid, gain_crossovers, peak, phase_crossovers, to_continuous
from workbench.errors import ParameterError
from workbench.specs.base import Evidence, Proxy, Spec


#: |T|² at the −3 dB bandwidth, as :func:`workbench.analysis.frequency.bandwidth` measures it
HALF_POWER = 10 ** (-6 / 20)

#: phase crossovers with a gain margin this far above the limit are not pinned by the proxy, dB
UNPINNED_EXCESS_DB = 60.0


def _squared(pair):
    return pair[0] ** 2 + pair[1] ** 2


def _window(evidence: Evidence, count: int = 40) -> np.ndarray:
    """Log grid from a decade below the gain crossover to past the phase crossover (proxy frequencies)."""
    low = evidence.analysis.phase_margin.frequency
    high = evidence.analysis.gain_margin.frequency
    low = low / 10 if math.isfinite(low) else frequency_grid(evidence.analysis.loop.open_loop)[0] * 1e3
    high = high * 3 if math.isfinite(high) else low * 1e3
    return np.logspace(math.log10(low), math.log10(max(high, 10 * low)), count)


@dataclass(frozen=True, kw_only=True)
class GainMarginSpec(Spec):
    """Gain (amplitude) margin at the valve input ≥ ``limit`` dB (Rydberg eq. 4-25).

    Proxy: at every phase crossover ω180 of the current design, a decision variable with
    ``Im L(jω180) = 0`` and ``−Re L(jω180)·10^(limit/20) ≤ 1`` (exact at the optimum).
    Crossovers that appear during the solve are caught by the certificate and added on retry;
    so are crossings more than :data:`UNPINNED_EXCESS_DB` above the limit, which are left out:
    the loop passes there through the origin or next to it (|L| → 0 at the imaginary-axis zeros of
    acceleration feedback, say), where the normalised equality is ill-conditioned and no margin is at stake.
    """

    kind: ClassVar[str] = "gain_margin"
    unit: ClassVar[str] = "dB"
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 60.0)

    def measure(self, evidence: Evidence) -> float:
        return evidence.analysis.gain_margin.value_db

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        proxy = Proxy()
        factor = 10 ** (self.limit / 20)
        for crossover in phase_crossovers(evidence.analysis.loop.open_loop):
            if crossover.value_db > self.limit + UNPINNED_EXCESS_DB:
                continue
            w = ca.SX.sym("omega_180")
            real, imag = loop.open_loop_response(w)
            size = 10 ** (-crossover.value_db / 20)
            proxy.variables.append((w, crossover.frequency, crossover.frequency / 2, crossover.frequency * 2))
            proxy.equalities.append(imag / size)
            proxy.inequalities.append(-real * factor - 1.0)
        return proxy


@dataclass(frozen=True, kw_only=True)
class PhaseMarginSpec(Spec):
    """Phase margin at the valve input ≥ ``limit`` degrees.

    Proxy: at every gain crossover ωc, a decision variable with ``|L(jωc)|² = 1`` and
    ``Re L(jωc) ≥ −cos(limit)`` (exact at the optimum).
    """

    kind: ClassVar[str] = "phase_margin"
    unit: ClassVar[str] = "deg"
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 90.0)

    def measure(self, evidence: Evidence) -> float:
        return evidence.analysis.phase_margin.value_deg

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        proxy = Proxy()
        for crossover in gain_crossovers(evidence.analysis.loop.open_loop):
            w = ca.SX.sym("omega_c")
            value = loop.open_loop_response(w)
            proxy.variables.append((w, crossover.frequency, crossover.frequency / 2, crossover.frequency * 2))
            proxy.equalities.append(_squared(value) - 1.0)
            proxy.inequalities.append(-value[0] - math.cos(math.radians(self.limit)))
        return proxy


@dataclass(frozen=True, kw_only=True)
class SensitivityPeakSpec(Spec):
    """Peak sensitivity ``Ms = max |1/(1 + L(jω))|`` ≤ ``limit`` (> 1). Proxy: ``Ms²·|1 + L|² ≥ 1`` on a grid."""

    kind: ClassVar[str] = "sensitivity_peak"
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "max"
    valid_range: ClassVar[tuple[float, float]] = (1.0, math.inf)

    def measure(self, evidence: Evidence) -> float:
        return peak(evidence.analysis.loop.open_loop, lambda l: 1.0 / abs(1.0 + l))[0]

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        grid = _window(evidence)
        return Proxy(inequalities=[1.0 - self.limit**2 * _squared(loop.sensitivity_denominator(grid))])


@dataclass(frozen=True, kw_only=True)
class DiskMarginSpec(Spec):
    """Symmetric disk margin ``α = 1/max |(1 − L)/(2(1 + L))|`` ≥ ``limit`` (0 < α < 2).

    α guarantees stability for simultaneous gain changes in ``[(2 − α)/(2 + α), (2 + α)/(2 − α)]``
    and phase changes up to ``2·atan(α/2)`` (Seiler et al., 2020). Proxy: ``α²|1 − L|² ≤ 4|1 + L|²`` on a grid.
    """

    kind: ClassVar[str] = "disk_margin"
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 2.0)

    def measure(self, evidence: Evidence) -> float:
        worst = peak(evidence.analysis.loop.open_loop, lambda l: abs(1.0 - l) / (2.0 * abs(1.0 + l)))[0]
        return 1.0 / worst

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        real, imag = loop.open_loop_response(_window(evidence))
        return Proxy(inequalities=[self.limit**2 * ((1 - real) ** 2 + imag**2) / 4 - ((1 + real) ** 2 + imag**2)])


@dataclass(frozen=True, kw_only=True)
class BandwidthSpec(Spec):
    """Closed-loop −3 dB bandwidth of position/reference ≥ ``limit`` rad/s. Proxy: ``|T| ≥ −3 dB`` at the limit and half of it."""

    kind: ClassVar[str] = "bandwidth_min"
    unit: ClassVar[str] = "rad/s"
    sense: ClassVar[str] = "min"

    def measure(self, evidence: Evidence) -> float:
        return evidence.analysis.bandwidth

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        return Proxy(inequalities=[HALF_POWER - _squared(loop.tracking_response(np.array([self.limit / 2, self.limit])))])


@dataclass(frozen=True, kw_only=True)
class MaximumBandwidthSpec(Spec):
    """Closed-loop −3 dB bandwidth ≤ ``limit`` rad/s (e.g. to stay below structural modes). Proxy: ``|T(j·limit)| ≤ −3 dB``."""

    kind: ClassVar[str] = "bandwidth_max"
    unit: ClassVar[str] = "rad/s"
    sense: ClassVar[str] = "max"

    def measure(self, evidence: Evidence) -> float:
        return evidence.analysis.bandwidth

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        return Proxy(inequalities=[_squared(loop.tracking_response(np.array([self.limit]))) - HALF_POWER])


@dataclass(frozen=True, kw_only=True)
class StaticStiffnessSpec(Spec):
    """Static closed-loop stiffness ``−ΔF_L/ΔXp`` ≥ ``limit`` N/m (Appendix 1, slide c1). Proxy: DC compliance."""

    kind: ClassVar[str] = "static_stiffness"
    unit: ClassVar[str] = "N/m"
    sense: ClassVar[str] = "min"

    def measure(self, evidence: Evidence) -> float:
        return evidence.analysis.static_stiffness

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        return Proxy(inequalities=[-loop.static_compliance() * self.limit - 1.0])


@dataclass(frozen=True, kw_only=True)
class DynamicComplianceSpec(Spec):
    """``max |ΔXp/ΔF_L(jω)|`` over the band ``[low, high]`` rad/s ≤ ``limit`` m/N (Rydberg §7.1.2). Proxy: on a grid."""

    band: tuple[float, float]

    kind: ClassVar[str] = "dynamic_compliance"
    unit: ClassVar[str] = "m/N"
    sense: ClassVar[str] = "max"

    def __post_init__(self) -> None:
        super().__post_init__()
        low, high = self.band
        if not 0 < low < high:
            raise ParameterError("band", self.band, "(low, high) rad/s with 0 < low < high", type(self).__name__)

    def _grid(self) -> np.ndarray:
        return np.logspace(math.log10(self.band[0]), math.log10(self.band[1]), 200)

    def measure(self, evidence: Evidence) -> float:
        return float(np.max(1.0 / evidence.analysis.dynamic_stiffness(self._grid())))

    def proxy(self, loop, evidence: Evidence) -> Proxy:
        return Proxy(inequalities=[_squared(loop.compliance_response(self._grid()[::10])) / self.limit**2 - 1.0])


@dataclass(frozen=True, kw_only=True)
class DampingSpec(Spec):
    """Damping ratio of every oscillatory closed-loop pole below ``frequency_limit`` rad/s ≥ ``limit`` (certified only)."""

    frequency_limit: float = math.inf

    kind: ClassVar[str] = "damping"
    unit: ClassVar[str] = ""
    sense: ClassVar[str] = "min"
    valid_range: ClassVar[tuple[float, float]] = (0.0, 1.0)

    def measure(self, evidence: Evidence) -> float:
        system = evidence.analysis.loop.system
        poles = to_continuous(system, system.poles())
        oscillatory = poles[(poles.imag > 0) & (np.abs(poles) <= self.frequency_limit)]
        return float(np.min(-oscillatory.real / np.abs(oscillatory))) if oscillatory.size else 1.0


@dataclass(frozen=True, kw_only=True)
class VelocityErrorSpec(Spec):
    """Following error ``v/K_v`` at the constant velocity ``velocity`` m/s ≤ ``limit`` m (Rydberg §9.2; 0 for type 2)."""

    velocity: float

    kind: ClassVar[str] = "velocity_error"
    unit: ClassVar[str] = "m"
    sense: ClassVar[str] = "max"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.velocity > 0:
            raise ParameterError("velocity", self.velocity, "> 0 m/s", type(self).__name__)

    def measure(self, evidence: Evidence) -> float:
        kv = evidence.analysis.K_v
        return 0.0 if kv == math.inf else (self.velocity / kv if kv > 0 else math.inf)
