"""Force servo of the hydraulic-robot paper: flapper-nozzle valve, two lines, cylinder, pendulum load.

Digest ``force_control_paper.md`` §1.5–§1.7 (Fig. 2(b), Fig. 4). The
:class:`~workbench.plants.flapper_nozzle.FlapperNozzleValve` feeds port A (B) into the inlet of
line A (B), a :class:`~workbench.plants.transmission_line.TransmissionLine`; each line's outlet
node *is* the cylinder chamber, its capacitance the line's ``C/(2n)`` plus ``V_j(x_p)/β``::

    (C/(2n) + V_1/β)·ṗ_A = q_n,A − A·ẋ_p − Q_li,   (C/(2n) + V_2/β)·ṗ_B = q_n,B + A·ẋ_p + Q_li
    Q_li = (p_A − p_B)/R_li,   V_1 = A·x_p,  V_2 = A·(stroke − x_p)   (SymmetricCylinder, V_0 at mid-stroke)

The rod drives a pendulum through a lever ``r`` (small-angle linkage, ``φ = (x_p − stroke/2)/r``;
the paper gives no pendulum data, so the :class:`Pendulum` values are assumptions)::

    (m_p + J_L/r²)·ẍ_p = A·(p_A − p_B) − B·ẋ_p − F_fr(ẋ_p) − (m_L·g·l_c/r)·sin φ
    F_fr(v) = [F_c + (F_s − F_c)·exp(−|v|/C_s)]·sign(v)   (§1.6; |v| = √(v² + w²), sign = tanh(v/w))

Regularisation: ``w = velocity_width`` (1e-4 m/s), so friction is viscous-like below ~0.1 mm/s
instead of sticking. The output ``force`` is ``A·(p_A − p_B)`` (§1.7).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from workbench.plants import smooth
from workbench.plants.actuators import SymmetricCylinder
from workbench.plants.base import Plant
from workbench.plants.flapper_nozzle import FlapperNozzleValve
from workbench.plants.transmission_line import TransmissionLine
from workbench.plants.validation import require_non_negative, require_positive

GRAVITY = 9.81


def table_1_line(valve: FlapperNozzleValve, segments: int = 4) -> TransmissionLine:
    """Table 1's pipe between valve and cylinder (A_pl = 3.1669e-5 m², L_pl = 0.5 m) with the valve's oil."""
    return TransmissionLine(area=3.1669e-5, length=0.5, density=valve.density, bulk_modulus=valve.bulk_modulus,
                            segments=segments)


@dataclass(frozen=True, kw_only=True)
class Pendulum:
    """Point-mass pendulum driven by the rod through a lever (assumed data; the paper gives none).

    Attributes
    ----------
    mass : float
        m_L, kg.
    length : float
        l_c, pivot to mass, m.
    lever : float
        r, pivot to rod joint, m.
    """

    mass: float = 10.0
    length: float = 0.5
    lever: float = 0.1

    def __post_init__(self) -> None:
        for name, unit in (("mass", "kg"), ("length", "m"), ("lever", "m")):
            require_positive("Pendulum", name, getattr(self, name), unit)

    @property
    def equivalent_mass(self) -> float:
        """J_L/r² = m_L·l_c²/r², kg at the rod."""
        return self.mass * self.length ** 2 / self.lever ** 2

    @property
    def gravity_force(self) -> float:
        """m_L·g·l_c/r, N at the rod: the largest rod force gravity can balance."""
        return self.mass * GRAVITY * self.length / self.lever


@dataclass(frozen=True, kw_only=True)
class FlapperNozzleForceServo(Plant):
    """Valve + two lines + equal-area cylinder + pendulum (Table 1 values as defaults), SI units.

    Attributes
    ----------
    valve : FlapperNozzleValve
    line : TransmissionLine
        The same line on both sides (Table 1: A_pl, L_pl).
    piston_area : float
        A, m².
    chamber_volume : float
        V_0, each chamber at mid-stroke, m³ (stroke = 2V_0/A).
    leakage_resistance : float
        R_li, Pa·s/m³ (Table 1 "10E14", read literally as 1e15).
    piston_mass : float
        m_p, kg.
    viscous_friction : float
        B, N·s/m.
    coulomb_friction, static_friction : float
        F_c, F_s, N.
    stribeck_velocity : float
        C_s, m/s.
    velocity_width : float
        w of the smooth |v| and sign, m/s.
    load : Pendulum
    """

    valve: FlapperNozzleValve = field(default_factory=FlapperNozzleValve.table_1)
    line: TransmissionLine = field(default_factory=lambda: table_1_line(FlapperNozzleValve.table_1()))
    piston_area: float = 1.7671e-4
    chamber_volume: float = 1.9439e-5
    leakage_resistance: float = 1e15
    piston_mass: float = 0.1
    viscous_friction: float = 1000.0
    coulomb_friction: float = 100.0
    static_friction: float = 100.0
    stribeck_velocity: float = 0.02
    velocity_width: float = 1e-4
    load: Pendulum = field(default_factory=Pendulum)

    input_names = ("current",)
    output_names = ("force", "position", "spool_position")

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, unit in (("piston_area", "m^2"), ("chamber_volume", "m^3"), ("leakage_resistance", "Pa*s/m^3"),
                           ("piston_mass", "kg"), ("stribeck_velocity", "m/s"), ("velocity_width", "m/s")):
            require_positive(owner, name, getattr(self, name), unit)
        for name in ("viscous_friction", "coulomb_friction", "static_friction"):
            require_non_negative(owner, name, getattr(self, name), "N or N*s/m")

    @property
    def cylinder(self) -> SymmetricCylinder:
        """The equal-area cylinder, stroke 2V_0/A, internal leakage 1/R_li."""
        return SymmetricCylinder(piston_area=self.piston_area, stroke=2 * self.chamber_volume / self.piston_area,
                                 internal_leakage=1 / self.leakage_resistance)

    @property
    def state_names(self) -> tuple[str, ...]:
        line = self.line.state_names
        return (self.valve.state_names + tuple(f"a_{s}" for s in line) + tuple(f"b_{s}" for s in line)
                + ("position", "velocity"))

    @property
    def state_scale(self) -> np.ndarray:
        return np.concatenate([self.valve.state_scale, self.line.state_scale, self.line.state_scale, [1e-2, 0.1]])

    @property
    def input_scale(self) -> np.ndarray:
        return np.array([0.03])

    def _split(self, x):
        n_valve, n_line = len(self.valve.state_names), len(self.line.state_names)
        return (x[:n_valve], x[n_valve:n_valve + n_line], x[n_valve + n_line:n_valve + 2 * n_line], x[-2], x[-1])

    def friction(self, velocity):
        """F_fr(v), N (§1.6, smooth)."""
        speed = smooth.magnitude(velocity, self.velocity_width)
        decay = ca.exp(-speed / self.stribeck_velocity)
        level = self.coulomb_friction + (self.static_friction - self.coulomb_friction) * decay
        return level * smooth.sign(velocity, self.velocity_width) + self.viscous_friction * velocity

    def ode(self, x, u):
        valve_x, line_a, line_b, position, velocity = self._split(x)
        port_a, port_b = line_a[self.line.segments], line_b[self.line.segments]
        chamber_a, chamber_b = line_a[-1], line_b[-1]
        valve_u = [u[0], port_a, port_b]
        flow_a, flow_b = self.valve.port_flows(-valve_x[5], port_a, port_b)
        cylinder, beta = self.cylinder, self.valve.bulk_modulus
        volume_a, volume_b = cylinder.chamber_volumes(position)
        leakage, _ = cylinder.leakage_flows(chamber_a, chamber_b)
        displacement = self.piston_area * velocity
        angle = (position - cylinder.stroke / 2) / self.load.lever
        acceleration = (self.piston_area * (chamber_a - chamber_b) - self.friction(velocity)
                        - self.load.gravity_force * ca.sin(angle)) / (self.piston_mass + self.load.equivalent_mass)
        return (self.valve.ode(valve_x, valve_u)
                + self.line.rates(line_a, flow_a, displacement + leakage, volume_a / beta)
                + self.line.rates(line_b, flow_b, -displacement - leakage, volume_b / beta)
                + [velocity, acceleration])

    def output(self, x, u):
        _, line_a, line_b, position, _ = self._split(x)
        return [self.piston_area * (line_a[-1] - line_b[-1]), position, -x[5]]

    def rest_state(self, force: float = 0.0) -> np.ndarray:
        """A state at rest holding ``force`` (N) against gravity, spool centred and both lines at uniform pressure."""
        ps = self.valve.supply_pressure
        null = self.valve.operating_point(0.0).state
        n = self.line.segments
        half = force / (2 * self.piston_area)
        line_a = [0.0] * n + [ps / 2 + half] * (n + 1)
        line_b = [0.0] * n + [ps / 2 - half] * (n + 1)
        angle = math.asin(force / self.load.gravity_force)
        return np.array([*null, *line_a, *line_b, self.cylinder.stroke / 2 + self.load.lever * angle, 0.0])
