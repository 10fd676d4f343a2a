"""Nonlinear model predictive control of a valve-controlled servo with CasADi.

The prediction model is the servo's own nonlinear ODE (:meth:`~workbench.plants.base.Plant.function`:
turbulent orifice flows with √Δp, chamber volumes that change with the stroke, the valve's
current saturation and spool dynamics; Rydberg §4.1), in the servo's scaled states, integrated
over each sample by ``substeps`` classical Runge–Kutta (RK4) steps with the current held.
Multiple shooting (Bock & Plitt 1984, "A multiple shooting algorithm for direct solution of
optimal control problems", IFAC World Congress; Rawlings, Mayne & Diehl, *Model Predictive
Control*, 2nd ed., 2017, §8.5): the states at every sample are decision variables and the
dynamics equality constraints, so the NLP stays sparse and well conditioned::

    min  Σ_{k=1}^{N} w_p·((p[k] − r)/p_scale)² + Σ_{k<N} [ w_i·(u[k] − u_s)² + w_r·(u[k] − u[k−1])² ] + V_f
    s.t. x[0] = measured,  x[k+1] = F_RK4(x[k], u[k], F_L),  u_min ≤ u[k] ≤ u_max,
         lo ≤ pressures[k], position[k] ≤ hi          (k = 1 … N, hard)

with ``u = i/i_N``, ``u_s`` the holding current at the design point, ``F_L`` the (known, constant)
load force of the settings and ``V_f`` the terminal cost of the LQR of the linearized servo at the
design point (as in :mod:`workbench.controllers.mpc`), about the set-point state. The cost and
limits use :class:`~workbench.controllers.mpc.MPCWeights` and
:class:`~workbench.controllers.mpc.MPCLimits`, so a linear and a nonlinear MPC compare on equal terms.

The NLP is built once; each sample updates its parameters (measured state, reference, previous
current) and warm-starts from the previous primal and dual solution shifted by one sample. The
solver is CasADi's ``sqpmethod`` with the ``qrqp`` active-set QP solver (both ship with the casadi
wheel; exact Hessian) or IPOPT. The state constraints are hard: a failed solve raises
:class:`~workbench.errors.MPCSolveError`. No disturbance estimation: unlike the linear
MPC this controller is not offset-free against an unknown load.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from workbench.controllers.mpc import (
    Constraints, DiscreteModel, MPCLimits, MPCWeights, check_count, check_weights,
)
from workbench.errors import MPCSolveError, ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.servo import ValveControlledServo
from workbench.plants.validation import require_current_input, require_in_range, require_positive

OWNER = "NonlinearMPC"

SOLVERS = ("sqpmethod", "ipopt")


@dataclass(frozen=True)
class NMPCSettings:
    """Structure and tuning of a :class:`NonlinearMPC`.

    Attributes
    ----------
    sample_time : float
        Ts, s.
    horizon : int
        N in samples, ≥ 1.
    substeps : int
        RK4 steps per sample, ≥ 1 (the step ``Ts/substeps`` must resolve the spool and pressure dynamics).
    weights : MPCWeights
    limits : MPCLimits
    load_force : float
        Load force assumed over the horizon, N.
    solver : {"sqpmethod", "ipopt"}
    max_iter : int
        Iteration limit of the NLP solver.
    tolerance : float
        Optimality tolerance of the NLP solver (scaled).
    preview : bool
        Use the future reference over the horizon (``step(..., preview=...)``): stage k's position
        cost and the terminal target are about ``r[k]``.
    """

    sample_time: float = 5e-3
    horizon: int = 20
    substeps: int = 4
    weights: MPCWeights = field(default_factory=MPCWeights)
    limits: MPCLimits = field(default_factory=MPCLimits)
    load_force: float = 0.0
    solver: str = "sqpmethod"
    max_iter: int = 50
    tolerance: float = 1e-6
    preview: bool = False


@dataclass(frozen=True)
class NMPCStep:
    """The result of one nonlinear MPC sample.

    Attributes
    ----------
    current : float
        Valve current to hold over the next sample, A.
    status : str
        The NLP solver's return status.
    iterations : int
        SQP or interior-point iterations.
    solve_time : float
        Wall time of the NLP solve, s (Python overhead of the solver call included; the linear MPC's
        ``MPCStep.solve_time`` is OSQP's own solve time).
    """

    current: float
    status: str
    iterations: int
    solve_time: float


def _check_settings(settings: NMPCSettings) -> None:
    require_positive(OWNER, "sample_time", settings.sample_time, "s")
    for name in ("horizon", "substeps", "max_iter"):
        check_count(name, getattr(settings, name), OWNER)
    check_weights(settings.weights, OWNER)
    if settings.solver not in SOLVERS:
        raise ParameterError("solver", settings.solver, f"one of {SOLVERS}", OWNER)
    require_positive(OWNER, "tolerance", settings.tolerance, "(scaled)")


class NonlinearMPC:
    """Nonlinear MPC of a valve-controlled servo: multiple shooting, RK4, SQP (qrqp) or IPOPT.

    Parameters
    ----------
    servo : ValveControlledServo
        Its first input must be the valve current.
    point : OperatingPoint
        Design point: the terminal cost is the LQR cost-to-go of the servo linearized here, and its
        pressures and current are the set-point values (only the position follows the reference).
        It should hold ``settings.load_force``, e.g. ``servo.operating_point(0.5, load_force=...)``.
    settings : NMPCSettings

    Raises
    ------
    ParameterError
        Bad settings or limits (see :class:`~workbench.controllers.mpc.LinearMPC`), an operating
        point outside the limits.

    Examples
    --------
    >>> from workbench.plants import FourWayValve, SymmetricCylinder, MassLoad, Fluid, ValveControlledServo
    >>> servo = ValveControlledServo(
    ...     valve=FourWayValve(rated_flow=0.0015, rated_current=0.05, centre_leakage=1.2e-11),
    ...     actuator=SymmetricCylinder(piston_area=0.002, stroke=1.0),
    ...     load=MassLoad(mass=900.0), fluid=Fluid(bulk_modulus=1e9), supply_pressure=21e6)
    >>> point = servo.operating_point(position=0.5)
    >>> nmpc = NonlinearMPC(servo, point, NMPCSettings(horizon=10))
    >>> step = nmpc.step(point.state, reference=0.52)
    >>> step.status, 0 < step.current <= 0.05
    ('Solve_Succeeded', True)
    """

    def __init__(self, servo: ValveControlledServo, point: OperatingPoint, settings: NMPCSettings = NMPCSettings()):
        require_current_input(servo, OWNER, "MPC")
        _check_settings(settings)
        self.settings = settings
        self.servo = servo
        low_force, high_force = servo.load_force_range
        require_in_range(OWNER, "load_force", settings.load_force, low_force, high_force, "N",
                         open_low=True, open_high=True)
        constraints = Constraints.of(servo, settings.limits, point, OWNER)
        self.current_limits, self.state_limits = constraints.current, constraints.states
        self._point = point
        self._build(DiscreteModel.of(servo, point, settings.sample_time))
        self.reset()

    @property
    def sample_time(self) -> float:
        """Ts, s."""
        return self.settings.sample_time

    def _build(self, model: DiscreteModel) -> None:
        """The multiple-shooting NLP and its solver, once."""
        servo, settings = self.servo, self.settings
        n, horizon, weights = len(servo.state_names), settings.horizon, settings.weights
        scale, current_scale = model.state_scale, model.current_scale
        position = model.position_index

        xs, us = ca.SX.sym("x", n), ca.SX.sym("u")
        rate = ca.Function("rate", [xs, us], [servo.function(xs * scale, ca.vertcat(us * current_scale,
                                                                                      settings.load_force))[0] / scale])
        h = settings.sample_time / settings.substeps
        x = xs
        for _ in range(settings.substeps):
            k1 = rate(x, us)
            k2 = rate(x + h / 2 * k1, us)
            k3 = rate(x + h / 2 * k2, us)
            k4 = rate(x + h * k3, us)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        flow = ca.Function("rk4", [xs, us], [x])

        states, currents = ca.MX.sym("X", n, horizon + 1), ca.MX.sym("U", 1, horizon)
        # the reference at samples 1 … N (all equal to the present one without preview)
        measured, reference, previous = ca.MX.sym("x0", n), ca.MX.sym("r", horizon), ca.MX.sym("u_prev")
        setpoint = ca.DM(self._point.state / scale)
        hold = float(self._point.input[0]) / current_scale
        target = ca.vertcat(setpoint[:position], reference[horizon - 1], setpoint[position + 1:])
        _, terminal = model.lqr(weights)
        cost, constraints = 0, [states[:, 0] - measured]
        last = previous
        for k in range(horizon):
            cost += weights.current * (currents[k] - hold) ** 2 + weights.current_rate * (currents[k] - last) ** 2
            constraints.append(flow(states[:, k], currents[k]) - states[:, k + 1])
            if k + 1 < horizon:
                cost += weights.position * (states[position, k + 1] - reference[k]) ** 2
            last = currents[k]
        # the LQR ξ is in deviations over the scaled state: the NLP states are absolute over the scale
        tail = ca.vertcat(states[:, horizon] - target, currents[horizon - 1] - hold)
        cost += ca.bilin(ca.DM(terminal), tail, tail)
        variables = ca.veccat(states, currents)
        nlp = {"x": variables, "p": ca.vertcat(measured, reference, previous), "f": cost,
               "g": ca.vertcat(*constraints)}
        if settings.solver == "sqpmethod":
            options = {"qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                                          "error_on_fail": False},
                       "print_header": False, "print_iteration": False, "print_status": False, "print_time": False,
                       "max_iter": settings.max_iter, "tol_du": settings.tolerance, "tol_pr": settings.tolerance,
                       "error_on_fail": False}
        else:
            options = {"ipopt": {"print_level": 0, "max_iter": settings.max_iter, "tol": settings.tolerance,
                                 "warm_start_init_point": "yes", "sb": "yes"},
                       "print_time": False, "error_on_fail": False}
        self._solver = ca.nlpsol("nmpc", settings.solver, nlp, options)

        lower, upper = np.full((n, horizon + 1), -np.inf), np.full((n, horizon + 1), np.inf)
        for name, (low, high) in self.state_limits.items():
            j = servo.state_names.index(name)
            lower[j, 1:], upper[j, 1:] = low / scale[j], high / scale[j]
        bounds = np.asarray(self.current_limits) / current_scale
        self._lbx = np.concatenate([lower.ravel(order="F"), np.full(horizon, bounds[0])])
        self._ubx = np.concatenate([upper.ravel(order="F"), np.full(horizon, bounds[1])])
        self._sizes = (n, horizon, scale, current_scale, position)
        self._current_bounds = bounds
        self._hold = hold

    def reset(self) -> None:
        """Forget the previous run: cold start from the design point, previous current = its holding current."""
        n, horizon, scale, _, _ = self._sizes
        states = np.tile(self._point.state / scale, (horizon + 1, 1)).T
        self._guess = np.concatenate([states.ravel(order="F"), np.full(horizon, self._hold)])
        self._multipliers: tuple[np.ndarray, np.ndarray] | None = None
        self._previous_current = self._hold

    def step(self, state, reference: float, preview=None) -> NMPCStep:
        """One sample: solve the NLP from the measured ``state`` (SI) for ``reference`` (m); return the first current.

        ``preview`` (``settings.preview``) is the reference at the next ``horizon`` samples, m.

        Raises
        ------
        ParameterError
            A state of the wrong shape or not finite, a reference outside the position limits.
        MPCSolveError
            The NLP solver did not succeed (infeasible hard constraints, iteration limit).
        """
        n, horizon, scale, current_scale, position = self._sizes
        measured = np.asarray(state, dtype=float).ravel()
        if measured.shape != (n,) or not np.all(np.isfinite(measured)):
            raise ParameterError("state", state, f"{n} finite values ordered as {self.servo.state_names}", OWNER)
        require_in_range(OWNER, "reference", reference, *self.state_limits["position"], "m (the position limits)")
        x0 = measured / scale
        guess = self._guess.copy()
        guess[:n] = x0
        ahead = np.full(horizon, reference)
        if self.settings.preview and preview is not None:
            ahead = np.asarray(preview, dtype=float).ravel()
            if ahead.shape != (horizon,) or not np.all(np.isfinite(ahead)):
                raise ParameterError("preview", preview, f"{horizon} finite positions (m), one per stage", OWNER)
        arguments = {"x0": guess, "p": np.concatenate([x0, ahead / scale[position], [self._previous_current]]),
                     "lbx": self._lbx, "ubx": self._ubx, "lbg": 0.0, "ubg": 0.0}
        if self._multipliers is not None:
            arguments["lam_x0"], arguments["lam_g0"] = self._multipliers
        start = time.perf_counter()
        solution = self._solver(**arguments)
        elapsed = time.perf_counter() - start
        stats = self._solver.stats()
        if not stats["success"]:
            raise MPCSolveError(f"{OWNER}: {self.settings.solver} returned '{stats['return_status']}' after "
                                f"{stats.get('iter_count', '?')} iterations at state {measured.tolist()} and "
                                f"reference {reference:g} m; no current is returned")
        primal = np.asarray(solution["x"]).ravel()
        current = float(np.clip(primal[n * (horizon + 1)], *self._current_bounds))
        self._guess = self._shifted(primal, n)
        self._multipliers = (self._shifted(np.asarray(solution["lam_x"]).ravel(), n),
                             np.concatenate([np.asarray(solution["lam_g"]).ravel()[n:], np.zeros(n)]))
        self._previous_current = current
        return NMPCStep(current=current * current_scale, status=stats["return_status"],
                        iterations=int(stats.get("iter_count", 0)), solve_time=elapsed)

    def _shifted(self, vector: np.ndarray, n: int) -> np.ndarray:
        """A primal (or bound-multiplier) vector advanced one sample, the last state and current repeated."""
        horizon = self.settings.horizon
        states, currents = vector[:n * (horizon + 1)].reshape(horizon + 1, n), vector[n * (horizon + 1):]
        return np.concatenate([np.vstack([states[1:], states[-1:]]).ravel(), currents[1:], currents[-1:]])


__all__ = ["NMPCSettings", "NMPCStep", "NonlinearMPC"]
