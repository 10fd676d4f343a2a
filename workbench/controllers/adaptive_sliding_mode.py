"""Adaptive backstepping sliding-mode control: online estimates of bulk modulus and leakage.

The design of :mod:`workbench.controllers.sliding_mode` with its two matched model errors estimated
(digest ``manipulator_bsmc.md`` §1.7 step 4, with a physical instead of a fuzzy parametrisation,
[R]). In the force dynamics ``ρ·ẋ₃ = β_m·[Φ − Φ_v + λ·Φ_L]`` the unknowns ``ρ = β_m/β`` (the model's
over the plant's bulk modulus) and ``λ`` (the plant's laminar leakage over the model's) enter
linearly, so with ``s = x₃ − α₂`` and the law of step 3 written with the estimates ρ̂, λ̂::

    ρ·ṡ = −e₂/m − k₃s − η·sw(s/φ) − ρ̃·α̇₂ + λ̃·β_mΦ_L        ρ̃ = ρ − ρ̂,  λ̃ = λ − λ̂

Lyapunov argument. With ``V = ½e₁² + ½e₂² + ½ρs² + ρ̃²/(2γ_ρ) + λ̃²/(2γ_λ)`` (positive definite,
ρ > 0) and the update laws

    ρ̂̇ = Proj_ρ(−γ_ρ·s·α̇₂),    λ̂̇ = Proj_λ(γ_λ·s·β_mΦ_L)

the derivative is ``V̇ = −k₁e₁² − k₂e₂² − k₃s² − ηs·sw(s/φ) + ρ̃(τ_ρ − Proj τ_ρ)/γ_ρ + λ̃(τ_λ − Proj τ_λ)/γ_λ``.
``Proj`` scales an update that pushes an estimate outwards linearly to zero over the last
``projection_width`` of its range, so the estimates never leave ``[min, max]``; where it acts, the
true value lies on the inner side (it must lie inside the range by at least that band), so each
projection term is ≤ 0 and ``V̇ ≤ −k₁e₁² − k₂e₂² − k₃s² ≤ 0``: the errors are bounded, and go to zero
(Barbalat) with bounded estimates; the estimates converge to the true values only under persistent
excitation. The load force (mismatched ``d₂``) has its own estimate ``F̂_L`` with the law and the
``F̃²/(2mγ_F)`` term of the fixed design (:mod:`workbench.controllers.sliding_mode`); unmodelled valve
dynamics are not covered by the argument and leave bounded errors.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from workbench.controllers.protocol import saturate
from workbench.controllers.sliding_mode import BacksteppingLaw, project
from workbench.errors import ParameterError
from workbench.plants.validation import require_in_range


@dataclass(frozen=True)
class AdaptiveEstimates:
    """Estimated plant parameters over a response.

    Attributes
    ----------
    bulk_modulus : ndarray
        β̂ = β_m/ρ̂, Pa.
    leakage_factor : ndarray
        λ̂, the plant's laminar leakage over the model's (dimensionless).
    """

    bulk_modulus: np.ndarray
    leakage_factor: np.ndarray


@dataclass(frozen=True, kw_only=True)
class AdaptiveBacksteppingSlidingMode(BacksteppingLaw):
    """Backstepping sliding-mode control with projection-bounded estimates of βe and leakage (module docstring).

    Attributes
    ----------
    model, reference, k1, k2, k3, switching_gain, boundary_layer, switching, bounds, name
        As for :class:`~workbench.controllers.sliding_mode.BacksteppingSlidingMode`; the model's
        bulk modulus and leakage are the starting estimates.
    bulk_modulus_range : (float, float)
        Projection bounds of the plant's bulk modulus, Pa; must contain the model's.
    leakage_range : (float, float)
        Projection bounds of the leakage factor λ (plant over model laminar leakage); must contain 1.
    bulk_modulus_adaptation : float
        γ_ρ, 1/N² (≥ 0; 0 freezes the estimate).
    leakage_adaptation : float
        γ_λ, 1/N² (≥ 0).
    projection_width : float
        Band, as a fraction of each range, over which the projection fades an outward update (0, 0.5).

    Examples
    --------
    >>> from workbench.analysis.references import Sine
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    ...     fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> controller = AdaptiveBacksteppingSlidingMode(
    ...     model=servo, reference=Sine(0.05, 6.283, offset=0.5), k1=20.0, k2=40.0, k3=200.0,
    ...     switching_gain=1e5, boundary_layer=500.0, bulk_modulus_range=(0.5e9, 2e9),
    ...     bulk_modulus_adaptation=1e-6, leakage_adaptation=1e-5)
    >>> controller.state_names
    ('clock', 'inverse_bulk_modulus_ratio', 'leakage_factor', 'load_force_estimate')
    """

    bulk_modulus_range: tuple[float, float]
    bulk_modulus_adaptation: float
    leakage_adaptation: float
    leakage_range: tuple[float, float] = (0.5, 2.0)
    projection_width: float = 0.02
    name: str = "absmc"

    #: clock (s), the deviations ρ̂ − 1 and λ̂ − 1 (start at 0: the model's values), and F̂_L (N)
    state_names: ClassVar[tuple[str, ...]] = ("clock", "inverse_bulk_modulus_ratio", "leakage_factor",
                                              "load_force_estimate")
    parameter_units: ClassVar[dict[str, str]] = {
        **BacksteppingLaw.parameter_units, "bulk_modulus_adaptation": "1/N^2", "leakage_adaptation": "1/N^2"}
    non_negative: ClassVar[tuple[str, ...]] = ("switching_gain", "load_adaptation", "bulk_modulus_adaptation",
                                               "leakage_adaptation")

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        beta = self.model.fluid.bulk_modulus
        for name, (lower, upper), nominal, unit in (("bulk_modulus_range", self.bulk_modulus_range, beta, "Pa"),
                                                     ("leakage_range", self.leakage_range, 1.0, "")):
            if not (np.isfinite(lower) and np.isfinite(upper)) or not 0 < lower < nominal < upper:
                raise ParameterError(name, (lower, upper), f"(lower, upper) {unit} with 0 < lower < {nominal:g} < upper "
                                     "(the model's value is the starting estimate)", owner)
        require_in_range(owner, "projection_width", self.projection_width, 0.0, 0.5, "(fraction of the range)",
                         open_low=True, open_high=True)

    @property
    def ranges(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Projection bounds of ρ̂ = β_m/β̂ and of λ̂."""
        beta = self.model.fluid.bulk_modulus
        low, high = self.bulk_modulus_range
        return (beta / high, beta / low), tuple(self.leakage_range)

    def law(self, state, signals, values: Mapping[str, object]):
        """One evaluation: ``(d(clock, ρ̂ − 1, λ̂ − 1, F̂_L)/dt, saturated current, unsaturated current)``."""
        rho, lam = 1.0 + state[1], 1.0 + state[2]
        unsaturated, sliding, alpha2_rate, leakage, e2 = self._evaluate(state[0], signals, values,
                                                                        ca.vertcat(rho, lam, state[3]))
        rates = []
        for estimate, update, (lower, upper) in zip(
                (rho, lam), (-values["bulk_modulus_adaptation"] * sliding * alpha2_rate,
                             values["leakage_adaptation"] * sliding * leakage), self.ranges):
            rates.append(project(update, estimate, lower, upper, self.projection_width * (upper - lower)))
        rates.append(self._load_estimate_rate(state[3], e2, values))
        return ca.vertcat(1.0 + 0.0 * state[0], *rates), saturate(unsaturated, self.output_limits), unsaturated

    def estimates(self, controller_states: np.ndarray) -> AdaptiveEstimates:
        """β̂ and λ̂ from the controller states of a response (``TimeResponse.controller_states``)."""
        states = np.atleast_2d(controller_states)
        return AdaptiveEstimates(bulk_modulus=self.model.fluid.bulk_modulus / (1.0 + states[:, 1]),
                                 leakage_factor=1.0 + states[:, 2])
