"""Sizing of a valve-controlled symmetric-cylinder position servo: Rydberg's Appendix 1 procedure.

From the requirements (load, mass, speed, supply, stroke, bandwidth, amplitude margin) the
procedure derives the piston area, the valve rating and null gains, the valve leakage needed
for the bandwidth at the margin, the amplifier gain, and the resulting stiffness and error
budget. Every step is returned with its symbol, formula and source so a report can show the
derivation. The procedure uses the book's worst case: mid-stroke volumes (ωh,min), null
coefficients (Kqi0, Kce = Kc0) and a static valve (ωv ≫ ωh).

Where the book rounds, this module computes: the leakage for exactly ``Am`` dB uses the factor
``2·10^(−Am/20)`` (1.0024 at 6 dB, so Kc0 = 1.197e-11 against the book's 1.2e-11, which
takes ``Kv = δh·ωh``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from workbench.plants import Fluid, FourWayValve, MassLoad, SymmetricCylinder, ValveControlledServo
from workbench.plants.servo import MAXIMUM_SUPPLY_PRESSURE
from workbench.plants.validation import require_in_range, require_non_negative, require_positive


@dataclass(frozen=True, kw_only=True)
class PositionServoRequirements:
    """What the engineer asks of a position servo (Appendix 1 givens), SI units.

    Attributes
    ----------
    max_load_force : float
        F_L,max, N.
    moving_mass : float
        Mt, kg.
    max_velocity : float
        v_max, m/s.
    supply_pressure : float
        ps, Pa.
    bulk_modulus : float
        βe, Pa.
    stroke : float
        Cylinder stroke, m (Vt = Ap·stroke).
    bandwidth : float
        Required closed-loop bandwidth ωb, rad/s (ωb = Kv, §4.2.1).
    rated_current : float
        Valve rated current iN, A.
    transducer_gain : float
        Kf, V/m.
    amplitude_margin_db : float
        Required Am, dB.
    rated_valve_drop : float
        Catalogue valve drop ΔpN, Pa.
    load_pressure_ratio : float
        pL,max/ps; 2/3 maximises valve efficiency (eq. 1-5).
    viscous_damping : float
        Bp, N·s/m (the book's worst case is 0).
    centre_leakage : float or None
        Kc0 of a chosen valve, m⁵/(N·s); ``None`` sizes the Kc0 the bandwidth needs.
    stiffness_load_force : float or None
        Load-force step ΔF_L for the accuracy requirement, N.
    allowed_position_error : float or None
        Allowed total position error at that step, m.
    threshold_error : float or None
        Share of the allowed error given to the valve threshold, m.
    """

    max_load_force: float
    moving_mass: float
    max_velocity: float
    supply_pressure: float
    bulk_modulus: float
    stroke: float
    bandwidth: float
    rated_current: float
    transducer_gain: float
    amplitude_margin_db: float = 6.0
    rated_valve_drop: float = 70e5
    load_pressure_ratio: float = 2.0 / 3.0
    viscous_damping: float = 0.0
    centre_leakage: float | None = None
    stiffness_load_force: float | None = None
    allowed_position_error: float | None = None
    threshold_error: float | None = None

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for name, unit in (("max_load_force", "N"), ("moving_mass", "kg"), ("max_velocity", "m/s"),
                           ("supply_pressure", "Pa"), ("bulk_modulus", "Pa"), ("stroke", "m"),
                           ("bandwidth", "rad/s"), ("rated_current", "A"), ("transducer_gain", "V/m"),
                           ("rated_valve_drop", "Pa")):
            require_positive(owner, name, getattr(self, name), unit)
        require_non_negative(owner, "amplitude_margin_db", self.amplitude_margin_db, "dB")
        require_in_range(owner, "load_pressure_ratio", self.load_pressure_ratio, 0.0, 1.0, "(pL,max/ps)",
                         open_low=True, open_high=True)
        require_in_range(owner, "rated_valve_drop", self.rated_valve_drop, 0.0, self.supply_pressure, "Pa",
                         open_low=True)
        require_in_range(owner, "supply_pressure", self.supply_pressure, 0.0, MAXIMUM_SUPPLY_PRESSURE, "Pa",
                         open_low=True)
        require_non_negative(owner, "viscous_damping", self.viscous_damping, "N*s/m")
        for name, unit in (("centre_leakage", "m^5/(N*s)"), ("stiffness_load_force", "N"),
                           ("allowed_position_error", "m"), ("threshold_error", "m")):
            if getattr(self, name) is not None:
                require_positive(owner, name, getattr(self, name), unit)


@dataclass(frozen=True)
class SizingStep:
    """One step of a sizing derivation: ``symbol = value unit`` by ``formula`` (``reference``)."""

    symbol: str
    name: str
    value: float
    unit: str
    formula: str
    reference: str
    note: str = ""


@dataclass(frozen=True)
class PositionServoSizing:
    """The sized servo: the derivation steps and the plant they define."""

    requirements: PositionServoRequirements
    steps: tuple[SizingStep, ...]

    def __getitem__(self, symbol: str) -> float:
        """Value of the step called ``symbol``."""
        for step in self.steps:
            if step.symbol == symbol:
                return step.value
        raise KeyError(f"no sizing step {symbol!r}; steps are {[s.symbol for s in self.steps]}")

    def __contains__(self, symbol: str) -> bool:
        return any(step.symbol == symbol for step in self.steps)

    @property
    def amplifier_gain(self) -> float:
        """Ksa, A/V."""
        return self["K_sa"]

    def servo(self) -> ValveControlledServo:
        """The sized plant: rated four-way valve, symmetric cylinder, mass load, fluid (static valve)."""
        r = self.requirements
        return ValveControlledServo(
            valve=FourWayValve(rated_flow=self["q_N"], rated_current=r.rated_current,
                               rated_pressure_drop=r.rated_valve_drop, centre_leakage=self["K_c0"]),
            actuator=SymmetricCylinder(piston_area=self["A_p"], stroke=r.stroke),
            load=MassLoad(mass=r.moving_mass, viscous_damping=r.viscous_damping),
            fluid=Fluid(bulk_modulus=r.bulk_modulus),
            supply_pressure=r.supply_pressure,
            transducer_gain=r.transducer_gain,
        )


def size_position_servo(requirements: PositionServoRequirements) -> PositionServoSizing:
    """Run the Appendix-1 sizing chain (Rydberg, Appendix 1, slides a–c4).

    Examples
    --------
    >>> r = PositionServoRequirements(max_load_force=28e3, moving_mass=900.0, max_velocity=0.75,
    ...     supply_pressure=21e6, bulk_modulus=1e9, stroke=1.0, bandwidth=12.0,
    ...     rated_current=0.05, transducer_gain=10.0)
    >>> round(size_position_servo(r)["A_p"], 6)
    0.002
    """
    r = requirements
    steps: list[SizingStep] = []

    def step(symbol, name, value, unit, formula, reference, note=""):
        steps.append(SizingStep(symbol, name, float(value), unit, formula, reference, note))
        return value

    p_lmax = step("p_L,max", "design load pressure", r.load_pressure_ratio * r.supply_pressure, "Pa",
                  "p_L,max = (p_L,max/p_s)·p_s", "Rydberg eq. (1-5): 2/3·p_s maximises valve efficiency")
    area = step("A_p", "piston area", r.max_load_force / p_lmax, "m^2", "A_p = F_L,max / p_L,max", "App. 1 a)")
    flow = step("q_N", "rated valve flow", area * r.max_velocity, "m^3/s", "q_N = A_p·v_max", "App. 1 a)",
                "at p_L,max = 2/3·p_s the valve drop is the rated 70 bar" if
                math.isclose(r.supply_pressure - p_lmax, r.rated_valve_drop, rel_tol=1e-9) else
                "the valve drop at p_L,max differs from the rated drop")
    k_qin = step("K_qiN", "rated flow gain", flow / r.rated_current, "m^3/(s*A)", "K_qiN = q_N / i_N", "App. 1 a)")
    k_qi0 = step("K_qi0", "null flow gain", k_qin * math.sqrt(r.supply_pressure / r.rated_valve_drop),
                 "m^3/(s*A)", "K_qi0 = K_qiN·√(p_s/Δp_N)", "Rydberg eqs. (3-10), (3-13); App. 1 a)")
    volume = step("V_t", "total contained volume", area * r.stroke, "m^3", "V_t = A_p·stroke",
                  "App. 1 b2) (no line volumes)")
    omega_h = step("omega_h,min", "hydraulic resonance at mid-stroke",
                   math.sqrt(4 * r.bulk_modulus * area**2 / (r.moving_mass * volume)), "rad/s",
                   "ω_h = √(4·β_e·A_p² / (M_t·V_t))", "Rydberg eq. (4-21); App. 1 b3)")
    k_v = step("K_v", "loop gain", r.bandwidth, "1/s", "K_v = ω_b", "Rydberg §4.2.1: ω_b ≈ ω_c = K_v")
    factor = 10 ** (-r.amplitude_margin_db / 20)
    needed = (k_v / factor - r.viscous_damping / r.moving_mass) * volume / (4 * r.bulk_modulus)
    if r.centre_leakage is None:
        if needed <= 0:
            raise ValueError("viscous damping alone already gives the bandwidth at the margin; no leakage needed")
        k_c0 = step("K_c0", "required null flow-pressure coefficient", needed, "m^5/(N*s)",
                    "K_c0 = (K_v·10^(A_m/20) − B_p/M_t)·V_t/(4·β_e)",
                    "Rydberg eq. (4-26b) with 2δ_hω_h = 4β_eK_ce/V_t + B_p/M_t; App. 1 b2)",
                    "exact for A_m; the book takes K_v = δ_hω_h (A_m ≈ 6 dB) and gets 1.2e-11")
    else:
        k_c0 = step("K_c0", "null flow-pressure coefficient of the chosen valve", r.centre_leakage, "m^5/(N*s)",
                    "given", "App. 1 c3)",
                    f"the bandwidth at A_m = {r.amplitude_margin_db:g} dB needs {needed:.3g}")
    step("q_c", "centre leakage flow", k_c0 * r.supply_pressure, "m^3/s", "q_c = K_c0·p_s",
         "Rydberg eqs. (3-14), (3-15) (laminar); App. 1 b2)")
    delta_h = step("delta_h,min", "hydraulic damping", k_c0 / area * math.sqrt(r.bulk_modulus * r.moving_mass / volume)
                   + r.viscous_damping / (4 * area) * math.sqrt(volume / (r.bulk_modulus * r.moving_mass)), "",
                   "δ_h = K_c0/A_p·√(β_e·M_t/V_t) + B_p/(4A_p)·√(V_t/(β_e·M_t))", "Rydberg §4.2; App. 1 b3)")
    k_sa = step("K_sa", "servo amplifier gain", k_v * area / (k_qi0 * r.transducer_gain), "A/V",
                "K_sa = K_v·A_p / (K_qi0·K_f)", "Rydberg eq. (4-24); App. 1 b3)")
    margin = step("A_m", "amplitude margin", -20 * math.log10(k_v / (2 * delta_h * omega_h)), "dB",
                  "A_m = −20·log10(K_v / (2·δ_h·ω_h))", "Rydberg eq. (4-25)")
    if margin < r.amplitude_margin_db - 1e-9:
        steps[-1] = replace(steps[-1], note="below the requirement: the valve leakage gives too little damping; "
                                                 "add pressure or acceleration feedback (ch. 7)")
    step("K_pi0", "null pressure gain", k_qi0 / k_c0, "Pa/A", "K_pi0 = K_qi0 / K_c0",
         "Rydberg eq. (3-6); App. 1 c1) (the book labels it Pa/m; per ampere is meant)")
    stiffness = step("S_c", "static closed-loop stiffness", k_v * area**2 / k_c0, "N/m", "S_c = K_v·A_p² / K_c0",
                     "App. 1 c1), c2)")
    if r.stiffness_load_force is not None and r.allowed_position_error is not None:
        required = step("S_c,req", "required stiffness", r.stiffness_load_force / r.allowed_position_error, "N/m",
                        "S_c,req = ΔF_L / ΔX_p", "App. 1 c2)")
        if stiffness < required:
            steps[-2] = replace(steps[-2], note="below the requirement")
    if r.stiffness_load_force is not None:
        load_error = step("DeltaX_p,FL", "position error from the load step", r.stiffness_load_force / stiffness,
                          "m", "ΔX_p,FL = ΔF_L / S_c", "App. 1 c3)")
        if r.threshold_error is not None:
            threshold = step("Delta_i_TH", "largest acceptable valve threshold",
                             r.transducer_gain * k_sa * r.threshold_error, "A", "Δi_TH = K_f·K_sa·ΔX_p,TH",
                             "Rydberg §7.1.2; App. 1 c4)")
            step("Delta_i_TH/i_N", "threshold as a fraction of rated current", threshold / r.rated_current, "",
                 "Δi_TH / i_N", "App. 1 c4) (0.5 % is typical of an advanced valve)")
            total = step("DeltaX_p,tot", "total position error", load_error + r.threshold_error, "m",
                         "ΔX_p,tot = ΔX_p,FL + ΔX_p,TH", "App. 1 c4)")
            if r.allowed_position_error is not None and total > r.allowed_position_error:
                steps[-1] = replace(steps[-1], note="exceeds the allowed error")
    return PositionServoSizing(requirements=r, steps=tuple(steps))
