"""The plant base class: one nonlinear model, from which every other face is derived.

A subclass writes its dynamics once, as :meth:`Plant.ode` and :meth:`Plant.output`, with
operations that work on floats and on CasADi symbols (see :mod:`workbench.plants.smooth`).
From that single source this class derives

* a compiled :class:`casadi.Function` of the ODE right-hand side and of the outputs,
* :meth:`Plant.linearize`, the exact Jacobian at an operating point as a
  :class:`control.StateSpace` (automatic differentiation, no finite differences),
* :meth:`Plant.steady_state`, a Newton solve for an operating point in scaled variables.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import control
import numpy as np

from workbench.errors import ConvergenceError, OperatingPointError


@dataclass(frozen=True)
class OperatingPoint:
    """A state and input vector (SI units) at which a plant is evaluated or linearized.

    Attributes
    ----------
    state : numpy.ndarray
        State vector, ordered as :attr:`Plant.state_names`.
    input : numpy.ndarray
        Input vector, ordered as :attr:`Plant.input_names`.
    """

    state: np.ndarray
    input: np.ndarray

    def value(self, plant: Plant, name: str) -> float:
        """Return the state or input called ``name``."""
        if name in plant.state_names:
            return float(self.state[plant.state_names.index(name)])
        return float(self.input[plant.input_names.index(name)])


class Plant:
    """Base class of every plant model.

    Subclasses define the class attributes (or properties) ``state_names``, ``input_names``,
    ``output_names`` and ``state_scale`` (a typical magnitude of each state, used to scale
    Newton solves and integrators) and the methods :meth:`ode` and :meth:`output`.
    """

    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    @property
    def state_scale(self) -> np.ndarray:
        """Typical magnitude of each state (SI); override for badly scaled states."""
        return np.ones(len(self.state_names))

    @property
    def input_scale(self) -> np.ndarray:
        """Typical magnitude of each input (SI)."""
        return np.ones(len(self.input_names))

    # -- the single source -------------------------------------------------------------------
    def ode(self, x: Sequence, u: Sequence) -> list:
        """Return dx/dt as a list of scalars (floats or CasADi symbols)."""
        raise NotImplementedError

    def output(self, x: Sequence, u: Sequence) -> list:
        """Return the outputs as a list of scalars (floats or CasADi symbols)."""
        raise NotImplementedError

    # -- derived faces -------------------------------------------------------------------------
    @functools.cached_property
    def _symbols(self) -> tuple[ca.SX, ca.SX]:
        return ca.SX.sym("x", len(self.state_names)), ca.SX.sym("u", len(self.input_names))

    @functools.cached_property
    def function(self) -> ca.Function:
        """Compiled ``(x, u) -> (dxdt, y)`` as a :class:`casadi.Function`."""
        x, u = self._symbols
        xs = [x[k] for k in range(x.shape[0])]
        us = [u[k] for k in range(u.shape[0])]
        return ca.Function(
            type(self).__name__, [x, u], [ca.vertcat(*self.ode(xs, us)), ca.vertcat(*self.output(xs, us))],
            ["x", "u"], ["dxdt", "y"],
        )

    @functools.cached_property
    def _jacobian_function(self) -> ca.Function:
        x, u = self._symbols
        f, y = self.function(x, u)
        return ca.Function(
            "jacobians", [x, u],
            [ca.jacobian(f, x), ca.jacobian(f, u), ca.jacobian(y, x), ca.jacobian(y, u)],
        )

    def derivatives(self, state: Sequence[float], input: Sequence[float]) -> np.ndarray:
        """Evaluate dx/dt numerically with the compiled function."""
        return np.asarray(self.function(state, input)[0]).ravel()

    def outputs(self, state: Sequence[float], input: Sequence[float]) -> np.ndarray:
        """Evaluate the outputs numerically with the compiled function."""
        return np.asarray(self.function(state, input)[1]).ravel()

    def jacobians(self, point: OperatingPoint) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exact ``(A, B, C, D)`` at ``point`` by automatic differentiation."""
        return tuple(np.asarray(m) for m in self._jacobian_function(point.state, point.input))

    def linearize(self, point: OperatingPoint) -> control.StateSpace:
        """Linear model ``dx' = A dx + B du, dy = C dx + D du`` about ``point``.

        The Jacobians are exact (CasADi automatic differentiation of :meth:`ode` and
        :meth:`output`). States, inputs and outputs keep their names and SI units.
        """
        self.check_operating_point(point)
        a, b, c, d = self.jacobians(point)
        return control.ss(
            a, b, c, d,
            states=list(self.state_names), inputs=list(self.input_names), outputs=list(self.output_names),
        )

    def check_operating_point(self, point: OperatingPoint) -> None:
        """Raise :class:`OperatingPointError` if ``point`` is outside the plant's range (override)."""

    # -- operating points ------------------------------------------------------------------------
    def steady_state(
        self,
        fixed: Mapping[str, float],
        guess: Mapping[str, float],
        residuals: Sequence[str] | None = None,
    ) -> OperatingPoint:
        """Solve for an operating point where the chosen state derivatives vanish.

        Parameters
        ----------
        fixed : mapping
            Values of the states and inputs held fixed (SI).
        guess : mapping
            Initial guesses of the free states and inputs (SI); every name not in ``fixed``
            must appear here.
        residuals : sequence of str, optional
            States whose derivatives must vanish; default all. Their count must equal the
            number of free variables. Leaving out ``position`` gives a steady-motion point.

        Returns
        -------
        OperatingPoint

        Raises
        ------
        ConvergenceError
            If the Newton iteration (in scaled variables) does not converge.
        """
        names = self.state_names + self.input_names
        scale = np.concatenate([self.state_scale, self.input_scale])
        free = [n for n in names if n not in fixed]
        missing = [n for n in free if n not in guess]
        if missing:
            raise ValueError(f"no guess for free variables {missing}")
        residuals = list(self.state_names if residuals is None else residuals)
        if len(residuals) != len(free):
            raise ValueError(f"{len(residuals)} residuals for {len(free)} free variables {free}")

        z = ca.SX.sym("z", len(free))
        full = []
        for i, name in enumerate(names):
            full.append(z[free.index(name)] * scale[i] if name in free else fixed[name])
        n = len(self.state_names)
        dxdt, _ = self.function(ca.vertcat(*full[:n]), ca.vertcat(*full[n:]))
        rows = [self.state_names.index(r) for r in residuals]
        res = ca.vertcat(*[dxdt[r] / self.state_scale[r] for r in rows])
        solver = ca.rootfinder("steady", "newton", ca.Function("g", [z], [res]),
                               {"abstol": 1e-10, "max_iter": 100, "error_on_fail": False,
                                "show_eval_warnings": False})
        z0 = [guess[name] / scale[names.index(name)] for name in free]
        zsol = np.asarray(solver(z0)).ravel()
        values = dict(fixed)
        values.update({name: float(zsol[k] * scale[names.index(name)]) for k, name in enumerate(free)})
        point = OperatingPoint(
            state=np.array([values[s] for s in self.state_names], dtype=float),
            input=np.array([values[s] for s in self.input_names], dtype=float),
        )
        check = self.derivatives(point.state, point.input)[rows] / self.state_scale[rows]
        if not solver.stats()["success"] or not np.all(np.isfinite(check)) or np.max(np.abs(check)) > 1e-6:
            raise ConvergenceError(
                f"{type(self).__name__}: no steady state found for {dict(fixed)} "
                f"(scaled residual {np.max(np.abs(check)):.3g}); check that the plant has a unique "
                "equilibrium there, e.g. a valve with zero centre leakage leaves null pressures undetermined"
            )
        self.check_operating_point(point)
        return point


__all__ = ["OperatingPoint", "OperatingPointError", "Plant"]
