"""Backstepping sliding-mode control (BSMC) of a valve-controlled actuator.

Design chain of digest ``manipulator_bsmc.md`` §1.6–1.7 (standard backstepping, reconstructed there
[R]) on the nonlinear per-chamber model of :class:`~workbench.plants.servo.ValveControlledServo`,
valve taken static (Remark 3-1). States ``x₁`` position (m), ``x₂`` velocity (m/s) and the hydraulic
force ``x₃ = A₁p_A − A₂p_B`` (N); the load force is the mismatched disturbance ``d₂``::

    ẋ₁ = x₂
    ẋ₂ = (x₃ − F_f(x₂) − F_L)/m                       (§1.6, a = 1/m)
    ρ·ẋ₃ = β_m·[Φ(x, x̂_v) − Φ_v(x) + λ·Φ_L(x)]       (3.9)–(3.12), x₃ rate per unit bulk modulus

with ``ρ = β_m/β`` (1 when the model's bulk modulus β_m is right), ``Φ = A₁q_A/V₁ + A₂q_B/V₂`` the
metering flows (turbulent, √Δp, the direction switch s(x̂_v) of (3.11)–(3.12)), ``Φ_v =
(A₁²/V₁ + A₂²/V₂)·ẋ`` the displacement flows and ``Φ_L`` the model's laminar leakage (valve centre
leakage and actuator leakage, Assumption 3-1) scaled by ``λ`` (1 when the model's leakage is right).
``Φ`` is ``x̂_v·G₊(x)`` for ``x̂_v ≥ 0`` and ``x̂_v·G₋(x)`` below, with ``G± > 0`` while
``0 < p_A, p_B < p_s`` (§1.6: g₃ > 0, branch chosen by the sign of the required flow).

Steps (digest §1.7 steps 1–3; the chapter prints no control law, digest §0):

1. ``e₁ = x₁ − x_d``, ``α₁ = ẋ_d − k₁e₁``;
2. ``e₂ = x₂ − α₁``, ``α₂ = m·(α̇₁ − k₂e₂ − e₁) + F_f(x₂) + F̂_L`` (d̂₂ = F̂_L, the load-force estimate);
3. ``s = x₃ − α₂`` and the valve opening from
   ``β_m·Φ(x, x̂_v) = β_m·(Φ_v − λ̂·Φ_L) + ρ̂·α̇₂ − e₂/m − k₃s − η·sw(s/φ)``, i.e. §1.7's
   ``u = (1/g₃)[−f₃ + α̇₂ − a·e₂ − k₃s − η·sat(s/φ)]`` with ``g₃ = β_m·G±``,

with ``ρ̂ = λ̂ = 1`` here (the adaptive variant,
:class:`~workbench.controllers.adaptive_sliding_mode.AdaptiveBacksteppingSlidingMode`, estimates
them). ``V₃ = ½e₁² + ½e₂² + ½ρs²`` gives ``V̇₃ = −k₁e₁² − k₂e₂² − k₃s² − ηs·sw(s/φ) + s·d₃`` with the
matched error ``d₃ = −(ρ − 1)α̇₂ + (λ − 1)β_mΦ_L``: outside the boundary layer the switching term
dominates when ``η ≥ sup|d₃|``, inside it the errors are uniformly ultimately bounded (width ∝ φ).
``sw`` is ``tanh`` or the saturation, so the law is smooth (Lipschitz) and does not chatter.

The load force is the mismatched disturbance of step 2. With ``F̃ = F_L − F̂_L`` the error dynamics are
``ė₂ = (s − F̃)/m − k₂e₂ − e₁``; adding ``F̃²/(2mγ_F)`` to ``V₃`` and choosing the estimate's law
``dF̂_L/dt = −γ_F·e₂`` (``load_adaptation`` γ_F in N/m, projected onto ±A₁·p_s) cancels the ``F̃`` terms
of ``V̇`` for a constant load, so a load step is rejected without a steady position error (integral
action in Lyapunov form); ``γ_F = 0`` leaves ``F̂_L = 0``. ``α̇₂`` includes ``∂α₂/∂F̂_L·dF̂_L/dt``, and
the model's ``ẋ₂`` uses ``F̂_L``; what remains of ``F̃`` enters ``d₃`` through ``∂α₂/∂x₂``.

The virtual-control derivatives α̇₁ and α̇₂ are CasADi forward derivatives (``jtimes``) of α₁, α₂
built as expressions of the measured state and the reference jet ``(x_d, ẋ_d, ẍ_d, x⃛_d)``, along the
model's vector field, not derived by hand. The reference must be C³: the controller carries it and
takes its derivatives by automatic differentiation at its own clock state (ṫ = 1, started at 0 by the
simulator); simulate with :func:`workbench.analysis.tracking.simulate_tracking` so the simulated
command is the same profile. The commanded position ``x_d`` itself is the ``reference`` signal.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import ClassVar

import casadi as ca
import control
import numpy as np

from workbench.controllers.parameters import Parameter, Parameterised
from workbench.controllers.protocol import saturate
from workbench.errors import ParameterError
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_non_negative, require_positive
from workbench.plants.valves import FourWayValve

SWITCHING = ("tanh", "saturation")
"""Boundary-layer switching functions ``sw``: ``tanh(s/φ)`` or ``clip(s/φ, −1, 1)``."""

BSMC_SIGNALS = ("reference", "position", "velocity", "pressure_a", "pressure_b")
"""Signals read, in :data:`workbench.controllers.blocks.SIGNALS` order."""

GAIN_FLOOR = 1e-3
"""``G±`` is kept above this fraction of its null value, so a pressure at a rail cannot divide by zero."""


def reference_derivatives(profile, time, order: int = 3) -> list:
    """The profile and its first ``order`` time derivatives at ``time``, by automatic differentiation.

    Parameters
    ----------
    profile : profile
        Any profile of :mod:`workbench.analysis.references` or :mod:`workbench.analysis.tracking`
        (an object whose ``value(t)`` accepts a CasADi symbol); it must be ``order`` times
        differentiable for the result to mean anything (piecewise profiles give the derivatives
        of the active piece).
    time : float or casadi.SX or casadi.MX
        s.
    order : int
        Highest derivative (≥ 0).

    Returns
    -------
    list
        ``[r, ṙ, r̈, ...]`` (m, m/s, m/s², ...), floats for a float ``time``, else CasADi expressions.

    Examples
    --------
    >>> from workbench.analysis.references import Sine
    >>> [round(v, 6) for v in reference_derivatives(Sine(amplitude=1.0, frequency=2.0), 0.0)]
    [0.0, 2.0, -0.0, -8.0]
    """
    require_non_negative("reference_derivatives", "order", order, "")
    t = ca.SX.sym("t")
    values = [profile.value(t) + 0.0 * t]
    for _ in range(int(order)):
        values.append(ca.jacobian(values[-1], t))
    result = ca.Function("reference_jet", [t], values)(time)
    result = result if isinstance(result, (list, tuple)) else [result]
    if isinstance(time, (ca.SX, ca.MX)):
        return list(result)
    return [float(v) for v in result]


def force_rate_terms(model: ValveControlledServo, position, velocity, pressure_a, pressure_b) -> dict:
    """The terms of the hydraulic-force rate per unit bulk modulus, eqs. (3.9)–(3.12) (module docstring).

    Parameters
    ----------
    model : ValveControlledServo
    position, velocity, pressure_a, pressure_b : float or casadi.SX
        m, m/s, Pa, Pa.

    Returns
    -------
    dict
        ``opening``, ``closing``: ``G₊``, ``G₋`` with ``Φ = x̂_v·G±`` for a normalised spool opening
        ``x̂_v`` ≥ 0 (< 0); ``displacement``: ``Φ_v``; ``leakage``: ``Φ_L``; all N/(s·Pa), floats or
        CasADi expressions. ``β·(Φ − Φ_v + Φ_L)`` is ``A₁ṗ_A − A₂ṗ_B`` of the model's ODE.
    """
    area_a, area_b = model.actuator.displacements
    volume_a, volume_b = model.actuator.chamber_volumes(position)
    supply = model.supply_pressure
    turbulent = replace(model.valve, centre_leakage=0.0)
    into_a, out_of_b = (turbulent.port_flows(spool, pressure_a, pressure_b, supply) for spool in (1.0, -1.0))
    laminar_a, laminar_b = model.valve.port_flows(0.0, pressure_a, pressure_b, supply)
    leak_a, leak_b = model.actuator.leakage_flows(pressure_a, pressure_b)
    weigh = lambda a, b: area_a / volume_a * a + area_b / volume_b * b  # noqa: E731
    return {
        "opening": weigh(*into_a), "closing": -weigh(*out_of_b),
        "displacement": weigh(area_a, area_b) * velocity,
        "leakage": weigh(laminar_a - leak_a, laminar_b - leak_b),
    }


def check_model(model: ValveControlledServo, owner: str) -> None:
    """Raise :class:`ParameterError` unless ``model`` is a current-driven, critical-centre four-way servo."""
    if not isinstance(model, ValveControlledServo):
        raise ParameterError("model", type(model).__name__, "a ValveControlledServo", owner)
    if not isinstance(model.valve, FourWayValve) or model.valve.underlap_ratio != 0.0:
        raise ParameterError("model.valve", model.valve, "a critical-centre FourWayValve (underlap_ratio = 0)", owner)
    if model.amplifier_gain is not None:
        raise ParameterError("model.amplifier_gain", model.amplifier_gain, "None (the law commands the current)",
                             owner)


def project(rate, estimate, lower: float, upper: float, width: float):
    """``rate`` faded linearly to 0 over the last ``width`` before the bound it pushes towards."""
    room_up = ca.fmin(ca.fmax((upper - estimate) / width, 0.0), 1.0)
    room_down = ca.fmin(ca.fmax((estimate - lower) / width, 0.0), 1.0)
    return ca.if_else(rate > 0, rate * room_up, rate * room_down)


@dataclass(frozen=True, kw_only=True)
class BacksteppingLaw(Parameterised):
    """Common structure of the backstepping controllers: gains, reference, model, the law's core."""

    model: ValveControlledServo
    reference: object
    k1: float
    k2: float
    k3: float
    switching_gain: float
    boundary_layer: float
    switching: str = "tanh"
    load_adaptation: float = 0.0
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    name: str = "bsmc"

    signals: ClassVar[tuple[str, ...]] = BSMC_SIGNALS
    sample_time: ClassVar[None] = None
    parameter_units: ClassVar[dict[str, str]] = {
        "k1": "1/s", "k2": "1/s", "k3": "1/s", "switching_gain": "N/s", "boundary_layer": "N",
        "load_adaptation": "N/m"}
    #: parameters that may be zero (the others must be > 0)
    non_negative: ClassVar[tuple[str, ...]] = ("switching_gain", "load_adaptation")

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_model(self.model, owner)
        if not callable(getattr(self.reference, "value", None)):
            raise ParameterError("reference", self.reference, "a profile with value(t) (C³, e.g. Sine)", owner)
        if self.switching not in SWITCHING:
            raise ParameterError("switching", self.switching, f"one of {SWITCHING}", owner)
        for name, unit in self.parameter_units.items():
            check = require_non_negative if name in self.non_negative else require_positive
            check(owner, name, getattr(self, name), unit)
        self._check_bounds()
        for name, (lower, _) in self.bounds.items():
            if not lower > 0:  # the gains are tuned in log space
                raise ParameterError(f"bounds[{name!r}]", self.bounds[name], "a (lower, upper) pair with 0 < lower",
                                     owner)

    # -- the Controller protocol ------------------------------------------------------------------
    @property
    def sampled(self) -> bool:
        return False

    @property
    def output_limits(self) -> tuple[float, float]:
        """The model valve's current saturation, A."""
        limit = self.model.valve.saturation_current
        return -limit, limit

    @property
    def parameters(self) -> tuple[Parameter, ...]:
        """All parameters, named ``name.parameter`` (e.g. ``bsmc.k1``)."""
        return tuple(replace(p, name=f"{self.name}.{p.name}") for p in Parameterised.parameters.fget(self))

    @property
    def parameter_vector(self) -> np.ndarray:
        return np.array([p.value for p in self.parameters], dtype=float)

    def values(self) -> dict[str, float]:
        return {p.name: p.value for p in self.parameters}

    def with_values(self, values: Mapping[str, float]):
        """A copy with parameters (qualified names, e.g. ``{"bsmc.k1": 30.0}``) replaced; checked again."""
        known = {p.name for p in self.parameters}
        unknown = set(values) - known
        if unknown:
            raise ParameterError(", ".join(sorted(unknown)), dict(values), f"names among {sorted(known)}",
                                 type(self).__name__)
        return Parameterised.with_values(self, {key.split(".", 1)[1]: float(value) for key, value in values.items()})

    @functools.cached_property
    def function(self) -> ca.Function:
        """Compiled ``(x, signals, p) -> (dx/dt, current, unsaturated)``, ``p`` in :attr:`parameters` order."""
        x = ca.SX.sym("x", len(self.state_names))
        s = ca.SX.sym("s", len(self.signals))
        p = ca.SX.sym("p", len(self.parameters))
        values = {param.name.split(".", 1)[1]: p[k] for k, param in enumerate(self.parameters)}
        return ca.Function(type(self).__name__, [x, s, p], list(self.law(x, s, values)), ["x", "s", "p"],
                           ["next", "current", "unsaturated"])

    def initial_state(self, signals: np.ndarray) -> np.ndarray:
        """The clock at zero (and any adaptive estimates at the model's values)."""
        return np.zeros(len(self.state_names))

    def to_statespace(self) -> control.StateSpace:
        """The law linearized at rest at the reference's start (model steady state, clock and estimates frozen).

        A static gain from the signal deviations to the current, A per signal unit; saturation ignored.
        """
        point = self.model.operating_point(position=float(self.reference.value(0.0)))
        outputs = self.model.outputs(point.state, point.input)
        signals = np.array([float(self.reference.value(0.0))] +
                           [outputs[self.model.output_names.index(name)] for name in self.signals[1:]])
        s = ca.SX.sym("s", len(self.signals))
        command = self.function(np.zeros(len(self.state_names)), s, self.parameter_vector)[2]
        gain = np.asarray(ca.Function("gain", [s], [ca.jacobian(command, s)])(signals), dtype=float)
        return control.ss([], [], [], gain.reshape(1, -1), dt=0, inputs=list(self.signals), outputs=["current"])

    # -- the design chain -------------------------------------------------------------------------------
    @functools.cached_property
    def _core(self) -> ca.Function:
        """``(state, jet, gains, estimates) -> (unsaturated current, s, α̇₂, β_m·Φ_L, e₂)`` (module docstring).

        state ``(x₁, x₂, p_A, p_B)``, jet ``(x_d, ẋ_d, ẍ_d, x⃛_d)``, gains ``(k₁, k₂, k₃, η, φ, γ_F)``,
        estimates ``(ρ̂, λ̂, F̂_L)``.
        """
        model, mass = self.model, self.model.load.mass
        state, jet = ca.SX.sym("state", 4), ca.SX.sym("jet", 4)
        gains, estimates = ca.SX.sym("gains", 6), ca.SX.sym("estimates", 3)
        x1, x2, pressure_a, pressure_b = (state[k] for k in range(4))
        k1, k2, k3, eta, phi, load_gain = (gains[k] for k in range(6))
        rho, lam, load = estimates[0], estimates[1], estimates[2]
        area_a, area_b = model.actuator.displacements
        beta = model.fluid.bulk_modulus

        e1 = x1 - jet[0]
        alpha1 = jet[1] - k1 * e1                                                   # step 1
        alpha1_rate = ca.jtimes(alpha1, ca.vertcat(x1, jet[:3]), ca.vertcat(x2, jet[1:]))
        e2 = x2 - alpha1
        friction = model.load.friction_force(x2)
        alpha2 = mass * (alpha1_rate - k2 * e2 - e1) + friction + load             # step 2, d̂₂ = F̂_L
        force = area_a * pressure_a - area_b * pressure_b
        acceleration = (force - friction - load) / mass                             # model ẋ₂ with F̂_L
        # along the model, plus ∂α₂/∂F̂_L·dF̂_L/dt with the estimate's law dF̂_L/dt = −γ_F·e₂
        alpha2_rate = (ca.jtimes(alpha2, ca.vertcat(x1, x2, jet[:3]), ca.vertcat(x2, acceleration, jet[1:]))
                       - load_gain * e2)
        sliding = force - alpha2                                                    # step 3
        ratio = sliding / phi
        switch = ca.tanh(ratio) if self.switching == "tanh" else ca.fmin(ca.fmax(ratio, -1.0), 1.0)
        terms = force_rate_terms(model, x1, x2, pressure_a, pressure_b)
        required = (beta * (terms["displacement"] - lam * terms["leakage"]) + rho * alpha2_rate
                    - e2 / mass - k3 * sliding - eta * switch) / beta
        floor = GAIN_FLOOR * self._null_gain
        opening, closing = ca.fmax(terms["opening"], floor), ca.fmax(terms["closing"], floor)
        spool = ca.if_else(required >= 0, required / opening, required / closing)
        current = spool * model.valve.rated_current
        return ca.Function("bsmc_core", [state, jet, gains, estimates],
                           [current, sliding, alpha2_rate, beta * terms["leakage"], e2])

    @functools.cached_property
    def _null_gain(self) -> float:
        """``G₊`` at the reference's start with both chambers at half supply, N/(s·Pa)."""
        half = self.model.supply_pressure / 2
        return float(force_rate_terms(self.model, float(self.reference.value(0.0)), 0.0, half, half)["opening"])

    def _evaluate(self, clock, signals, values, estimates):
        """The core at ``clock`` (s) for the measured ``signals`` and parameter ``values``."""
        signal = {name: signals[k] for k, name in enumerate(self.signals)}
        jet = ca.vertcat(signal["reference"], *reference_derivatives(self.reference, clock)[1:])
        state = ca.vertcat(signal["position"], signal["velocity"], signal["pressure_a"], signal["pressure_b"])
        gains = ca.vertcat(*[values[name] for name in ("k1", "k2", "k3", "switching_gain", "boundary_layer",
                                                       "load_adaptation")])
        return self._core(state, jet, gains, estimates)

    def _load_estimate_rate(self, estimate, e2, values):
        """dF̂_L/dt = −γ_F·e₂, projected onto ±(A₁·p_s), the largest force the cylinder can hold (N/s)."""
        limit = self.model.actuator.displacements[0] * self.model.supply_pressure
        return project(-values["load_adaptation"] * e2, estimate, -limit, limit, 0.02 * limit)


@dataclass(frozen=True, kw_only=True)
class BacksteppingSlidingMode(BacksteppingLaw):
    """Backstepping sliding-mode position controller with a boundary layer (digest §1.7, module docstring).

    Attributes
    ----------
    model : ValveControlledServo
        The controller's model of the plant (nominal parameters): a critical-centre four-way valve,
        driven by current; its valve dynamics are ignored (Remark 3-1).
    reference : profile
        Position reference, C³ (e.g. :class:`~workbench.analysis.references.Sine`,
        :class:`~workbench.analysis.tracking.SmoothedTrapezoidalProfile`), m.
    k1, k2, k3 : float
        Position, velocity and force error gains of steps 1–3, 1/s (> 0).
    switching_gain : float
        η, N/s (≥ 0; 0 is plain backstepping); must exceed the matched model error to reach the layer.
    boundary_layer : float
        φ, width of the switching layer in hydraulic force, N (> 0).
    switching : {"tanh", "saturation"}
    load_adaptation : float
        γ_F of the load-force estimate ``dF̂_L/dt = −γ_F·e₂``, N/m (≥ 0; 0: no estimate). On the
        Appendix-1 servo 1e6–1e7 rejects a load step with no steady error; 3e7 is unstable.
    bounds : mapping
        Tuning bounds of the parameters above, each ``0 < lower < upper``.
    name : str
        Prefix of the parameter names.

    Examples
    --------
    >>> from workbench.analysis.references import Sine
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    ...     fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> controller = BacksteppingSlidingMode(model=servo, reference=Sine(0.05, 6.283, offset=0.5),
    ...                                      k1=20.0, k2=40.0, k3=200.0, switching_gain=1e5, boundary_layer=500.0)
    >>> [p.name for p in controller.parameters][:2]
    ['bsmc.k1', 'bsmc.k2']
    """

    state_names: ClassVar[tuple[str, ...]] = ("clock", "load_force_estimate")

    def law(self, state, signals, values: Mapping[str, object]):
        """One evaluation: ``(d(clock, F̂_L)/dt, saturated current, unsaturated current)``.

        ``values`` maps the unqualified parameter names to floats or symbols.
        """
        unsaturated, *_, e2 = self._evaluate(state[0], signals, values, ca.vertcat(1.0, 1.0, state[1]))
        rates = ca.vertcat(1.0 + 0.0 * state[0], self._load_estimate_rate(state[1], e2, values))
        return rates, saturate(unsaturated, self.output_limits), unsaturated
