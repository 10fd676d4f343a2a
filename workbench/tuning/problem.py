"""Tuning problems, scenarios, objectives and results.

A :class:`TuningProblem` is a controller structure with bounded parameters, the plant scenarios it
must work on, and the specs; a tuner turns it into a :class:`TuningResult`, whose verdicts come
from the certified analysis of the final design, never from the optimiser's proxies.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import asdict, dataclass, field

import control
import numpy as np

from workbench.analysis.closed_loop import LoopAnalysis, analyse_loop, analyse_plant_loop
from workbench.analysis.references import Constant, Step
from workbench.analysis.simulation import TimeResponse, simulate
from workbench.controllers.servo_controller import ServoController
from workbench.errors import ParameterError
from workbench.plants.base import OperatingPoint
from workbench.plants.lti import lti_plant
from workbench.plants.servo import ValveControlledServo
from workbench.serialization import finite_json, restore_json
from workbench.specs.base import Evidence, Spec, Verdict


@dataclass(frozen=True)
class Scenario:
    """One plant condition the design must work in.

    Either a nonlinear servo at an operating point (linearized for the tuner, simulated for
    time-domain specs) or any python-control LTI plant with an input ``current`` and an output
    ``position`` (plus the measured signals the controller reads).

    Attributes
    ----------
    name : str
    servo : ValveControlledServo or None
    point : OperatingPoint or None
    plant : control.StateSpace or control.TransferFunction or None
        The LTI plant when there is no servo: a SISO system is taken as current → position
        (:func:`~workbench.plants.lti.lti_plant`).
    step : float
        Size of the certificate's nonlinear test step from the operating position, m.
    duration : float
        Length of that simulation, s.
    """

    name: str
    servo: ValveControlledServo | None = None
    point: OperatingPoint | None = None
    plant: control.StateSpace | None = None
    step: float = 1e-3
    duration: float = 1.0

    def __post_init__(self) -> None:
        if (self.servo is None) == (self.plant is None):
            raise ParameterError("scenario", self.name, "a servo with an operating point, or an LTI plant", "Scenario")
        if self.plant is not None:  # any control.TransferFunction or StateSpace, named or not
            object.__setattr__(self, "plant", lti_plant(self.plant))
        if self.servo is not None and self.point is None:
            raise ParameterError("point", None, "an operating point of the servo", "Scenario")

    @classmethod
    def at(cls, servo: ValveControlledServo, position: float, load_force: float = 0.0, name: str | None = None,
           step: float = 1e-3, duration: float = 1.0) -> Scenario:
        """The servo at rest at ``position`` holding ``load_force``."""
        label = f"x = {position:g} m" + (f", F_L = {load_force:g} N" if load_force else "")
        return cls(name=name or label, servo=servo,
                   point=servo.operating_point(position=position, load_force=load_force), step=step,
                   duration=duration)

    @functools.cached_property
    def _linear_plant(self) -> control.StateSpace:
        return self.plant if self.servo is None else self.servo.linearize(self.point)

    def linear_plant(self) -> control.StateSpace:
        """The continuous linear plant the tuner designs on (linearized once)."""
        return self._linear_plant

    def analyse(self, controller) -> LoopAnalysis:
        """Exact linear analysis of ``controller`` in this scenario, with the stabilised hydraulic mode."""
        if self.servo is None:
            return analyse_plant_loop(self.plant, controller)
        return analyse_loop(self.servo, controller, self.point)

    def evidence(self, controller, simulate_step: bool) -> Evidence:
        """The certificate: exact analysis (without the stabilised mode, which no spec reads), and the
        nonlinear test step when asked for."""
        analysis = analyse_plant_loop(self.linear_plant(), controller)
        if not simulate_step:
            return Evidence(analysis=analysis)
        if self.servo is None:  # an LTI plant is its own model: its step is the exact linear one
            return Evidence(analysis=analysis, response=linear_step(analysis, self.step, self.duration),
                            step=(0.0, self.step))
        start = float(self.point.state[0])
        load = float(self.point.input[1])
        response = simulate(self.servo, controller, Step(self.step, initial=start), self.duration,
                            load_force=Constant(load), initial=self.point)
        return Evidence(analysis=analysis, response=response, step=(start, start + self.step),
                        rated_current=self.servo.valve.rated_current)


#: samples of an LTI plant's certified step (a sampled loop's are its own samples)
LINEAR_STEP_SAMPLES = 2001


def linear_step(analysis: LoopAnalysis, size: float, duration: float) -> TimeResponse:
    """The closed loop's response to a reference step of ``size`` over ``duration`` s, exact for a linear plant
    (:func:`control.forced_response`), as a :class:`TimeResponse`: the plant's outputs and the controller's current."""
    system = analysis.loop.system
    dt = float(system.dt) if system.dt not in (None, 0, True) else 0.0
    times = np.arange(0.0, duration + dt / 2, dt) if dt else np.linspace(0.0, duration, LINEAR_STEP_SAMPLES)
    inputs = np.vstack([np.full(times.size, size), np.zeros(times.size)])
    response = control.forced_response(system, T=times, U=inputs)
    outputs = np.atleast_2d(response.outputs).T
    names = list(system.output_labels)
    current = outputs[:, names.index("current")]
    plant_outputs = [name for name in names if name != "current"]
    return TimeResponse(time=np.asarray(response.time), states=np.atleast_2d(response.states).T,
                        controller_states=np.zeros((times.size, 0)),
                        inputs=np.column_stack([current, np.zeros(times.size)]),
                        outputs=outputs[:, [names.index(name) for name in plant_outputs]],
                        reference=inputs[0], state_names=tuple(system.state_labels),
                        output_names=tuple(plant_outputs))


@dataclass(frozen=True)
class Objective:
    """What the tuner optimises once the hard specs hold.

    Attributes
    ----------
    kind : {"loop_gain", "tracking_error", "gains"}
        Maximise the worst-scenario loop gain K_v (the book's design goal); minimise the summed
        integral squared error of the linear unit-step responses (infinite horizon, by Parseval
        on the frequency response); or minimise the scaled parameter values (the gentlest
        design that meets the specs).
    horizon : float
        s, the step-response horizon reports and baselines use with ``tracking_error``.
    """

    kind: str = "loop_gain"
    horizon: float = 0.5

    KINDS = ("loop_gain", "tracking_error", "gains")

    def __post_init__(self) -> None:
        if self.kind not in self.KINDS:
            raise ParameterError("kind", self.kind, f"one of {self.KINDS}", "Objective")
        if not self.horizon > 0:
            raise ParameterError("horizon", self.horizon, "> 0 s", "Objective")


@dataclass(frozen=True)
class TuningProblem:
    """A controller structure, its scenarios and specs.

    Attributes
    ----------
    controller : ServoController
        Structure and start values; parameters with ``bounds`` are tuned, the rest stay fixed.
        A sampled controller is tuned on its continuous counterpart and certified as sampled.
    scenarios : tuple of Scenario
    specs : tuple of Spec
        Checked in every scenario.
    objective : Objective
    multistart : int
        Extra random starts inside the bounds (seeded by ``seed``).
    """

    controller: ServoController
    scenarios: tuple[Scenario, ...]
    specs: tuple[Spec, ...]
    objective: Objective = field(default_factory=Objective)
    multistart: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        owner = "TuningProblem"
        if not self.scenarios:
            raise ParameterError("scenarios", (), "at least one scenario", owner)
        if len({s.name for s in self.scenarios}) != len(self.scenarios):
            raise ParameterError("scenarios", [s.name for s in self.scenarios], "distinct scenario names", owner)
        if self.multistart < 0:
            raise ParameterError("multistart", self.multistart, ">= 0", owner)
        if self.controller.sampled:
            nyquist = math.pi / self.controller.sample_time
            for spec in self.specs:
                if spec.kind.startswith("bandwidth") and spec.limit >= nyquist:
                    raise ParameterError(f"specs[{spec.kind}].limit", spec.limit,
                                         f"below the Nyquist frequency {nyquist:.4g} rad/s of the sampled controller",
                                         owner)
        for parameter in self.controller.parameters:
            if parameter.tunable and not parameter.lower <= parameter.value <= parameter.upper:
                raise ParameterError(parameter.name, parameter.value,
                                     f"a start value inside its bounds [{parameter.lower:g}, {parameter.upper:g}]",
                                     owner)

    @property
    def needs_simulation(self) -> bool:
        return any(spec.needs_simulation for spec in self.specs)

    def evidences(self, controller) -> tuple[Evidence, ...]:
        """The certificate's evidence in every scenario (exact analysis, nonlinear step where needed)."""
        return tuple(scenario.evidence(controller, self.needs_simulation) for scenario in self.scenarios)

    def certify(self, controller, evidences: tuple[Evidence, ...] | None = None) -> tuple[Verdict, ...]:
        """Closed-loop stability and every spec in every scenario, measured on the exact analysis (and
        the nonlinear simulation for time-domain specs); ``evidences`` reuses an earlier analysis."""
        verdicts = []
        for scenario, evidence in zip(self.scenarios, evidences or self.evidences(controller)):
            stable = evidence.analysis.stable
            verdicts.append(Verdict("closed_loop_stable", float(stable), 1.0, "", True, stable,
                                    0.0 if stable else math.inf, scenario.name))
            verdicts.extend(spec.verdict(evidence, scenario.name) for spec in self.specs)
        return tuple(verdicts)


@dataclass(frozen=True)
class TuningResult:
    """The outcome of a tune: the design, its certified verdicts and the solver's account.

    Attributes
    ----------
    success : bool
        Every hard spec certified met in every scenario.
    message : str
    values : dict
        Tuned parameter values by qualified name (SI).
    verdicts : tuple of Verdict
        Certified, per scenario and spec.
    iterations : int
        IPOPT iterations over all solves.
    wall_time_s : float
    objective : float
        The objective's value at the solution (K_v for ``loop_gain``, 1/s).
    active_constraints : tuple of str
        Specs whose proxy was active at the solution: within 5 % of its limit (normalized,
        :data:`~workbench.tuning.casadi_tuner.ACTIVE_TOLERANCE`).
    conflicting : tuple of str
        For an infeasible problem: the hard specs that could not all be met together (``kind @ scenario``):
        those the compromise violates, then the margin specs in :attr:`limited_by`.
    retries : int
        Certificate-driven re-solves (tightened proxies, refined frequencies).
    stable_compromise : bool
        The design's certificate shows closed-loop stability and every hard stability-margin spec met in
        every scenario. False only for an infeasible problem where no certified design kept them: the values
        are then the least-violating design's.
    limited_by : tuple of str
        For an infeasible problem's stable compromise: what holds it at the edge, the hard margin specs
        certified within 5 % of their limits (normalized, :data:`~workbench.tuning.casadi_tuner.ACTIVE_TOLERANCE`)
        and the tunable parameters at a bound. Empty when nothing is active.
    """

    success: bool
    message: str
    values: dict
    verdicts: tuple[Verdict, ...]
    iterations: int
    wall_time_s: float
    objective: float
    active_constraints: tuple[str, ...] = ()
    conflicting: tuple[str, ...] = ()
    retries: int = 0
    stable_compromise: bool = True
    limited_by: tuple[str, ...] = ()

    def worst(self, kind: str) -> Verdict:
        """The worst-scenario verdict of one spec kind (largest normalized value)."""
        return max((v for v in self.verdicts if v.kind == kind), key=lambda v: v.normalized)

    def requested_vs_achieved(self) -> list[dict]:
        """Rows {kind, scenario, requested, achieved, unit, hard, passed} for reports."""
        return [{"kind": v.kind, "scenario": v.scenario, "requested": v.limit, "achieved": v.value, "unit": v.unit,
                 "hard": v.hard, "passed": v.passed} for v in self.verdicts]

    def to_json(self) -> str:
        """JSON text (non-finite numbers as strings "inf", "-inf", "nan")."""
        return json.dumps(finite_json(asdict(self)), indent=2)

    @classmethod
    def from_json(cls, text: str) -> TuningResult:
        data = restore_json(json.loads(text))
        data["verdicts"] = tuple(Verdict(**v) for v in data["verdicts"])
        for name in ("active_constraints", "conflicting", "limited_by"):
            data[name] = tuple(data[name])
        return cls(**data)
