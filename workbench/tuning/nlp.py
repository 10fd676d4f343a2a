"""A small SX nonlinear program: decision variables with bounds and guesses, bounded constraints, one IPOPT solve.

CasADi's ``Opti`` stack wraps every expression in MX and rebuilds its solver on every
``solve``; the tuner's problems are tiny (a few gains, a few crossover frequencies) and are
rebuilt at every certificate-driven retry, so building the ``nlpsol`` directly on SX is several
times cheaper and gives the same IPOPT iterates.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

#: the tuners' IPOPT settings (quiet, tight); callers add the Hessian choice and the iteration limit
IPOPT = {"print_level": 0, "tol": 1e-9, "acceptable_tol": 1e-6, "sb": "yes"}


@dataclass(frozen=True)
class Solution:
    """An IPOPT result: the decision vector, whether IPOPT converged and its iteration count."""

    w: np.ndarray
    success: bool
    iterations: int
    read: ca.Function

    def value(self, expression_index: int) -> np.ndarray:
        """The value of the ``expression_index``-th readable expression at the solution."""
        return np.asarray(self.read(self.w)[expression_index], dtype=float).ravel()

    def scalar(self, expression_index: int) -> float:
        """The value of a scalar readable expression at the solution."""
        return float(self.value(expression_index)[0])


class NonlinearProgram:
    """Variables, constraints ``low ≤ g ≤ high`` and an objective, solved once by IPOPT."""

    def __init__(self) -> None:
        self._variables, self._guesses, self._lower, self._upper = [], [], [], []
        self._constraints, self._g_lower, self._g_upper = [], [], []
        self._readable: list = []

    def variable(self, size: int = 1, initial=0.0, lower=-np.inf, upper=np.inf) -> ca.SX:
        """A new decision vector with its initial guess and simple bounds (scalars broadcast)."""
        symbol = ca.SX.sym(f"w{len(self._variables)}", size)
        self._variables.append(symbol)
        for values, target in ((initial, self._guesses), (lower, self._lower), (upper, self._upper)):
            target.extend(np.broadcast_to(np.asarray(values, dtype=float), (size,)).tolist())
        return symbol

    def constrain(self, expression, lower=-np.inf, upper=np.inf) -> None:
        """Require ``lower ≤ expression ≤ upper`` elementwise."""
        expression = ca.vec(ca.SX(expression))
        size = expression.shape[0]
        if size == 0:
            return
        self._constraints.append(expression)
        self._g_lower.extend(np.broadcast_to(np.asarray(lower, dtype=float), (size,)).tolist())
        self._g_upper.extend(np.broadcast_to(np.asarray(upper, dtype=float), (size,)).tolist())

    def readable(self, expression) -> int:
        """Register an expression to read at the solution; returns its index for :meth:`Solution.value`."""
        self._readable.append(ca.SX(expression))
        return len(self._readable) - 1

    def solve(self, objective, options: dict) -> Solution:
        """Minimise ``objective`` with IPOPT (``options`` are IPOPT's own); failures return the last iterate."""
        w = ca.vertcat(*self._variables)
        g = ca.vertcat(*self._constraints) if self._constraints else ca.SX(0, 1)
        solver = ca.nlpsol("tuner", "ipopt", {"x": w, "f": objective, "g": g},
                           {"print_time": False, "show_eval_warnings": False, "ipopt": options})
        result = solver(x0=self._guesses, lbx=self._lower, ubx=self._upper, lbg=self._g_lower, ubg=self._g_upper)
        stats = solver.stats()
        read = ca.Function("read", [w], self._readable)
        return Solution(np.asarray(result["x"], dtype=float).ravel(), bool(stats.get("success", False)),
                        int(stats.get("iter_count", 0)), read)
