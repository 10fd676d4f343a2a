"""Time-domain tuning on the nonlinear closed-loop rollout, certified by the variable-step simulator.

Issue 4 ("time-domain objectives through a discretised rollout") and issue 7 ("gains go through the
same tuner (time-domain objective on the nonlinear rollout) and the same certified checks").
:class:`RolloutTuner` tunes the bounded parameters of any continuous controller of the
:class:`~workbench.controllers.protocol.Controller` protocol whose ``function`` accepts symbolic
parameters (:class:`~workbench.controllers.sliding_mode.BacksteppingSlidingMode`, its adaptive variant,
:class:`~workbench.controllers.ServoController`) on the **nonlinear** servo:

* **Rollout.** The plant ODE ``servo.function(x, u)`` in scaled states ``x/servo.state_scale``, joined
  with the controller's states, law and the reference ``r(t)`` as CasADi expressions of ``t``, is
  integrated by classical fourth-order Runge–Kutta with ``substeps`` fixed steps per output sample
  ``h``; one sample is an SX function, the ``N = horizon/h`` samples one CasADi ``mapaccum`` (MX), so
  the expression graph has the size of one sample and IPOPT's gradient is one reverse sweep.
* **Objective.** ``J = ∫e² dt + w_i·∫i² dt + w_o·∫max(|i| − i_lim, 0)² dt`` over the horizon
  (trapezoidal rule on the samples), ``e = x − r`` the position error (m), ``i`` the commanded current
  before saturation (A), ``i_lim`` the rated current by default. The last term is a C¹ penalty on
  commands beyond the limit. ``J`` is divided by its value at the start for IPOPT.
* **Variables.** The tunable parameters, as ``log(value)`` when the lower bound is positive, else
  normalised linearly to [0, 1] between their bounds (the convention of
  :class:`~workbench.tuning.casadi_tuner.CasadiTuner`). IPOPT with a limited-memory Hessian; the NLP is
  built on MX directly because :class:`~workbench.tuning.nlp.NonlinearProgram` is SX-only and an SX
  rollout would inline every sample (millions of nodes for a 1 s horizon).
* **Certificate.** The start and the tuned design are simulated by
  :func:`~workbench.analysis.simulation.simulate` (CVODES, variable step, tolerances 1e-8/1e-10) and
  measured by :func:`~workbench.analysis.tracking.tracking_metrics`; every verdict of the
  :class:`RolloutResult` comes from these simulations, the rollout's own value is reported beside them
  and is never evidence.

The rollout step ``h/substeps`` must resolve the fastest closed-loop mode: it is checked against
``0.5/|λ|max`` of the closed loop linearized at the start (RK4 is stable on the negative real axis up
to ``2.785/|λ|``; the factor 0.5 also keeps the discretisation error of the objective small).

References
----------
J. Nocedal and S. J. Wright, *Numerical Optimization*, 2nd ed., Springer, 2006 (§7.2, L-BFGS).
J. A. E. Andersson et al., "CasADi: a software framework for nonlinear optimization and optimal
control", *Math. Prog. Comp.* 11, 2019 (``mapaccum``, algorithmic differentiation).
E. Hairer, S. P. Nørsett and G. Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., Springer,
1993 (§II.1, classical Runge–Kutta; stability region).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, replace

import casadi as ca
import numpy as np

from workbench.analysis.closed_loop import analyse_loop
from workbench.analysis.references import Constant, Profile
from workbench.analysis.simulation import TimeResponse, controller_signals, rest_point, simulate, start_state
from workbench.analysis.tracking import tracking_metrics
from workbench.controllers.protocol import Controller
from workbench.errors import ConvergenceError, ParameterError
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_current_input, require_non_negative, require_positive
from workbench.serialization import finite_json, restore_json
from workbench.tuning.nlp import IPOPT
from workbench.tuning.scaling import ParameterScaling

OWNER = "RolloutTuner"
STEP_FACTOR = 0.5
"""The rollout step must be at most this over the fastest closed-loop eigenvalue magnitude, s·(1/s)."""
MAX_REFINEMENTS = 2
"""Re-solves with finer rollout steps when the tuned loop is faster than the step allows."""
BOUND_TOLERANCE = 1e-4
"""A scaled parameter this close to a bound counts as at that bound."""


@dataclass(frozen=True)
class TrackingCertificate:
    """Tracking of one design measured on the certified (CVODES) simulation over the tuner's horizon.

    Attributes
    ----------
    ise : float
        ``∫(x − r)² dt``, m²·s (trapezoidal rule on the simulator's grid).
    rms_error, max_error : float
        RMS and largest position error, m.
    peak_current : float
        Largest delivered valve current (after the controller's saturation), A.
    peak_command : float
        Largest commanded current before saturation, A.
    rms_current : float
        A.
    high_frequency_fraction : float
        Share of the current's energy above 50 Hz (the chattering measure of
        :func:`~workbench.analysis.tracking.tracking_metrics`), in [0, 1].
    locally_stable : bool
        The loop of the controller's local linearization (``to_statespace``) with the servo linearized at
        rest at the reference's start is stable (:func:`~workbench.analysis.analyse_loop`). A finite
        horizon can hide a growing or limit-cycling oscillation from the ISE; this check does not.
    """

    ise: float
    rms_error: float
    max_error: float
    peak_current: float
    peak_command: float
    rms_current: float
    high_frequency_fraction: float
    locally_stable: bool

    @classmethod
    def of(cls, response: TimeResponse, controller: Controller, servo: ValveControlledServo) -> TrackingCertificate:
        """Measure ``response`` (simulated with ``controller`` on ``servo``)."""
        metrics = tracking_metrics(response)
        rest = servo.operating_point(position=float(response.reference[0]),
                                     load_force=float(response.output("load_force")[0]))
        error = response.output("position") - response.reference
        signals = np.column_stack([response.reference] + [response.output(name) for name in controller.signals[1:]])
        commands = controller.function.map(response.time.size)(
            response.controller_states.T, signals.T, controller.parameter_vector)[2]
        return cls(ise=float(np.trapezoid(error**2, response.time)), rms_error=metrics.rms_error,
                   max_error=metrics.max_error, peak_current=float(np.max(np.abs(response.output("current")))),
                   peak_command=float(np.max(np.abs(np.asarray(commands)))), rms_current=metrics.rms_current,
                   high_frequency_fraction=metrics.high_frequency_fraction,
                   locally_stable=bool(analyse_loop(servo, controller, rest).stable))


@dataclass(frozen=True)
class RolloutResult:
    """The outcome of :meth:`RolloutTuner.tune`: the design, the solver's account and the certificates.

    Attributes
    ----------
    success : bool
        IPOPT converged, the final rollout step resolves the tuned loop, and every row of
        :meth:`requested_vs_achieved` passed on the certified simulation.
    message : str
    values, initial_values : dict
        Tuned and starting parameter values by qualified name (SI).
    iterations : int
        IPOPT iterations.
    wall_time_s : float
        Tuning and certification, s.
    rollout_objective, initial_rollout_objective : float
        The rollout's objective ``J`` (module docstring) at the solution and at the start, m²·s.
    rollout_ise : float
        The ISE term of the rollout at the solution, m²·s (summed over the plants), to compare with
        ``certified.ise`` (and the ``scenario_certified`` ISEs).
    certified, initial_certified : TrackingCertificate
        The tuned and the starting design on the CVODES simulation.
    current_limit : float
        Commanded-current limit of the penalty and of the certified check, A.
    target_rms_error : float or None
        Requested certified RMS error, m; ``None`` asks only for no worse than the start.
    at_bounds : tuple of str
        Tuned parameters at a bound.
    substeps : int
        RK4 steps per sample of the final rollout (more than requested when the tuned loop is faster
        than the requested step resolves).
    scenario_certified : tuple of TrackingCertificate
        The tuned design on each extra plant of ``tune(..., plants=...)`` (the robustness check);
        every requested-vs-achieved row must hold on them too.
    """

    success: bool
    message: str
    values: dict
    initial_values: dict
    iterations: int
    wall_time_s: float
    rollout_objective: float
    initial_rollout_objective: float
    rollout_ise: float
    certified: TrackingCertificate
    initial_certified: TrackingCertificate
    current_limit: float
    target_rms_error: float | None
    at_bounds: tuple[str, ...]
    substeps: int
    scenario_certified: tuple[TrackingCertificate, ...] = ()

    @property
    def improvement(self) -> float:
        """Certified RMS error of the start over that of the tuned design (> 1: better)."""
        return self.initial_certified.rms_error / self.certified.rms_error

    def requested_vs_achieved(self) -> list[dict]:
        """Rows {quantity, requested, achieved, unit, passed}, achieved values from the certified simulation."""
        requested = self.initial_certified.rms_error if self.target_rms_error is None else self.target_rms_error
        rows = []
        for label, certificate in (("", self.certified), *((f" @ plant {k + 1}", c) for k, c in
                                                           enumerate(self.scenario_certified))):
            rows += [
                {"quantity": "rms_error" + label, "requested": requested, "achieved": certificate.rms_error,
                 "unit": "m", "passed": certificate.rms_error <= requested},
                {"quantity": "peak_command" + label, "requested": self.current_limit,
                 "achieved": certificate.peak_command, "unit": "A",
                 "passed": certificate.peak_command <= self.current_limit},
                {"quantity": "locally_stable" + label, "requested": True, "achieved": certificate.locally_stable,
                 "unit": "", "passed": certificate.locally_stable},
            ]
        return rows

    def to_json(self) -> str:
        """JSON text (non-finite numbers as strings "inf", "-inf", "nan")."""
        return json.dumps(finite_json(asdict(self)), indent=2)

    @classmethod
    def from_json(cls, text: str) -> RolloutResult:
        data = restore_json(json.loads(text))
        for name in ("certified", "initial_certified"):
            data[name] = TrackingCertificate(**data[name])
        data["scenario_certified"] = tuple(TrackingCertificate(**c) for c in data.get("scenario_certified", ()))
        data["at_bounds"] = tuple(data["at_bounds"])
        return cls(**data)


@dataclass(frozen=True)
class _ClosedLoop:
    """The closed loop in scaled plant states and controller states ``w``, as SX functions of (w, t, p)."""

    rate: ca.Function        # (w, t, p) -> dw/dt
    stage: ca.Function       # (w, t, p) -> (e², i², excess²) at one instant
    start: np.ndarray        # w at t = 0


def _closed_loop(servo: ValveControlledServo, controller: Controller, reference: Profile, load_force: Profile,
                 current_limit: float) -> _ClosedLoop:
    """The plant ODE and the controller law joined, with the stage terms and the start of :func:`simulate`."""
    scale = servo.state_scale
    n, m = len(servo.state_names), len(controller.state_names)
    w, t, p = ca.SX.sym("w", n + m), ca.SX.sym("t"), ca.SX.sym("p", len(controller.parameters))
    x, force, command = w[:n] * scale, load_force.value(t), reference.value(t)
    outputs = servo.function(x, ca.vertcat(0.0, force))[1]
    signals = controller_signals(servo, controller, outputs, command)
    controller_rate, current, unsaturated = controller.function(w[n:], signals, p)
    plant_rate = servo.function(x, ca.vertcat(current, force))[0] / scale
    error = outputs[servo.output_names.index("position")] - command
    excess = ca.fmax(ca.fabs(unsaturated) - current_limit, 0.0)
    rate = ca.Function("closed_loop", [w, t, p], [ca.vertcat(plant_rate, controller_rate)])
    stage = ca.Function("stage", [w, t, p], [ca.vertcat(error**2, unsaturated**2, excess**2)])

    # the start of simulate: the steady state just before t = 0, the controller at rest there
    initial = rest_point(servo, reference, load_force)
    return _ClosedLoop(rate, stage, start_state(servo, controller, initial, reference, load_force))


def _stable_step(loop: _ClosedLoop, parameters) -> float:
    """``0.5/|λ|max`` of the closed loop linearized at its start for the parameter values, s."""
    w, t, p = (ca.SX.sym(name, *loop.rate.size_in(k)) for k, name in enumerate(("w", "t", "p")))
    jacobian = ca.Function("jacobian", [w, t, p], [ca.jacobian(loop.rate(w, t, p), w)])
    matrix = np.asarray(jacobian(loop.start, 0.0, ca.vertcat(*parameters)), dtype=float)
    fastest = float(np.max(np.abs(np.linalg.eigvals(matrix)))) if matrix.size else 0.0
    return STEP_FACTOR / fastest if fastest > 0 else math.inf


@dataclass(frozen=True, kw_only=True)
class RolloutTuner:
    """Tune controller parameters on the nonlinear rollout, certify by CVODES (module docstring).

    Attributes
    ----------
    horizon : float
        Length of the tracking run, s (> 0); the reference starts at t = 0.
    sample_time : float
        Output sample of the rollout ``h``, s (> 0, at most half the horizon).
    substeps : int
        RK4 steps per sample (≥ 1); the step ``h/substeps`` must be ≤ 0.5/|λ|max of the closed loop.
    current_weight : float
        ``w_i``, weight of ``∫i² dt``, m²/A² (≥ 0).
    overcurrent_weight : float
        ``w_o``, weight of ``∫max(|i| − i_lim, 0)² dt``, m²/A² (≥ 0).
    current_limit : float or None
        ``i_lim``, A (> 0); default the servo valve's rated current.
    target_rms_error : float or None
        Requested certified RMS error, m (> 0); default: no worse than the start.
    max_iterations : int
        IPOPT iteration limit (≥ 1).
    tolerance : float
        IPOPT's relative convergence tolerance on the normalised objective (> 0).

    Examples
    --------
    >>> import math
    >>> from workbench.analysis.references import Sine
    >>> from workbench.controllers import PID, ServoController
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0), load=MassLoad(mass=900.0),
    ...     fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> start = ServoController(pid=PID(kp=0.1, bounds={"kp": (0.01, 0.8)}), output_limits=(-0.05, 0.05))
    >>> sine = Sine(amplitude=0.05, frequency=2 * math.pi, offset=0.5, phase=-math.pi / 2)
    >>> result = RolloutTuner(horizon=1.0, sample_time=5e-3, substeps=2).tune(servo, start, sine)
    >>> result.success, result.improvement > 2
    (True, True)
    """

    horizon: float
    sample_time: float
    substeps: int = 4
    current_weight: float = 0.0
    overcurrent_weight: float = 1.0
    current_limit: float | None = None
    target_rms_error: float | None = None
    max_iterations: int = 100
    tolerance: float = 1e-8

    def __post_init__(self) -> None:
        require_positive(OWNER, "horizon", self.horizon, "s")
        require_positive(OWNER, "sample_time", self.sample_time, "s")
        if self.sample_time > self.horizon / 2:
            raise ParameterError("sample_time", self.sample_time, f"<= half the horizon ({self.horizon / 2:g} s)",
                                 OWNER)
        for name in ("substeps", "max_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(name, value, "an integer >= 1", OWNER)
        require_non_negative(OWNER, "current_weight", self.current_weight, "m^2/A^2")
        require_non_negative(OWNER, "overcurrent_weight", self.overcurrent_weight, "m^2/A^2")
        for name, unit in (("current_limit", "A"), ("target_rms_error", "m")):
            if getattr(self, name) is not None:
                require_positive(OWNER, name, getattr(self, name), unit)
        require_positive(OWNER, "tolerance", self.tolerance, "")

    @property
    def step(self) -> float:
        """The RK4 step ``sample_time/substeps``, s."""
        return self.sample_time / self.substeps

    @property
    def samples(self) -> int:
        """Output samples of the rollout, ``⌊horizon/sample_time⌋``."""
        return int(math.floor(self.horizon / self.sample_time + 1e-9))

    # -- the driver ------------------------------------------------------------------------------------
    def tune(self, servo: ValveControlledServo, controller: Controller, reference: Profile | None = None, *,
             load_force: Profile = Constant(0.0), plants: tuple[ValveControlledServo, ...] = ()) -> RolloutResult:
        """Tune ``controller``'s bounded parameters on ``servo`` tracking ``reference``, then certify.

        Parameters
        ----------
        servo : ValveControlledServo
            The nonlinear plant (its first input the valve current).
        controller : Controller
            Continuous; its tunable parameters (those with bounds) are the variables, the others stay.
        reference : profile, optional
            Position command, m; default (and required to be) the controller's own ``reference`` when it
            carries one (the backstepping controllers).
        load_force : profile
            External load force, N.
        plants : tuple of ValveControlledServo
            Further plants (model errors, other operating conditions) the design must also serve: the
            objective sums the rollouts on ``servo`` and on each, and each is certified
            (``scenario_certified``).

        Returns
        -------
        RolloutResult

        Raises
        ------
        ParameterError
            No tunable parameter, bounds not ``lower < upper``, a sampled controller, a reference that is
            missing or differs from the one the controller carries, a voltage-driven servo, or a rollout
            step above the stable limit.
        ConvergenceError
            The rollout of the starting design is not finite, or the certified simulation fails.
        """
        clock = time.perf_counter()
        scaling = ParameterScaling.of(controller, OWNER)
        reference = self._reference(controller, reference)
        if controller.sampled:
            raise ParameterError("controller.sample_time", controller.sample_time, "None (a continuous controller)",
                                 OWNER)
        require_current_input(servo, OWNER)
        limit = self.current_limit or servo.valve.rated_current
        loops = [_closed_loop(plant, controller, reference, load_force, limit) for plant in (servo, *plants)]
        stable = min(_stable_step(loop, scaling.start) for loop in loops)
        if self.step > stable:
            raise ParameterError("sample_time/substeps", self.step,
                                 f"<= {stable:.3g} s, {STEP_FACTOR:g}/|λ|max of the closed loop linearized at the "
                                 "start: raise substeps or shorten sample_time", OWNER)
        z0 = scaling.z(scaling.start)
        lower, upper = scaling.z_bounds
        substeps, z_best, iterations = self.substeps, z0, 0
        for refinement in range(MAX_REFINEMENTS + 1):
            evaluate = self._objective(loops, scaling, substeps)
            initial_objective = float(evaluate(z0)[0])
            if not math.isfinite(initial_objective):
                raise ConvergenceError(f"{OWNER}: the rollout of the starting design is not finite "
                                       f"(step {self.sample_time / substeps:g} s); check the starting gains")
            z_best, stats = self._solve(evaluate, initial_objective, z_best, lower, upper)
            iterations += int(stats.get("iter_count", 0))
            stable = min(_stable_step(loop, scaling.values(z_best)) for loop in loops)
            needed = math.ceil(self.sample_time / stable)
            if needed <= substeps or refinement == MAX_REFINEMENTS:
                break
            substeps = needed  # the tuned loop is faster than the start's: re-solve from it, finer
        final_objective, rollout_ise = (float(v) for v in evaluate(z_best))
        values = dict(zip(scaling.names, (float(v) for v in scaling.values(z_best))))
        tuned = controller.with_values({scaling.names[k]: values[scaling.names[k]] for k in scaling.tunable})
        start = dict(zip(scaling.names, scaling.start.tolist()))
        initial_certificate = self._certify(servo, controller.with_values(start), reference, load_force)
        certificate = self._certify(servo, tuned, reference, load_force)
        scenario_certificates = tuple(self._certify(plant, tuned, reference, load_force) for plant in plants)
        margin = np.minimum(z_best - lower, upper - z_best)
        at_bounds = tuple(scaling.names[k] for j, k in enumerate(scaling.tunable)
                          if margin[j] <= BOUND_TOLERANCE * max(1.0, abs(z_best[j])))
        result = RolloutResult(
            success=False, message="", values=values, initial_values=start,
            iterations=iterations, wall_time_s=0.0, rollout_objective=final_objective,
            initial_rollout_objective=initial_objective, rollout_ise=rollout_ise, certified=certificate,
            initial_certified=initial_certificate, current_limit=float(limit), target_rms_error=self.target_rms_error,
            at_bounds=at_bounds, substeps=substeps, scenario_certified=scenario_certificates)
        converged = bool(stats.get("success", False))
        failed = [row["quantity"] for row in result.requested_vs_achieved() if not row["passed"]]
        message = (f"IPOPT: {stats.get('return_status', 'unknown')}; certified RMS error "
                   f"{certificate.rms_error:.3g} m (start {initial_certificate.rms_error:.3g} m), "
                   f"peak command {certificate.peak_command:.3g} A (limit {limit:.3g} A)")
        if failed:
            message += "; not met on the certified simulation: " + ", ".join(failed)
        if not certificate.locally_stable:
            message += (" (the local linearization is unstable: the horizon hides a growing or limit-cycling "
                        "oscillation; tighten the bounds or lengthen the horizon)")
        if needed > substeps:
            message += (f"; the tuned loop needs {needed} substeps for a stable rollout step "
                        f"(used {substeps}, {MAX_REFINEMENTS} refinements)")
        if at_bounds:
            message += "; at a bound: " + ", ".join(at_bounds)
        return replace(result, success=converged and not failed and needed <= substeps, message=message,
                       wall_time_s=time.perf_counter() - clock)

    # -- pieces -----------------------------------------------------------------------------------------
    @staticmethod
    def _reference(controller: Controller, reference: Profile | None) -> Profile:
        carried = getattr(controller, "reference", None)
        if reference is None and carried is None:
            raise ParameterError("reference", None, "a profile (the controller carries none)", OWNER)
        if carried is not None and reference is not None and reference != carried:
            raise ParameterError("reference", reference, "None or the controller's own reference "
                                 f"{carried!r} (its feed-forward is built on it)", OWNER)
        return carried if reference is None else reference

    def _objective(self, loops: list, scaling: ParameterScaling, substeps: int) -> ca.Function:
        """``z -> (J, ∫e² dt)`` of the rollouts (summed over the plants) with ``substeps`` RK4 steps per sample."""
        z = ca.MX.sym("z", len(scaling.tunable))
        parameters = ca.vertcat(*scaling.values(z))
        per_plant = [self._rollout(loop, parameters, substeps) for loop in loops]
        terms = [sum(terms[k] for terms in per_plant) for k in range(3)]
        objective = terms[0] + self.current_weight * terms[1] + self.overcurrent_weight * terms[2]
        return ca.Function("objective", [z], [objective, terms[0]])

    def _solve(self, evaluate: ca.Function, scale: float, z0, lower, upper):
        """IPOPT (L-BFGS) on ``J/scale`` from ``z0``: the solution and IPOPT's statistics."""
        z = ca.MX.sym("z", z0.size)
        solver = ca.nlpsol("rollout_tuner", "ipopt", {"x": z, "f": evaluate(z)[0] / max(scale, 1e-300)},
                           {"print_time": False, "show_eval_warnings": False, "ipopt": {
                               **IPOPT, "hessian_approximation": "limited-memory", "max_iter": self.max_iterations,
                               "tol": self.tolerance}})
        solution = solver(x0=z0, lbx=lower, ubx=upper)
        return np.asarray(solution["x"], dtype=float).ravel(), solver.stats()

    def _rollout(self, loop: _ClosedLoop, parameters: ca.MX, substeps: int) -> list:
        """``[∫e² dt, ∫i² dt, ∫excess² dt]`` of the RK4 rollout (trapezoidal rule on the samples), MX."""
        w, t, p = (ca.SX.sym(name, *loop.rate.size_in(k)) for k, name in enumerate(("w", "t", "p")))
        state, now, dt = w, t, self.sample_time / substeps
        for _ in range(substeps):
            k1 = loop.rate(state, now, p)
            k2 = loop.rate(state + dt / 2 * k1, now + dt / 2, p)
            k3 = loop.rate(state + dt / 2 * k2, now + dt / 2, p)
            k4 = loop.rate(state + dt * k3, now + dt, p)
            state, now = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), now + dt
        sample = ca.Function("sample", [w, t, p], [state, loop.stage(w, t, p)])
        count, h = self.samples, self.sample_time
        times = ca.DM(np.arange(count) * h).T
        final, stages = sample.mapaccum("rollout", count)(loop.start, times, parameters)
        first, last = loop.stage(loop.start, 0.0, parameters), loop.stage(final[:, -1], count * h, parameters)
        integrals = h * (ca.sum2(stages) + (last - first) / 2)
        return [integrals[k] for k in range(3)]

    def _certify(self, servo, controller, reference, load_force) -> TrackingCertificate:
        try:
            response = simulate(servo, controller, reference, self.samples * self.sample_time, load_force=load_force,
                                output_interval=self.sample_time)
        except RuntimeError as error:
            values = {p.name: p.value for p in controller.parameters}
            raise ConvergenceError(f"{OWNER}: the certified simulation of {values} failed: {error}") from error
        return TrackingCertificate.of(response, controller, servo)
