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
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import casadi as ca
import numpy as np

from workbench.errors import ParameterError
from workbench.specs.base import Proxy
from workbench.tuning.gain_ray import BACK_OFF, margin_limited_factor, scales_linearly
from workbench.tuning.nlp import IPOPT, NonlinearProgram, Solution
from workbench.tuning.problem import TuningProblem, TuningResult
from workbench.tuning.scaling import ParameterScaling
from workbench.tuning.symbolic_loop import symbolic_loop

OWNER = "CasadiTuner"

#: a hard proxy within this much of its bound (normalized, 5 % of the limit) counts as active
ACTIVE_TOLERANCE = 0.05

#: spec kinds a compromise must not trade away: their elastic slacks cost this much more
SAFETY = ("gain_margin", "phase_margin", "disk_margin", "sensitivity_peak")
SAFETY_WEIGHT = 100.0

#: a compromise is at the edge when the certified tuner finds none whose worst violation is this much smaller
EDGE_TOLERANCE = 0.01
#: relaxed tunes the edge search may run
EDGE_PROBES = 8



@dataclass
class _Built:
    """One NLP and the indices of what to read from its solution (see :meth:`NonlinearProgram.readable`)."""

    nlp: NonlinearProgram
    cost: object
    options: dict
    z: int
    hard: list          # (name, index) of hard proxy inequalities
    objective_value: int
    windows: list       # (index, low, high) of proxy frequency variables

    def solve(self) -> Solution:
        """One IPOPT run from the guesses given at build time."""
        return self.nlp.solve(self.cost, self.options)


class _Candidate(NamedTuple):
    """One certified design of a round: the objective at it, its parameter values, its certified verdicts, the
    proxies active in its NLP and the certificate's evidence."""

    objective: float
    values: np.ndarray
    verdicts: tuple
    active: tuple
    evidences: tuple


@dataclass
class _Tally:
    """The certified designs of every round so far, and the IPOPT iterations and re-solves they took."""

    candidates: list = field(default_factory=list)
    iterations: int = 0
    retries: int = 0


class _Loops:
    """The scenarios' symbolic loops over one parameter symbol, built once per :meth:`CasadiTuner.tune`.

    The loop expressions do not depend on the parameter values (only the DC balancing does, and
    any reference point serves), so every certificate-driven rebuild reuses them.
    """

    def __init__(self, problem: TuningProblem, start: np.ndarray):
        self.symbol = ca.SX.sym("p", len(problem.controller.parameters))
        design = problem.controller.with_values({p.name: float(v) for p, v in zip(problem.controller.parameters, start)})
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
    def _build(self, problem: TuningProblem, start: np.ndarray, margin: float, elastic: tuple[str, ...] = (),
               evidences=None, loops: _Loops | None = None) -> _Built:
        """The NLP at ``start``: hard specs as constraints tightened by ``margin``, except those of the kinds in
        ``elastic``, which get a non-negative slack (:data:`SAFETY` kinds weighted :data:`SAFETY_WEIGHT`) whose sum
        the cost minimises first; soft specs are penalised slacks."""
        scaling = ParameterScaling.of(problem.controller, OWNER)
        design = problem.controller.with_values(dict(zip(scaling.names, map(float, start))))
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
                # a sampled loop's axis ends at π/Ts (above it L mirrors): windows stop there, and that end is no
                # window edge to re-centre from (a crossover at π/Ts stays there)
                variables = [self._proxy_variable(nlp, initial, low, min(high, loop.nyquist))
                             for _, initial, low, high in proxy.variables]
                windows.extend((nlp.readable(v), low, high if high < loop.nyquist else math.inf)
                               for v, (_, _, low, high) in zip(variables, proxy.variables))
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
                    if spec.hard and spec.kind not in elastic:
                        nlp.constrain(g + margin, upper=0.0)
                        hard.append((name, nlp.readable(g)))
                    else:
                        slack = nlp.variable(1, 1.0, lower=0.0)
                        nlp.constrain(g + (margin if spec.hard else 0.0) - slack, upper=0.0)
                        if spec.hard:
                            slacks.append((SAFETY_WEIGHT if spec.kind in SAFETY else 1.0) * slack)
                        else:
                            penalties.append(slack)
            gains.append(self._objective_term(problem, loop, evidence, p_sym, values))
        objective, scale = self._combine(problem, nlp, z, scaling.z(start), scaling.z_bounds[0], gains)
        cost = objective / scale
        if penalties:
            cost = cost + self.soft_weight * ca.sum1(ca.vertcat(*penalties))
        if slacks:
            cost = 1e-3 * cost + ca.sum1(ca.vertcat(*slacks))
        # exact Hessians for the small margin problems; L-BFGS where the Parseval ISE (hundreds of
        # frequency points per scenario) makes second derivatives expensive
        hessian = "limited-memory" if problem.objective.kind == "tracking_error" else "exact"
        return _Built(nlp, cost, {**IPOPT, "max_iter": 300, "hessian_approximation": hessian}, nlp.readable(z), hard,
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
        if not any(p.tunable for p in problem.controller.parameters):
            raise ParameterError("controller", type(problem.controller).__name__,
                                 "a controller with at least one tunable parameter (give bounds)", OWNER)
        scaling = ParameterScaling.of(problem.controller, OWNER)
        start = scaling.start
        generator = np.random.default_rng(problem.seed)
        starts = [start] + [scaling.draw(generator) for _ in range(problem.multistart)]
        tally = _Tally()
        loops = _Loops(problem, start)  # any reference point serves every start
        moved = []
        for initial in starts:
            shifted, evidences = self._on_gain_ray(problem, initial, loops)
            self._rounds(problem, shifted, evidences, loops, tally)
            if shifted is not initial:
                moved.append(initial)
        passing = [c for c in tally.candidates if self._kept(c.verdicts)]
        if not passing:
            self._from_given_starts(problem, moved, loops, tally)
            passing = [c for c in tally.candidates if self._kept(c.verdicts)]
        if not passing:
            return self._infeasible(problem, tally, start, clock, loops)
        return self._success(problem, min(passing, key=lambda c: c.objective), tally, clock)

    def _from_given_starts(self, problem: TuningProblem, starts: list, loops: _Loops, tally: _Tally) -> None:
        """Before any talk of infeasibility: the starts the gain ray moved to the margins, certified as given and, where
        that proves the specs feasible or a time-domain spec may have failed on the ray (its rollout proxy then gives
        the NLP no way back), tuned from there too."""
        for initial in starts:
            given = self._certified(problem, initial)
            tally.candidates.append(given)
            if self._kept(given.verdicts) or problem.needs_simulation:
                self._rounds(problem, initial, given.evidences, loops, tally)

    def _rounds(self, problem: TuningProblem, values: np.ndarray, evidences, loops: _Loops, tally: _Tally,
                elastic: tuple[str, ...] = ()) -> None:
        """The certificate-driven rounds from one start; every certified design is added to ``tally``.

        Each round builds the NLP at the current design (proxies at its certified crossovers; the hard specs
        of the ``elastic`` kinds with slacks), solves it and certifies the solution. A round whose certificate
        fails a hard spec held as a constraint is solved again with every hard proxy tightened by
        :attr:`tightening`; a certified round is solved again, re-centred, while a crossover variable ended on
        its window edge and the score still moves. The score is the objective, or with ``elastic`` the
        certified violation of the elastic specs (:meth:`_violation`), never the proxies' slacks.
        """
        scaling = ParameterScaling.of(problem.controller, OWNER)
        margin, previous = self.initial_margin, math.inf
        for _ in range(self.max_retries + 1):
            built = self._build(problem, values, margin, elastic, evidences=evidences, loops=loops)
            evidences = None
            solution = built.solve()
            tally.iterations += solution.iterations
            values = scaling.inside(solution.value(built.z))  # the design certified lies inside the bounds
            if not solution.success:
                # a crossover the proxies pinned may have vanished: rebuild at the last iterate
                tally.retries += 1
                continue
            controller = problem.controller.with_values(dict(zip(scaling.names, values)))
            certificate = problem.evidences(controller)
            verdicts = problem.certify(controller, certificate)
            evidences = certificate  # the next build starts from this very design (proxies read its analysis)
            candidate = _Candidate(solution.scalar(built.objective_value), values, verdicts,
                                   self._active(built, solution), certificate)
            tally.candidates.append(candidate)
            kept = self._kept(verdicts, elastic)
            score = self._violation(verdicts, elastic) if elastic else candidate.objective
            stalled = abs(score - previous) <= 1e-3 * max(abs(score), 1.0)
            if kept and (stalled or not self._at_window_edge(built, solution)):
                break
            previous = score
            tally.retries += 1
            if not kept:
                margin += self.tightening

    def _success(self, problem: TuningProblem, candidate: _Candidate, tally: _Tally, clock: float) -> TuningResult:
        names = ParameterScaling.of(problem.controller, OWNER).names
        return TuningResult(
            success=True, message="every hard spec certified met",
            values=dict(zip(names, map(float, candidate.values))), verdicts=candidate.verdicts,
            iterations=tally.iterations, wall_time_s=time.perf_counter() - clock,
            objective=self._reported_objective(problem, candidate.objective),
            active_constraints=candidate.active, retries=tally.retries)

    def _on_gain_ray(self, problem: TuningProblem, start: np.ndarray, loops: _Loops):
        """``start`` with its tunable gains scaled to the margin limits (:mod:`workbench.tuning.gain_ray`), and
        the evidence at the returned start (``None`` where the first build is to compute it).

        Only for the loop-gain objective with hard margin specs, when every tunable parameter is a
        loop gain in every scenario, and only upwards (to at most the parameters' upper bounds).
        """
        limits = {spec.kind: spec.limit for spec in problem.specs if spec.hard}
        margins = (limits.get("gain_margin"), limits.get("phase_margin"))
        if problem.objective.kind != "loop_gain" or margins == (None, None):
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

    # -- infeasible spec sets ----------------------------------------------------------------------
    def _infeasible(self, problem: TuningProblem, tally: _Tally, start: np.ndarray, clock: float,
                    loops: _Loops) -> TuningResult:
        """No round certified every hard spec: the lexicographic compromise.

        Phase 1 holds closed-loop stability and the hard :data:`SAFETY` specs as constraints and makes the
        other hard specs elastic, solved by :meth:`_rounds` from the certified design that is closest to
        keeping the margins; the compromise is the certified design that keeps the margins with the least
        worst violation (:meth:`_violation`), pushed to the edge by :meth:`_edge`. Only when no certified
        design keeps the margins does phase 2 make them elastic too, and the message says so.
        """
        margins = tuple(sorted({s.kind for s in problem.specs if s.hard and s.kind in SAFETY}))
        performance = tuple(sorted({s.kind for s in problem.specs if s.hard and s.kind not in SAFETY}))
        everything = margins + performance
        if not tally.candidates:  # every solve failed: the start is the only certified design
            tally.candidates.append(self._certified(problem, start))

        def closest(elastic):
            """The certified design that keeps the hard specs outside ``elastic``, else the one nearest the
            margins; then the least performance violation."""
            return min(tally.candidates, key=lambda c: (not self._kept(c.verdicts, elastic),
                                                        self._violation(c.verdicts, margins),
                                                        self._violation(c.verdicts, performance)))

        if performance:
            self._rounds(problem, closest(performance).values, None, loops, tally, elastic=performance)
        kept = [c for c in tally.candidates if self._kept(c.verdicts, performance)]
        if not kept:
            self._rounds(problem, closest(everything).values, None, loops, tally, elastic=everything)
            return self._compromise(problem, closest(everything), False, tally, clock)
        witness = min(kept, key=lambda c: self._violation(c.verdicts, performance))
        if not self._kept(witness.verdicts):
            witness = self._edge(problem, witness, loops, tally)
        if self._kept(witness.verdicts):  # the main rounds had stopped short of a design that meets every spec
            self._rounds(problem, witness.values, None, loops, tally)
            passing = [c for c in tally.candidates if self._kept(c.verdicts)] + [witness]
            return self._success(problem, min(passing, key=lambda c: c.objective), tally, clock)
        return self._compromise(problem, witness, True, tally, clock)

    def _edge(self, problem: TuningProblem, witness: _Candidate, loops: _Loops, tally: _Tally) -> _Candidate:
        """A margin-keeping compromise pushed to the edge of what the plant allows for its violated specs.

        Bisection on a common relaxation ``r`` of the hard specs the ``witness`` violates (a minimum's limit
        divided by ``r``, a maximum's multiplied: met when ``normalized ≤ r``): each probe is a certified tune
        (:meth:`_rounds`) of the relaxed problem with every hard spec held, from the best design so far. A
        probe that certifies lowers the upper end to its design's worst violation, measured against the
        original limits; one that does not raises the lower end. The first probe lies
        :data:`EDGE_TOLERANCE` below the witness, so a compromise already at the edge costs one probe.
        """
        violated = tuple(sorted({v.kind for v in witness.verdicts if v.hard and not v.passed}))
        best, low = witness, 1.0
        high = 1.0 + self._violation(witness.verdicts, violated)
        probe = high * (1.0 - EDGE_TOLERANCE)
        for _ in range(EDGE_PROBES):
            if not (math.isfinite(high) and high * (1.0 - EDGE_TOLERANCE) > low):
                break
            relaxed = replace(problem, specs=tuple(self._relaxed(spec, probe) if spec.hard and spec.kind in violated
                                                   else spec for spec in problem.specs))
            trial = _Tally(iterations=tally.iterations, retries=tally.retries)
            self._rounds(relaxed, best.values, None, loops, trial)
            tally.iterations, tally.retries = trial.iterations, trial.retries
            found = [c._replace(verdicts=problem.certify(self._controller(problem, c.values), c.evidences))
                     for c in trial.candidates if self._kept(c.verdicts)]
            if found:
                best = min(found, key=lambda c: (self._violation(c.verdicts, violated), c.objective))
                high = 1.0 + self._violation(best.verdicts, violated)
            else:
                low = probe
            probe = math.sqrt(low * high)
        return best

    @staticmethod
    def _relaxed(spec, factor: float):
        """``spec`` with its limit relaxed by ``factor ≥ 1``: met exactly when its normalized value ≤ ``factor``."""
        return replace(spec, limit=spec.limit / factor if spec.sense == "min" else spec.limit * factor)

    @staticmethod
    def _kept(verdicts, elastic: tuple[str, ...] = ()) -> bool:
        """Every hard verdict met but those of the ``elastic`` kinds (closed-loop stability is never elastic)."""
        return all(v.passed for v in verdicts if v.hard and v.kind not in elastic)

    @staticmethod
    def _violation(verdicts, kinds: tuple[str, ...]) -> float:
        """The worst certified violation ``normalized − 1`` of the hard verdicts of ``kinds`` (0 when all are met);
        a :data:`SAFETY` kind's counts :data:`SAFETY_WEIGHT` times."""
        return max((max(v.normalized - 1.0, 0.0) * (SAFETY_WEIGHT if v.kind in SAFETY else 1.0)
                    for v in verdicts if v.hard and v.kind in kinds), default=0.0)

    @staticmethod
    def _controller(problem: TuningProblem, values: np.ndarray):
        names = ParameterScaling.of(problem.controller, OWNER).names
        return problem.controller.with_values(dict(zip(names, map(float, values))))

    def _certified(self, problem: TuningProblem, values: np.ndarray) -> _Candidate:
        """A design no NLP produced, certified; its objective is the certified −(worst K_v) for the loop-gain
        objective, unknown (infinite) for the others."""
        evidences = problem.evidences(self._controller(problem, values))
        objective = (-min(e.analysis.K_v for e in evidences) if problem.objective.kind == "loop_gain" else math.inf)
        return _Candidate(objective, values, problem.certify(self._controller(problem, values), evidences), (),
                          evidences)

    @staticmethod
    def _at_bounds(problem: TuningProblem, values: np.ndarray) -> list[str]:
        """The tunable parameters at one of their bounds (to 1e-4 of the scaled range)."""
        scaling = ParameterScaling.of(problem.controller, OWNER)
        z, (low, high) = scaling.z(values), scaling.z_bounds
        found = []
        for j, k in enumerate(scaling.tunable):
            for bound, side, value in ((low[j], "lower", scaling.lower[j]), (high[j], "upper", scaling.upper[j])):
                if abs(z[j] - bound) <= 1e-4 * (high[j] - low[j]):
                    found.append(f"{scaling.names[k]} at its {side} bound {value:g}")
        return found

    def _compromise(self, problem: TuningProblem, candidate: _Candidate, keeps_margins: bool, tally: _Tally,
                    clock: float) -> TuningResult:
        """The infeasible result: the compromise, the conflicting specs and a message that says what it keeps."""
        verdicts = candidate.verdicts
        violated = _names(v for v in verdicts if v.hard and not v.passed)
        described = ", ".join(_described(v) for v in verdicts if v.hard and not v.passed)
        if keeps_margins:
            limited = _names(v for v in verdicts if v.hard and v.kind in SAFETY and v.passed
                             and v.normalized >= 1.0 - ACTIVE_TOLERANCE)
            bounds = self._at_bounds(problem, candidate.values)
            held = _names(v for v in verdicts if v.hard and v.kind in SAFETY) or ("closed-loop stability",)
            if limited or bounds:
                message = (f"infeasible: the hard specs cannot all be met; the best compromise keeps the stability "
                           f"margins ({', '.join(held)}) and violates {described}; at the edge, limited by "
                           f"{', '.join(limited + tuple(bounds))}")
            else:  # nothing holds it back: the specs may be feasible and the proxies too coarse to find the design
                message = (f"infeasible: no design meeting every hard spec was found; the best compromise keeps the "
                           f"stability margins ({', '.join(held)}) and violates {described}; no margin or parameter "
                           "bound is active there, so it may not be the edge (try other starts: tuner.multistart)")
        else:
            limited, bounds = (), []
            lost = _names(v for v in verdicts if v.hard and not v.passed
                          and (v.kind in SAFETY or v.kind == "closed_loop_stable"))
            stable = all(v.passed for v in verdicts if v.kind == "closed_loop_stable")
            message = (f"infeasible: no compromise keeps the stability margins ({', '.join(lost)}); the least-violating "
                       f"design {'is closed-loop stable but' if stable else 'is not even closed-loop stable and'} "
                       f"violates {described}")
        return TuningResult(
            success=False, message=message, values=dict(zip(ParameterScaling.of(problem.controller, OWNER).names,
                                                             map(float, candidate.values))),
            verdicts=verdicts, iterations=tally.iterations, wall_time_s=time.perf_counter() - clock,
            objective=self._reported_objective(problem, candidate.objective), active_constraints=candidate.active,
            conflicting=violated + tuple(n for n in limited if n not in violated), retries=tally.retries,
            stable_compromise=keeps_margins, limited_by=limited + tuple(bounds))


def _names(verdicts) -> tuple[str, ...]:
    """``kind @ scenario`` of each verdict, sorted, without repeats."""
    return tuple(sorted({f"{v.kind} @ {v.scenario}" for v in verdicts}))


def _described(verdict) -> str:
    """A violated verdict with its certified value and limit (closed-loop stability by name only)."""
    if verdict.kind == "closed_loop_stable":
        return f"closed-loop stability @ {verdict.scenario}"
    unit = f" {verdict.unit}" if verdict.unit else ""
    return f"{verdict.kind} @ {verdict.scenario} = {verdict.value:.4g}{unit} (limit {verdict.limit:.4g}{unit})"
