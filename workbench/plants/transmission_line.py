"""Lossless hydraulic transmission line as a ladder of lumped π segments.

Hydraulic-robot force-control paper, digest ``force_control_paper.md`` §1.5: the line between a
valve port and a cylinder port has inertance ``I = ρL/A`` and capacitance ``C = A·L/β``; the paper
gives no viscosity, so the line is lossless. With ``n`` segments the line has ``n`` flows
``q_k`` (segment inertance ``I/n``) and ``n + 1`` node pressures ``p_k`` (capacitance ``C/n``
inside, ``C/(2n)`` at the two ends, the π form)::

    (I/n)·q̇_k = p_{k−1} − p_k,        k = 1 … n
    C_k·ṗ_k   = q_k − q_{k+1}          with q_0 = flow_in, q_{n+1} = flow_out

Both ends are flow driven (a valve delivers ``flow_in``, a cylinder draws ``flow_out``), so the
line couples to flow-source and capacitive components without algebraic loops. Its closed-closed
modes are exactly ``ω_k = (2n/√(IC))·sin(kπ/(2n))``, tending to the half-wave ``k·c/(2L)`` of the
distributed line as ``n → ∞``; the quarter-wave ``c/(4L)`` (§1.5, 588 Hz) is the first mode when one
end is held at constant pressure. No regularisation: the model is linear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import ParameterError
from workbench.plants.base import Plant
from workbench.plants.validation import require_positive


@dataclass(frozen=True, kw_only=True)
class TransmissionLine(Plant):
    """Lossless line of ``segments`` lumped π segments (digest §1.5), SI units.

    States ``q1 … qn`` (m³/s, positive toward the outlet) and ``p0 … pn`` (Pa, ``p0`` at the inlet).
    Inputs ``flow_in``, ``flow_out`` (m³/s); outputs ``pressure_in``, ``pressure_out`` (Pa).

    Attributes
    ----------
    area : float
        Bore area A_pl, m².
    length : float
        L_pl, m.
    density : float
        ρ, kg/m³.
    bulk_modulus : float
        β, Pa.
    segments : int
        Number n of π segments (≥ 1).

    Examples
    --------
    Table 1 of the paper: the ¼-inch, 0.5 m line.

    >>> line = TransmissionLine(area=3.1669e-5, length=0.5, density=867.0, bulk_modulus=1.2e9)
    >>> round(line.quarter_wave_frequency)
    588
    """

    area: float
    length: float
    density: float
    bulk_modulus: float
    segments: int = 4

    def __post_init__(self) -> None:
        owner = type(self).__name__
        require_positive(owner, "area", self.area, "m^2")
        require_positive(owner, "length", self.length, "m")
        require_positive(owner, "density", self.density, "kg/m^3")
        require_positive(owner, "bulk_modulus", self.bulk_modulus, "Pa")
        if not isinstance(self.segments, int) or isinstance(self.segments, bool) or self.segments < 1:
            raise ParameterError("segments", self.segments, "an integer >= 1", owner)

    @property
    def state_names(self) -> tuple[str, ...]:
        n = self.segments
        return tuple(f"q{k}" for k in range(1, n + 1)) + tuple(f"p{k}" for k in range(n + 1))

    input_names = ("flow_in", "flow_out")
    output_names = ("pressure_in", "pressure_out")

    @property
    def inertance(self) -> float:
        """I = ρL/A, kg/m⁴."""
        return self.density * self.length / self.area

    @property
    def capacitance(self) -> float:
        """C = A·L/β, m³/Pa."""
        return self.area * self.length / self.bulk_modulus

    @property
    def wave_speed(self) -> float:
        """c = √(β/ρ), m/s."""
        return math.sqrt(self.bulk_modulus / self.density)

    @property
    def quarter_wave_frequency(self) -> float:
        """c/(4L), Hz: first mode of the distributed line with one end at constant pressure."""
        return self.wave_speed / (4 * self.length)

    def mode_frequencies(self) -> np.ndarray:
        """Closed-closed modes ``(2n/√(IC))·sin(kπ/(2n))``, k = 1 … n, of this ladder, rad/s."""
        n = self.segments
        return 2 * n / math.sqrt(self.inertance * self.capacitance) * np.sin(np.arange(1, n + 1) * math.pi / (2 * n))

    @property
    def state_scale(self) -> np.ndarray:
        n = self.segments
        return np.concatenate([np.full(n, 1e-4), np.full(n + 1, 1e7)])

    @property
    def input_scale(self) -> np.ndarray:
        return np.full(2, 1e-4)

    def rates(self, x, flow_in, flow_out, outlet_capacitance=0.0) -> list:
        """State derivatives with an extra capacitance (m³/Pa, e.g. a cylinder chamber ``V/β``) at the outlet node."""
        n = self.segments
        flows, pressures = [flow_in, *x[:n], flow_out], x[n:]
        segment_inertance = self.inertance / n
        node_capacitance = [self.capacitance / n] * (n + 1)
        node_capacitance[0] = self.capacitance / (2 * n)
        node_capacitance[-1] = self.capacitance / (2 * n) + outlet_capacitance
        return ([(pressures[k] - pressures[k + 1]) / segment_inertance for k in range(n)]
                + [(flows[k] - flows[k + 1]) / node_capacitance[k] for k in range(n + 1)])

    def ode(self, x, u):
        return self.rates(x, u[0], u[1])

    def output(self, x, u):
        return [x[self.segments], x[-1]]
