"""The CasADi tuner: IPOPT over the controller parameters, then a certificate of the result.

Parameters are optimised in scaled space (log space when the lower bound is positive, else
linearly normalised to [0, 1]). Each spec contributes its smooth proxy per scenario (hard: a
constraint; soft: a slack penalised in the objective). After every solve the design is
certified by the exact analysis; when a hard spec fails that its proxy claimed met, the
proxies are rebuilt at the new design's critical frequencies and tightened, and the problem is
solved again. If the specs cannot all be met, an elastic problem (every hard constraint with a
non-negative slack) finds the best compromise and names the conflicting specs; stability-margin
slacks weigh 100× more, so a compromise gives up performance (stiffness, bandwidth) before margin.

For the loop-gain objective the start is first moved along the ray of the loop gains to the margin
limits (:mod:`workbench.tuning.gain_ray`), and the objective is divided by its start value. Crossover
frequencies are decision variables in log(ω/ω0) within windows of ×2 around the current design's
crossovers; the symbolic loops are built once per tune and every NLP is an SX ``nlpsol``
(:mod:`workbench.tuning.nlp`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from workbench.specs.base import Proxy
from workbench.tuning.problem import TuningProblem, TuningResult
from workbench.tuning.gain_ray import BACK_OFF, margin_limited_factor, scales_linearly
from workbench.tuning.nlp import IPOPT, NonlinearProgram, Solution
from workbench.tuning.scaling import ParameterScaling
from workbench.tuning.symbolic_loop import symbolic_loop

OWNER = "CasadiTuner"

#: a hard proxy within this much of its bound (normalized, 5 % of the limit) counts as active
ACTIVE_TOLERANCE = 0.05

#: spec kinds a compromise must not trade away: their elastic slacks cost this much more
SAFETY = ("gain_margin", "phase_margin", "disk_margin", "sensitivity_peak")
SAFETY_WEIGHT = 100.0



@dataclass
class _Built:
    """One NLP and the indices of what to read from its solution (see :meth:`NonlinearProgram.readable`)."""

    nlp: NonlinearProgram
    cost: object
    options: dict
    z: int
    hard: list          # (name, index) of hard proxy inequalities
    slacks: list        # (name, slack index, g index, weight) of elastic hard constraints
    objective_value: int
    windows: list       # (index, low, high) of proxy frequency variables

    def solve(self) -> Solution:
        """One IPOPT run from the guesses given at build time."""
        return self.nlp.solve(self.cost, self.options)


class _Loops:
    """The scenarios' symbolic loops over one parameter symbol, built once per :meth:`CasadiTuner.tune`.

    The loop expressions do not depend on the parameter values (only the DC balancing does, and
    any reference point serves), so every certificate-driven rebuild reuses them.
    """

    def __init__(self, problem: TuningProblem, start: np.ndarray):
        self.symbol = ca.SX.sym("p", len(problem.controller.parameters))
        design = replace(problem.controller, sample_time=None).with_values(
            {p.name: float(v) for p, v in zip(problem.controller.parameters, start)})
        self.loops = tuple(symbolic_loop(scenario.linear_plant(), design, self.symbol, start)
                           for scenario in problem.scenarios)


class CasadiTuner:
    """Gradient-based tuner with certified verdicts.

    Parameters
    ----------
    max_retries : int
        Certificate-driven re-solves after the first.
    tightening : float
        Extra normalized margin added to every hard proxy at each retry.
    soft_weight : float
        Penalty weight of soft-spec violations (normalized units).
    initial_margin : float
        Normalized margin of the first solve, so the exact-at-optimum proxies certify.
    """

    def __init__(self, max_retries: int = 4, tightening: float = 0.002, soft_weight: float = 10.0,
                 initial_margin: float = 1e-6):
        self.max_retries = max_retries
        self.tightening = tightening
        self.soft_weight = soft_weight
        self.initial_margin = initial_margin

    # -- the NLP -----------------------------------------------------------------------------------
    def _build(self, problem: TuningProblem, start: np.ndarray, margin: float, elastic: bool,
               evidences=None, loops: _Loops | None = None) -> _Built:
        scaling = ParameterScaling.of(problem.controller, OWNER)
        design = replace(problem.controller, sample_time=None).with_values(dict(zip(scaling.names, map(float, start))))
        nlp = NonlinearProgram()
        z = nlp.variable(len(scaling.tunable), scaling.z(start), *scaling.z_bounds)
        loops = loops or _Loops(problem, start)
        p_sym = loops.symbol
        values = ca.vertcat(*scaling.values(z))
        hard, slacks, penalties, gains, windows = [], [], [], [], []
        evidences = evidences or tuple(scenario.evidence(design, simulate_step=False) for scenario in problem.scenarios)
        for scenario, evidence, loop in zip(problem.scenarios, evidences, loops.loops):
            for spec in problem.specs:
                proxy = spec.proxy(loop, evidence) or Proxy()
                extra = [v[0] for v in proxy.variables]
                variables = [self._proxy_variable(nlp, initial, low, high) for _, initial, low, high in proxy.variables]
                windows.extend((nlp.readable(v), low, high) for v, (_, _, low, high) in zip(variables, proxy.variables))
                substituted = ca.substitute([ca.vertcat(*map(ca.vec, proxy.inequalities)) if proxy.inequalities
                                             else ca.SX(0, 1),
                                             ca.vertcat(*map(ca.vec, proxy.equalities)) if proxy.equalities
                                             else ca.SX(0, 1)],
                                            [p_sym, *extra], [values, *variables])
                inequalities, equalities = substituted
                nlp.constrain(equalities, 0.0, 0.0)
                name = f"{spec.kind} @ {scenario.name}"
                for k in range(inequalities.shape[0]):
                    g = inequalities[k]
                    if spec.hard and not elastic:
                        nlp.constrain(g + margin, upper=0.0)
                        hard.append((name, nlp.readable(g)))
                    else:
                        slack = nlp.variable(1, 1.0, lower=0.0)
                        nlp.constrain(g + (margin if spec.hard else 0.0) - slack, upper=0.0)
                        if spec.hard:
                            slacks.append((name, slack, g, SAFETY_WEIGHT if spec.kind in SAFETY else 1.0))
                        else:
                            penalties.append(slack)
            gains.append(self._objective_term(problem, loop, evidence, p_sym, values))
        objective, scale = self._combine(problem, nlp, z, scaling.z(start), scaling.z_bounds[0], gains)
        cost = objective / scale
        if penalties:
            cost = cost + self.soft_weight * ca.sum1(ca.vertcat(*penalties))
        if slacks:
            cost = 1e-3 * cost + ca.sum1(ca.vertcat(*[weight * slack for _, slack, _, weight in slacks]))
        # exact Hessians for the small margin problems; L-BFGS where the Parseval ISE (hundreds of
        # frequency points per scenario) makes second derivatives expensive
        hessian = "limited-memory" if problem.objective.kind == "tracking_error" else "exact"
        slacks = [(name, nlp.readable(slack), nlp.readable(g), weight) for name, slack, g, weight in slacks]
        return _Built(nlp, cost, {**IPOPT, "max_iter": 300, "hessian_approximation": hessian}, nlp.readable(z), hard, slacks,
                      nlp.readable(objective), windows)

    @staticmethod
    def _proxy_variable(nlp: NonlinearProgram, initial: float, low: float, high: float):
        """A proxy's extra variable (a crossover frequency, rad/s), optimised as log(ω/ω0) when its window
        is positive, so that its steps are relative whatever the frequency."""
        if low > 0 and initial > 0:
            return initial * ca.exp(nlp.variable(1, 0.0, math.log(low / initial), math.log(high / initial)))
        return nlp.variable(1, initial, low, high)

    @staticmethod
    def _objective_term(problem, loop, evidence, p_sym, values):
        kind = problem.objective.kind
        if kind == "loop_gain":
            crossover = evidence.analysis.phase_margin.frequency
            omega = 1e-3 * (crossover if math.isfinite(crossover) else 1.0)
            real, imag = loop.position_loop_response(omega)
            expression = omega * ca.sqrt(real**2 + imag**2)
        elif kind == "tracking_error":
            crossover = evidence.analysis.phase_margin.frequency
            centre = crossover if math.isfinite(crossover) else 1.0
            expression = loop.step_error_energy(np.logspace(math.log10(centre) - 3, math.log10(centre) + 3, 241))
        else:
            return None
        return ca.substitute(expression, p_sym, values)

    @staticmethod
    def _combine(problem, nlp, z, start_z, lowest_z, terms):
        """The objective to minimise: −(worst K_v), the summed ISE, or the scaled distance to the lower bounds.

        Returns the objective and its magnitude at the start, by which the cost is divided so that
        IPOPT's first steps in log-gain space stay of order one whatever the objective's units.
        """
        if problem.objective.kind == "gains":
            return ca.sumsqr(z - ca.DM(lowest_z)), 1.0
        at_start = [float(ca.Function("term", [z], [term])(start_z)) for term in terms]
        if problem.objective.kind == "loop_gain":
            worst = nlp.variable(1, min(at_start))
            for term in terms:
                nlp.constrain(worst - term, upper=0.0)
            return -worst, max(abs(min(at_start)), 1e-12)
        return ca.sum1(ca.vertcat(*terms)), max(sum(at_start), 1e-12)

    # -- the driver ---------------------------------------------------------------------------------
    def tune(self, problem: TuningProblem) -> TuningResult:
        """Tune, certify, retry; see the module docstring."""
        clock = time.perf_counter()
        scaling = ParameterScaling.of(problem.controller, OWNER)
        names, start = scaling.names, scaling.start
        generator = np.random.default_rng(problem.seed)
        starts = [start] + [scaling.draw(generator) for _ in range(problem.multistart)]
        best, iterations, retries = None, 0, 0
        loops = _Loops(problem, start)  # any reference point serves every start
        for initial in starts:
            initial, evidences = self._on_gain_ray(problem, initial, loops)
            values, margin, previous = initial, self.initial_margin, math.inf
            for _ in range(self.max_retries + 1):
                built = self._build(problem, values, margin, elastic=False, evidences=evidences, loops=loops)
                evidences = None
                solution = built.solve()
                iterations += solution.iterations
                values = np.array(scaling.values(solution.value(built.z)))
                if not solution.success:
                    # a crossover the proxies pinned may have vanished: rebuild at the last iterate
                    retries += 1
                    continue
                controller = problem.controller.with_values(dict(zip(names, values)))
                certificate = problem.evidences(controller)
                verdicts = problem.certify(controller, certificate)
                if not controller.sampled:
                    evidences = certificate  # the next build starts from this very design (proxies read its analysis)
                candidate = (all(v.passed for v in verdicts if v.hard), solution.scalar(built.objective_value),
                             values, verdicts, self._active(built, solution))
                if best is None or self._better(candidate, best):
                    best = candidate
                stalled = abs(candidate[1] - previous) <= 1e-3 * max(abs(candidate[1]), 1.0)
                if candidate[0] and (stalled or not self._at_window_edge(built, solution)):
                    break
                previous = candidate[1]
                retries += 1
                if not candidate[0]:
                    margin += self.tightening
        if best is None or not best[0]:
            return self._infeasible(problem, best, start, iterations, retries, clock, loops)
        passed, objective, values, verdicts, active = best
        return TuningResult(
            success=True, message="every hard spec certified met",
            values=dict(zip(names, map(float, values))), verdicts=verdicts,
            iterations=iterations, wall_time_s=time.perf_counter() - clock,
            objective=self._reported_objective(problem, objective), active_constraints=active, retries=retries)

    def _on_gain_ray(self, problem: TuningProblem, start: np.ndarray, loops: _Loops):
        """``start`` with its tunable gains scaled to the margin limits (:mod:`workbench.tuning.gain_ray`), and
        the evidence at the returned start (``None`` where the first build is to compute it).

        Only for the loop-gain objective with hard margin specs, when every tunable parameter is a
        loop gain in every scenario, and only upwards (to at most the parameters' upper bounds).
        """
        limits = {spec.kind: spec.limit for spec in problem.specs if spec.hard}
        margins = (limits.get("gain_margin"), limits.get("phase_margin"))
        if problem.objective.kind != "loop_gain" or margins == (None, None) or problem.controller.sampled:
            return start, None
        scaling = ParameterScaling.of(problem.controller, OWNER)
        tunable = list(scaling.tunable)
        evidences = tuple(scenario.evidence(problem.controller.with_values(
            dict(zip(scaling.names, map(float, start)))), simulate_step=False) for scenario in problem.scenarios)
        probe = np.logspace(-1, 3, 5)
        if not all(scales_linearly(loop, loops.symbol, start, tunable, probe) for loop in loops.loops):
            return start, evidences
        factor = BACK_OFF * min(margin_limited_factor(e.analysis.loop.open_loop, *margins) for e in evidences)
        factor = min(factor, min(high / start[k] for k, high in zip(tunable, scaling.upper) if start[k] > 0))
        if not math.isfinite(factor) or factor < 1.001:
            # a start that violates the margins is left to the solver: scaled down, its crossovers would
            # have to climb back a factor two per round
            return start, evidences
        scaled = np.array(start, dtype=float)
        scaled[tunable] *= factor
        return scaled, None

    @staticmethod
    def _reported_objective(problem, objective: float) -> float:
        return -objective if problem.objective.kind == "loop_gain" else objective

    @staticmethod
    def _better(candidate, best) -> bool:
        if candidate[0] != best[0]:
            return candidate[0]
        return candidate[1] < best[1]

    @staticmethod
    def _at_window_edge(built: _Built, solution) -> bool:
        """True if a crossover-frequency variable ended on its window bound: re-centre and solve again."""
        for variable, low, high in built.windows:
            value = solution.scalar(variable)
            if value <= low * (1 + 1e-6) or value >= high * (1 - 1e-6):
                return True
        return False

    @staticmethod
    def _active(built: _Built, solution) -> tuple[str, ...]:
        names = []
        for name, g in built.hard:
            if solution.scalar(g) > -ACTIVE_TOLERANCE and name not in names:
                names.append(name)
        return tuple(names)

    def _infeasible(self, problem, best, start, iterations, retries, clock, loops) -> TuningResult:
        """The elastic problem: the best compromise and the hard specs that conflict."""
        scaling = ParameterScaling.of(problem.controller, OWNER)
        values = best[2] if best is not None else start
        built = self._build(problem, values, 0.0, elastic=True, loops=loops)
        solution = built.solve()
        iterations += solution.iterations
        values = np.array(scaling.values(solution.value(built.z)))
        controller = problem.controller.with_values(dict(zip(scaling.names, values)))
        verdicts = problem.certify(controller)
        violated = sorted({f"{v.kind} @ {v.scenario}" for v in verdicts if v.hard and not v.passed})
        binding = sorted({name for name, slack, g, _ in built.slacks
                          if solution.scalar(g) >= solution.scalar(slack) - 1e-6} - set(violated))
        conflicting = tuple(violated + binding)
        message = ("infeasible: the hard specs cannot all be met; the best compromise keeps the stability margins "
                   f"and violates {', '.join(violated) or 'none (certificate)'}"
                   + (f", limited by {', '.join(binding)}" if binding else ""))
        return TuningResult(
            success=False, message=message, values=dict(zip(scaling.names, map(float, values))),
            verdicts=verdicts, iterations=iterations, wall_time_s=time.perf_counter() - clock,
            objective=self._reported_objective(problem, solution.scalar(built.objective_value)),
            conflicting=conflicting, retries=retries)
