"""Two-stage flapper-nozzle servo valve with mechanical (feedback-spring) spool feedback.

The hydraulic-robot force-control paper (digest ``force_control_paper.md``) prints only its Table 1;
the equations are the digest's reconstruction §1.1–§1.4 (Merritt 1967, ch. 5), which give every
Table 1 valve parameter a place. Sign convention (§1): ``θ > 0`` moves the flapper tip toward
nozzle 2 (``x_f = L_f·θ``), which raises ``P_2`` and moves the spool left; the output spool
coordinate is ``x_v = −x_s`` so that ``x_v > 0`` for ``i > 0``.

Torque motor and armature (§1.1), current driven::

    J·θ̈ = K_t·i − B_a·θ̇ − K_θ·θ − K_f·L_fb·(L_fb·θ − x_s) + L_f·A_n·(P_1 − P_2) − L_f·F_seat

Pilot stage (§1.2), gaps ``g_1,2 = x_f0 ± x_f``, ``A_n = π d_n²/4``::

    Q_oj = C_d·π d_o²/4·√(2(P_s − P_j)/ρ),  Q_nj = C_d·π d_n g_j·√(2(P_j − P_r)/ρ),
    Q_ret = C_d·π d_r²/4·√(2(P_r − P_t)/ρ)
    Ṗ_1 = β/(V_s0 + A_s x_s)·(Q_o1 − Q_n1 − A_s ẋ_s),  Ṗ_2 = β/(V_s0 − A_s x_s)·(Q_o2 − Q_n2 + A_s ẋ_s)
    Ṗ_r = β/V_ret·(Q_n1 + Q_n2 − Q_ret)

Spool (§1.3, no flow force)::

    m_s·ẍ_s = A_s·(P_1 − P_2) − f_s·ẋ_s + K_f·(L_fb·θ − x_s)

Main-stage metering (§1.4, critical centre with clearance ``c``), flows *into* ports A and B::

    A_PA = A_BT = w·√(c² + max(x_v, 0)²),  A_AT = A_PB = w·√(c² + max(−x_v, 0)²)
    Q_A = C_d A_PA √(2(P_s − P_A)/ρ) − C_d A_AT √(2(P_A − P_t)/ρ),  Q_B likewise.

Seat contact (§1.1) is a one-sided spring–damper acting at the nozzle when ``|x_f| > x_f,max``::

    F_seat = K_seat·[ramp(x_f − x_max) − ramp(−x_f − x_max)] + R_seat·ẋ_f·[step(x_f − x_max) + step(−x_f − x_max)]

The digest writes the damping as ``R_seat·ẋ_f·sgn(x_f)`` inside the ``sgn(x_f)`` bracket, which
would make the seat damping *negative* on the ``x_f < 0`` side; here it always opposes ``ẋ_f``.
``R_seat`` (printed "Nms/rad") is used as N·s/m at the nozzle, as the digest does.

Regularisation: ``ramp``/``step`` of :mod:`workbench.plants.smooth` with width ``gap_width``
(1e-8 m by default, 1/3000 of ``x_f,max``; the spring force at zero penetration is
``K_seat·w/2`` = 0.025 N instead of 0, falling to ``K_seat·w²/(4 x_max)`` ≈ 4e-6 N at the
centred flapper) and the same ramp clips the nozzle gaps at 0; ``max(±x_v, 0)`` is a ramp of width
``spool_width`` (5e-7 m, so the null orifice area is ``w·√(c² + w_s²/4)``, 0.8 % above ``w·c``; narrower
widths leave central differences at the null unresolved);
signed square roots use :func:`~workbench.plants.smooth.signed_sqrt` with width ``pressure_width``
(1e3 Pa by default; relative flow error below ``width²/(4Δp²)``, 2.5e-5 at 0.1 bar).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from workbench.plants import smooth
from workbench.plants.base import OperatingPoint, Plant
from workbench.plants.validation import require_non_negative, require_positive

#: the "armature rotational angle–torque gain" as printed in Table 1 (digest §2, §3: suspect)
ARMATURE_STIFFNESS_AS_PRINTED = 9.45e-4
#: the digest's second reading (exponent error): a torque-motor stiffness of the usual order, N·m/rad
ARMATURE_STIFFNESS_CORRECTED = 9.45


@dataclass(frozen=True, kw_only=True)
class FlapperNozzleValve(Plant):
    """Two-stage flapper-nozzle servo valve; Table 1 symbols in brackets, SI units.

    States ``theta`` (rad), ``omega`` (rad/s), ``p1``, ``p2`` (spool-end pressures, Pa), ``pr``
    (flapper/return chamber, Pa), ``xs`` (spool, m, leftward negative), ``vs`` (m/s). Inputs
    ``current`` (A) and the load-port pressures ``pa``, ``pb`` (Pa). Outputs ``spool_position``
    ``x_v = −x_s`` (m), ``flow_a``, ``flow_b`` (m³/s into the ports), ``flapper`` ``x_f`` (m).

    Attributes
    ----------
    torque_gain : float
        K_t, N·m/A.
    armature_damping : float
        B_a, N·m·s/rad.
    inertia : float
        J, armature + flapper, kg·m².
    armature_stiffness : float
        K_θ, N·m/rad (≥ 0); see :data:`ARMATURE_STIFFNESS_AS_PRINTED` / ``_CORRECTED``.
    flapper_length : float
        L_f, pivot to nozzle, m.
    feedback_length : float
        L_fb, pivot to feedback-spring ball, m.
    null_gap : float
        x_f0 = x_f,max, flapper limiting displacement = null nozzle gap, m.
    nozzle_diameter, inlet_diameter, return_diameter : float
        d_n, d_o, d_r, m.
    seat_stiffness : float
        K_seat, N/m.
    seat_damping : float
        R_seat, N·s/m at the nozzle.
    spool_diameter : float
        d_s, m.
    end_volume, return_volume : float
        V_s0 (each spool end) and V_ret, m³.
    spool_mass : float
        m_s, kg.
    port_width : float
        w, area gradient, m.
    clearance : float
        c, radial clearance, m.
    spool_friction : float
        f_s, N·s/m.
    feedback_stiffness : float
        K_f, N/m.
    density : float
        ρ, kg/m³.
    bulk_modulus : float
        β, Pa.
    supply_pressure, tank_pressure : float
        P_s, P_t, Pa.
    discharge_coefficient : float
        C_d (not in Table 1; 0.61 assumed as in the digest §3).
    pressure_width, gap_width, spool_width : float
        Regularisation widths (Pa, m, m), see the module docstring.

    Examples
    --------
    >>> valve = FlapperNozzleValve.table_1()
    >>> round(valve.ideal_spool_gain * 0.030 * 1e3, 4)  # K_t·i/(K_f·L_fb) at 30 mA, mm
    0.8408
    """

    torque_gain: float = 0.5045
    armature_damping: float = 0.002
    inertia: float = 5e-7
    armature_stiffness: float = ARMATURE_STIFFNESS_CORRECTED
    flapper_length: float = 12e-3
    feedback_length: float = 20e-3
    null_gap: float = 30e-6
    nozzle_diameter: float = 5e-4
    inlet_diameter: float = 5e-4
    return_diameter: float = 6e-4
    seat_stiffness: float = 5e6
    seat_damping: float = 5000.0
    spool_diameter: float = 4.9e-3
    end_volume: float = 2e-6
    return_volume: float = 5e-6
    spool_mass: float = 0.02
    port_width: float = 2.5e-3
    clearance: float = 2e-6
    spool_friction: float = 2.0
    feedback_stiffness: float = 900.0
    density: float = 867.0
    bulk_modulus: float = 1.2e9
    supply_pressure: float = 200e5
    tank_pressure: float = 0.0
    discharge_coefficient: float = 0.61
    pressure_width: float = 1e3
    gap_width: float = 1e-8
    spool_width: float = 5e-7

    state_names = ("theta", "omega", "p1", "p2", "pr", "xs", "vs")
    input_names = ("current", "pa", "pb")
    output_names = ("spool_position", "flow_a", "flow_b", "flapper")

    def __post_init__(self) -> None:
        owner = type(self).__name__
        units = {"torque_gain": "N*m/A", "armature_damping": "N*m*s/rad", "inertia": "kg*m^2",
                 "flapper_length": "m", "feedback_length": "m", "null_gap": "m", "nozzle_diameter": "m",
                 "inlet_diameter": "m", "return_diameter": "m", "seat_stiffness": "N/m",
                 "spool_diameter": "m", "end_volume": "m^3", "return_volume": "m^3", "spool_mass": "kg",
                 "port_width": "m", "clearance": "m", "feedback_stiffness": "N/m", "density": "kg/m^3",
                 "bulk_modulus": "Pa", "supply_pressure": "Pa", "discharge_coefficient": "(dimensionless)",
                 "pressure_width": "Pa", "gap_width": "m", "spool_width": "m"}
        for name, unit in units.items():
            require_positive(owner, name, getattr(self, name), unit)
        for name, unit in {"armature_stiffness": "N*m/rad", "seat_damping": "N*s/m",
                           "spool_friction": "N*s/m", "tank_pressure": "Pa"}.items():
            require_non_negative(owner, name, getattr(self, name), unit)

    @classmethod
    def table_1(cls, armature_stiffness: float = ARMATURE_STIFFNESS_CORRECTED) -> FlapperNozzleValve:
        """Table 1 (digest §2) with the chosen reading of K_θ (N·m/rad)."""
        return replace(cls(), armature_stiffness=armature_stiffness)

    # -- closed forms (digest §1.8) ---------------------------------------------------------------
    @property
    def spool_area(self) -> float:
        """A_s = π d_s²/4, m²."""
        return math.pi * self.spool_diameter ** 2 / 4

    def operating_point(self, current: float, load_pressure: float = 0.0) -> OperatingPoint:
        """Steady valve state at ``current`` (A) with matched port pressures P_A,B = (P_s ± P_L)/2 (Pa)."""
        ps = self.supply_pressure
        guess = dict(theta=0.0, omega=0.0, p1=0.95 * ps, p2=0.95 * ps, pr=0.1 * ps,
                     xs=-self.ideal_spool_gain * current, vs=0.0)
        return self.steady_state(dict(current=current, pa=(ps + load_pressure) / 2, pb=(ps - load_pressure) / 2),
                                 guess)

    @property
    def ideal_spool_gain(self) -> float:
        """x_v/i = K_t/(K_f·L_fb) with the flapper centred, m/A (§1.8)."""
        return self.torque_gain / (self.feedback_stiffness * self.feedback_length)

    @property
    def spool_end_stiffness(self) -> float:
        """Hydraulic stiffness of the two spool-end chambers 2βA_s²/V_s0, N/m (§1.8)."""
        return 2 * self.bulk_modulus * self.spool_area ** 2 / self.end_volume

    @property
    def armature_feedback_stiffness(self) -> float:
        """Rotational stiffness of the feedback spring alone K_f·L_fb², N·m/rad (§1.8)."""
        return self.feedback_stiffness * self.feedback_length ** 2

    # -- the model ----------------------------------------------------------------------------------
    @property
    def state_scale(self) -> np.ndarray:
        ps = self.supply_pressure
        return np.array([self.null_gap / self.flapper_length, 1.0, ps, ps, 0.1 * ps, 1e-3, 0.1])

    @property
    def input_scale(self) -> np.ndarray:
        return np.array([0.03, self.supply_pressure, self.supply_pressure])

    def _orifice(self, area, drop):
        """Turbulent orifice flow C_d·A·√(2Δp/ρ) with the signed, smoothed root, m³/s."""
        coefficient = self.discharge_coefficient * (2 / self.density) ** 0.5
        return coefficient * area * smooth.signed_sqrt(drop, self.pressure_width)

    def seat_force(self, flapper, flapper_rate):
        """One-sided seat spring–damper force on the flapper at the nozzle, N (opposes ``x_f``)."""
        w, limit = self.gap_width, self.null_gap
        spring = smooth.ramp(flapper - limit, w) - smooth.ramp(-flapper - limit, w)
        contact = smooth.step(flapper - limit, w) + smooth.step(-flapper - limit, w)
        return self.seat_stiffness * spring + self.seat_damping * flapper_rate * contact

    def port_flows(self, spool_position, pa, pb) -> tuple:
        """Main-stage flows into ports A and B (§1.4), m³/s."""
        c, w = self.clearance, self.spool_width
        positive = self.port_width * (c * c + smooth.ramp(spool_position, w) ** 2) ** 0.5
        negative = self.port_width * (c * c + smooth.ramp(-spool_position, w) ** 2) ** 0.5
        ps, pt = self.supply_pressure, self.tank_pressure
        flow_a = self._orifice(positive, ps - pa) - self._orifice(negative, pa - pt)
        flow_b = self._orifice(negative, ps - pb) - self._orifice(positive, pb - pt)
        return flow_a, flow_b

    def ode(self, x, u):
        theta, omega, p1, p2, pr, xs, vs = x
        current = u[0]
        flapper, flapper_rate = self.flapper_length * theta, self.flapper_length * omega
        nozzle_area = math.pi * self.nozzle_diameter ** 2 / 4
        spring = self.feedback_stiffness * (self.feedback_length * theta - xs)
        torque = (self.torque_gain * current - self.armature_damping * omega - self.armature_stiffness * theta
                  - self.feedback_length * spring + self.flapper_length * nozzle_area * (p1 - p2)
                  - self.flapper_length * self.seat_force(flapper, flapper_rate))
        inlet = math.pi * self.inlet_diameter ** 2 / 4
        curtain = math.pi * self.nozzle_diameter
        q_o1, q_o2 = self._orifice(inlet, self.supply_pressure - p1), self._orifice(inlet, self.supply_pressure - p2)
        q_n1 = self._orifice(curtain * smooth.ramp(self.null_gap + flapper, self.gap_width), p1 - pr)
        q_n2 = self._orifice(curtain * smooth.ramp(self.null_gap - flapper, self.gap_width), p2 - pr)
        q_ret = self._orifice(math.pi * self.return_diameter ** 2 / 4, pr - self.tank_pressure)
        a_s, beta = self.spool_area, self.bulk_modulus
        return [
            omega,
            torque / self.inertia,
            beta / (self.end_volume + a_s * xs) * (q_o1 - q_n1 - a_s * vs),
            beta / (self.end_volume - a_s * xs) * (q_o2 - q_n2 + a_s * vs),
            beta / self.return_volume * (q_n1 + q_n2 - q_ret),
            vs,
            (a_s * (p1 - p2) - self.spool_friction * vs + spring) / self.spool_mass,
        ]

    def output(self, x, u):
        flow_a, flow_b = self.port_flows(-x[5], u[1], u[2])
        return [-x[5], flow_a, flow_b, self.flapper_length * x[0]]
