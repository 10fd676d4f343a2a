"""Servo valves: four-way and three-way spool valves with turbulent metering edges.

Conventions (Rydberg ch. 3): matched, symmetric valve; tank pressure 0 (gauge); the spool
position is normalised, ``x̂ = xv/xvN`` with ``x̂ = 1`` at rated current ``iN``; current
``i`` drives the spool through ``x̂ = i/iN`` (saturated at ``current_limit``) and the valve
dynamics of :mod:`workbench.plants.valve_dynamics`.

Each metering edge obeys the turbulent orifice law ``q = Ce·a(x̂)·sign(Δp)·√|Δp|`` with
``Ce = Cq·w·xvN·√(2/ρ)`` (eq. 3-1 written per edge). Regularisation: ``sign·√`` is
:func:`~workbench.plants.smooth.signed_sqrt` with width ``pressure_width`` (0.1 bar by default;
relative flow error ``width²/(4Δp²)``, 2.5e-5 at 10 bar and 1e-6 at 50 bar across an edge); on a
critical-centre valve the switch between the supply and the tank edge at ``x̂ = 0`` is a tanh
step of width ``spool_width`` (1e-5 of rated stroke), which keeps ``q = 0`` and the textbook null
gains exactly at ``x̂ = 0``; on an under-lapped valve the edge openings ``max(U ± xv, 0)`` use
:func:`~workbench.plants.smooth.ramp` of the same width. Laminar centre leakage (eq. 3-14/3-15)
is a conductance on every edge, sized so the valve's null flow-pressure coefficient equals
``centre_leakage`` (Kc0); the blocked-port centre flow of a four-way valve is then
``qc = Kc0·ps`` (Appendix 1, slide b2), of a three-way valve ``Kc0·ps/4``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import casadi as ca

from workbench.plants import smooth
from workbench.plants.validation import (
    require_in_range,
    require_non_negative,
    require_operating_point,
    require_positive,
)
from workbench.plants.valve_dynamics import StaticValve, ValveDynamics


@dataclass(frozen=True)
class ValveCoefficients:
    """Linearised valve coefficients at one operating point (Rydberg eqs. 3-3 to 3-8).

    ``ΔQL = K_qi·Δi − K_ci·ΔpL``. The per-metre values need the spool stroke and are ``None``
    without it.

    Attributes
    ----------
    K_qi : float
        Flow gain per current ∂qL/∂i, m³/(s·A).
    K_ci : float
        Flow-pressure coefficient −∂qL/∂pL, m⁵/(N·s) (the same quantity as K_c).
    K_pi : float
        Pressure sensitivity per current K_qi/K_ci, Pa/A (``inf`` for an ideal valve at null).
    K_q : float or None
        Flow gain per spool stroke ∂qL/∂xv, m²/s.
    K_p : float or None
        Pressure sensitivity per spool stroke K_q/K_c, Pa/m.
    """

    K_qi: float
    K_ci: float
    K_pi: float
    K_q: float | None = None
    K_p: float | None = None

    @property
    def K_c(self) -> float:
        """Flow-pressure coefficient, m⁵/(N·s) (equal to K_ci)."""
        return self.K_ci


@dataclass(frozen=True, kw_only=True)
class ServoValve:
    """Common parameters and behaviour of spool servo valves; use a concrete subclass.

    Attributes
    ----------
    rated_flow : float
        Catalogue flow qN in m³/s at rated current and the rated valve drop (both edges of a
        four-way valve in series, the single edge of a three-way valve).
    rated_current : float
        Rated (nominal) current iN in A.
    rated_pressure_drop : float
        Valve drop at which ``rated_flow`` is specified, Pa (catalogue: 70 bar, §1.5.1).
    centre_leakage : float
        Laminar null flow-pressure coefficient Kc0 in m⁵/(N·s) (≥ 0).
    dynamics : StaticValve | FirstOrderValve | SecondOrderValve
        Spool dynamics.
    current_limit : float or None
        Saturation of the input current in A; ``None`` means the rated current, ``math.inf``
        no saturation.
    spool_stroke : float or None
        Spool displacement at rated current, m; only needed for per-metre coefficients.
    underlap_ratio : float
        Underlap U as a fraction of the rated spool stroke; 0 is a critical-centre valve,
        > 0 an open-centre (under-lapped) valve (§3.6).
    pressure_width, spool_width : float
        Regularisation widths (Pa; fraction of rated stroke), see the module docstring.
    """

    rated_flow: float
    rated_current: float
    rated_pressure_drop: float = 70e5
    centre_leakage: float = 0.0
    dynamics: ValveDynamics = field(default_factory=StaticValve)
    current_limit: float | None = None
    spool_stroke: float | None = None
    underlap_ratio: float = 0.0
    pressure_width: float = 1e4
    spool_width: float = 1e-5

    #: number of metering edges in series at the rated point
    rated_edges: ClassVar[int]
    #: laminar conductance of one edge per unit of ``centre_leakage``
    leakage_per_edge: ClassVar[float]

    def __post_init__(self) -> None:
        owner = type(self).__name__
        require_positive(owner, "rated_flow", self.rated_flow, "m^3/s")
        require_positive(owner, "rated_current", self.rated_current, "A")
        require_positive(owner, "rated_pressure_drop", self.rated_pressure_drop, "Pa")
        require_non_negative(owner, "centre_leakage", self.centre_leakage, "m^5/(N*s)")
        if self.current_limit is not None and self.current_limit != math.inf:
            require_positive(owner, "current_limit", self.current_limit, "A")
        if self.spool_stroke is not None:
            require_positive(owner, "spool_stroke", self.spool_stroke, "m")
        require_in_range(owner, "underlap_ratio", self.underlap_ratio, 0.0, 1.0, "(fraction of rated stroke)")
        require_positive(owner, "pressure_width", self.pressure_width, "Pa")
        require_positive(owner, "spool_width", self.spool_width, "(fraction of rated stroke)")

    @classmethod
    def from_geometry(
        cls,
        *,
        discharge_coefficient: float,
        area_gradient: float,
        spool_stroke: float,
        density: float,
        rated_current: float,
        underlap: float = 0.0,
        rated_pressure_drop: float = 70e5,
        **parameters,
    ) -> ServoValve:
        """Build a valve from its metering geometry (§3.2.1: ``w = fsc·π·ds``).

        Parameters
        ----------
        discharge_coefficient : float
            Cq (about 0.6–0.7).
        area_gradient : float
            w in m.
        spool_stroke : float
            Spool displacement at rated current, m.
        density : float
            ρ in kg/m³.
        rated_current : float
            iN in A.
        underlap : float
            U in m (0: critical centre).
        rated_pressure_drop : float
            Pa.
        **parameters
            Further fields of the valve class (``centre_leakage``, ``dynamics``, ...).
        """
        owner = cls.__name__
        for name, value, unit in (("discharge_coefficient", discharge_coefficient, ""),
                                  ("area_gradient", area_gradient, "m"), ("spool_stroke", spool_stroke, "m"),
                                  ("density", density, "kg/m^3")):
            require_positive(owner, name, value, unit)
        edge = discharge_coefficient * area_gradient * spool_stroke * math.sqrt(2.0 / density)
        ratio = underlap / spool_stroke
        rated_flow = edge * (1.0 + ratio) * math.sqrt(rated_pressure_drop / cls.rated_edges)
        return cls(rated_flow=rated_flow, rated_current=rated_current, rated_pressure_drop=rated_pressure_drop,
                   spool_stroke=spool_stroke, underlap_ratio=ratio, **parameters)

    # -- derived constants -------------------------------------------------------------------
    @property
    def edge_coefficient(self) -> float:
        """Ce = Cq·w·xvN·√(2/ρ): flow of one fully opened edge per √Pa, m³/(s·√Pa)."""
        return self.rated_flow / ((1.0 + self.underlap_ratio) * math.sqrt(self.rated_pressure_drop / self.rated_edges))

    @property
    def saturation_current(self) -> float:
        """Current at which the input saturates, A."""
        return self.rated_current if self.current_limit is None else self.current_limit

    @property
    def spool_gain(self) -> float | None:
        """Ki = xvN/iN in m/A, or ``None`` without a spool stroke."""
        return None if self.spool_stroke is None else self.spool_stroke / self.rated_current

    # -- the nonlinear law ---------------------------------------------------------------------
    def spool_command(self, current):
        """Normalised spool command ``i/iN``, smoothly saturated at ``current_limit``."""
        command = current / self.rated_current
        limit = self.saturation_current / self.rated_current
        return command if limit == math.inf else smooth.clip(command, limit, self.spool_width)

    def metering_flow(self, spool, supply_drop, tank_drop):
        """Flow into a port from its supply edge minus the flow out through its tank edge.

        Parameters
        ----------
        spool : float or casadi.SX
            Normalised spool position; positive opens supply → port.
        supply_drop, tank_drop : float or casadi.SX
            Pressure drops ``ps − p`` and ``p − 0`` across the two edges, Pa.
        """
        ce, u = self.edge_coefficient, self.underlap_ratio
        if u == 0.0:
            # critical centre: one edge open at a time, switched smoothly at x̂ = 0 (eq. 3-1)
            on_supply = smooth.step(spool, self.spool_width)
            drop = on_supply * supply_drop + (1.0 - on_supply) * tank_drop
            turbulent = ce * spool * smooth.signed_sqrt(drop, self.pressure_width)
        else:
            # open centre: both edges open within the underlap, areas w·(U ± xv) (eq. 3-19/3-20)
            inlet = smooth.ramp(u + spool, self.spool_width)
            outlet = smooth.ramp(u - spool, self.spool_width)
            turbulent = ce * (inlet * smooth.signed_sqrt(supply_drop, self.pressure_width)
                              - outlet * smooth.signed_sqrt(tank_drop, self.pressure_width))
        laminar = self.leakage_per_edge * self.centre_leakage * (supply_drop - tank_drop)
        return turbulent + laminar

    # -- linearised coefficients -----------------------------------------------------------------
    pressure_name: ClassVar[str]

    def pressure_range(self, supply_pressure: float) -> tuple[float, float]:
        """Open interval of valid reference pressures (load or control pressure), Pa."""
        raise NotImplementedError

    def reference_flow(self, spool, pressure, supply_pressure):
        """The flow whose derivatives define Kq, Kc, Kp: load flow (four-way) or control flow (three-way)."""
        raise NotImplementedError

    def coefficients(self, current: float, pressure: float, supply_pressure: float) -> ValveCoefficients:
        """Kqi, Kci, Kpi (and Kq, Kp) at an operating point, from the nonlinear law by exact differentiation.

        Parameters
        ----------
        current : float
            Valve current i0, A (inside the saturation limits).
        pressure : float
            Load pressure pL0 (four-way) or control pressure pc0 (three-way), Pa.
        supply_pressure : float
            ps, Pa.
        """
        require_positive(type(self).__name__, "supply_pressure", supply_pressure, "Pa")
        low, high = self.pressure_range(supply_pressure)
        require_operating_point(type(self).__name__, self.pressure_name, pressure, low, high, "Pa")
        i, p = ca.SX.sym("i"), ca.SX.sym("p")
        q = self.reference_flow(i / self.rated_current, p, supply_pressure)
        grad = ca.Function("grad", [i, p], [ca.gradient(q, i), -ca.gradient(q, p)])
        k_qi, k_ci = (float(v) for v in grad(current, pressure))
        return self._coefficients(k_qi, k_ci)

    def _coefficients(self, k_qi: float, k_ci: float) -> ValveCoefficients:
        k_pi = k_qi / k_ci if k_ci > 0 else math.inf
        ki = self.spool_gain
        if ki is None:
            return ValveCoefficients(K_qi=k_qi, K_ci=k_ci, K_pi=k_pi)
        return ValveCoefficients(K_qi=k_qi, K_ci=k_ci, K_pi=k_pi, K_q=k_qi / ki, K_p=k_pi / ki)

    def null_coefficients(self, supply_pressure: float) -> ValveCoefficients:
        """Closed-form null coefficients (Rydberg eqs. 3-13, 3-23 to 3-25, 3-29 to 3-36, table 2.10)."""
        raise NotImplementedError

    def centre_flow(self, supply_pressure: float) -> float:
        """Supply flow at null with blocked ports, qc in m³/s (eq. 3-26; laminar part Kc0·ps for four ways):
        each of the ``rated_edges`` supply edges passes ``Ce·U·√(ps/2)`` plus its laminar share at ps/2."""
        return self.rated_edges * (self.edge_coefficient * self.underlap_ratio * math.sqrt(supply_pressure / 2)
                                   + self.leakage_per_edge * self.centre_leakage * supply_pressure / 2)


@dataclass(frozen=True, kw_only=True)
class FourWayValve(ServoValve):
    """Four-way spool valve: critical centre (``underlap_ratio = 0``) or open centre (> 0).

    Port A flow ``qA = f(x̂, ps − pA, pA)``, port B flow (out of the actuator)
    ``qB = −f(−x̂, ps − pB, pB)`` with ``f`` = :meth:`ServoValve.metering_flow`; load flow
    ``qL = (qA + qB)/2``, load pressure ``pL = pA − pB`` (eqs. 3-1, 3-21, 4-1, 4-18).

    Examples
    --------
    The Appendix-1 valve: 90 L/min at 70 bar, 50 mA, ps = 210 bar gives Kqi0 = 0.052 m³/(A·s):

    >>> valve = FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11)
    >>> round(valve.null_coefficients(21e6).K_qi, 4)
    0.052
    """

    rated_edges: ClassVar[int] = 2
    leakage_per_edge: ClassVar[float] = 1.0
    pressure_name: ClassVar[str] = "load_pressure"

    def pressure_range(self, supply_pressure: float) -> tuple[float, float]:
        return -supply_pressure, supply_pressure

    def port_flows(self, spool, pressure_a, pressure_b, supply_pressure):
        """Flow into port A and flow out of port B, m³/s."""
        into_a = self.metering_flow(spool, supply_pressure - pressure_a, pressure_a)
        out_of_b = -self.metering_flow(-spool, supply_pressure - pressure_b, pressure_b)
        return into_a, out_of_b

    def reference_flow(self, spool, pressure, supply_pressure):
        """Load flow at load pressure ``pressure`` with matched port pressures ``(ps ± pL)/2``."""
        q_a, q_b = self.port_flows(spool, (supply_pressure + pressure) / 2, (supply_pressure - pressure) / 2,
                                   supply_pressure)
        return (q_a + q_b) / 2

    def null_coefficients(self, supply_pressure: float) -> ValveCoefficients:
        ce, u = self.edge_coefficient, self.underlap_ratio
        half = math.sqrt(supply_pressure / 2)
        k_qi = (2.0 if u > 0 else 1.0) * ce * half / self.rated_current
        k_ci = self.centre_leakage + ce * u / math.sqrt(2 * supply_pressure)
        return self._coefficients(k_qi, k_ci)


@dataclass(frozen=True, kw_only=True)
class ThreeWayValve(ServoValve):
    """Three-way spool valve controlling one port C (§3.7), critical or open centre.

    Used with a differential cylinder whose rod side is held at supply pressure (§4.3).
    ``rated_flow`` is specified across the single supply edge. The null control pressure
    with Ah = 2·Ar is ps/2 (eq. 3-27).
    """

    rated_edges: ClassVar[int] = 1
    leakage_per_edge: ClassVar[float] = 0.5
    pressure_name: ClassVar[str] = "control_pressure"

    def pressure_range(self, supply_pressure: float) -> tuple[float, float]:
        return 0.0, supply_pressure

    def control_flow(self, spool, control_pressure, supply_pressure):
        """Flow into port C, m³/s (eqs. 3-28, 3-33)."""
        return self.metering_flow(spool, supply_pressure - control_pressure, control_pressure)

    def reference_flow(self, spool, pressure, supply_pressure):
        return self.control_flow(spool, pressure, supply_pressure)

    def null_coefficients(self, supply_pressure: float) -> ValveCoefficients:
        ce, u = self.edge_coefficient, self.underlap_ratio
        half = math.sqrt(supply_pressure / 2)
        k_qi = (2.0 if u > 0 else 1.0) * ce * half / self.rated_current
        k_ci = self.centre_leakage + ce * u / half
        return self._coefficients(k_qi, k_ci)

