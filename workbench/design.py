"""Design files: TOML in, typed objects out; every string is converted to SI here and nowhere else.

A design names the plant (or the Appendix-1 sizing requirements that produce it), the
controller structure with fixed or bounded parameters, the specs, the scenarios, the tuner
options, and optionally published values to compare against. Unknown keys or kinds, wrong
dimensions and missing values raise :class:`~workbench.errors.DesignFileError` naming the
file, the key path and the valid choices. No code is executed from a design file.

See ``designs/rydberg_appendix1.toml`` for a complete example.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from workbench import controllers, plants, specs
from workbench.analysis.closed_loop import loop_points
from workbench.errors import DesignFileError, ParameterError, WorkbenchError, closest, did_you_mean, shown
from workbench.plants import sanity
from workbench.plants.lti import lti_plant
from workbench.plants.sanity import check_servo
from workbench.sizing import (
    PositionServoRequirements,
    PositionServoSizing,
    size_position_servo,
)
from workbench.tuning.distributions import KINDS, Distribution
from workbench.tuning.problem import Objective, Scenario, TuningProblem
from workbench.units import UnitError, check_unit, to_si

#: SI unit of every numeric field a design file may set, per class
UNITS = {
    plants.FourWayValve: {"rated_flow": "m^3/s", "rated_current": "A", "rated_pressure_drop": "Pa",
                          "centre_leakage": "m^5/(N*s)", "current_limit": "A", "spool_stroke": "m",
                          "underlap_ratio": "", "pressure_width": "Pa", "spool_width": ""},
    plants.StaticValve: {},
    plants.FirstOrderValve: {"bandwidth": "rad/s"},
    plants.SecondOrderValve: {"natural_frequency": "rad/s", "damping": ""},
    plants.SymmetricCylinder: {"piston_area": "m^2", "stroke": "m", "line_volume": "m^3",
                               "internal_leakage": "m^5/(N*s)", "external_leakage": "m^5/(N*s)"},
    plants.AsymmetricCylinder: {"piston_area": "m^2", "area_ratio": "", "stroke": "m", "line_volume_a": "m^3",
                                "line_volume_b": "m^3", "internal_leakage": "m^5/(N*s)",
                                "external_leakage": "m^5/(N*s)"},
    plants.RotaryActuator: {"displacement": "m^3/rad", "chamber_volume": "m^3", "internal_leakage": "m^5/(N*s)",
                            "external_leakage": "m^5/(N*s)"},
    plants.MassLoad: {"mass": "kg", "viscous_damping": "N*s/m", "coulomb_friction": "N", "stribeck_friction": "N",
                      "stribeck_velocity": "m/s", "friction_velocity": "m/s"},
    plants.Fluid: {"bulk_modulus": "Pa", "density": "kg/m^3", "dynamic_viscosity": "Pa*s"},
    PositionServoRequirements: {
        "max_load_force": "N", "moving_mass": "kg", "max_velocity": "m/s", "supply_pressure": "Pa",
        "bulk_modulus": "Pa", "stroke": "m", "bandwidth": "rad/s", "rated_current": "A", "transducer_gain": "V/m",
        "amplitude_margin_db": "dB", "rated_valve_drop": "Pa", "load_pressure_ratio": "", "viscous_damping": "N*s/m",
        "centre_leakage": "m^5/(N*s)", "stiffness_load_force": "N", "allowed_position_error": "m",
        "threshold_error": "m"},
    controllers.PID: {"kp": "A/m", "ki": "A/(m*s)", "kd": "A*s/m", "derivative_filter_time": "s",
                      "setpoint_weight": "", "derivative_weight": ""},
    controllers.VelocityFeedForward: {"gain": "A*s/m", "filter_bandwidth": "rad/s"},
    controllers.AccelerationFeedForward: {"gain": "A*s^2/m", "filter_bandwidth": "rad/s"},
    controllers.VelocityFeedback: {"gain": "A*s/m"},
    controllers.AccelerationFeedback: {"gain": "A*s^2/m"},
    controllers.PressureFeedback: {"gain": "A/Pa", "high_pass_time": "s"},
    controllers.PreFilter: {"bandwidth": "rad/s", "damping": ""},
}
UNITS[plants.ThreeWayValve] = UNITS[plants.FourWayValve]
#: the servo's own fields (read by the [plant] loader apart, its parts through UNITS above)
UNITS[plants.ValveControlledServo] = {"supply_pressure": "Pa", "transducer_gain": "V/m", "amplifier_gain": "A/V"}


def parameter_units(obj, path: str = "") -> dict[str, str]:
    """``{"valve.rated_flow": "m^3/s", ...}``: the SI unit of every parameter of ``obj`` (a servo or a part) that
    :data:`UNITS` knows, by its path."""
    units = {}
    for field in dataclasses.fields(obj):
        value, key = getattr(obj, field.name), f"{path}.{field.name}" if path else field.name
        if dataclasses.is_dataclass(value):
            units.update(parameter_units(value, key))
        elif field.name in UNITS.get(type(obj), {}):
            units[key] = UNITS[type(obj)][field.name]
    return units

VALVES = {"four_way": plants.FourWayValve, "three_way": plants.ThreeWayValve}
DYNAMICS = {"static": plants.StaticValve, "first_order": plants.FirstOrderValve,
            "second_order": plants.SecondOrderValve}
ACTUATORS = {"symmetric_cylinder": plants.SymmetricCylinder, "asymmetric_cylinder": plants.AsymmetricCylinder,
             "rotary": plants.RotaryActuator}
FEEDFORWARDS = {"velocity": controllers.VelocityFeedForward, "acceleration": controllers.AccelerationFeedForward}
FEEDBACKS = {"velocity": controllers.VelocityFeedback, "acceleration": controllers.AccelerationFeedback,
             "pressure": controllers.PressureFeedback}
#: extra (non-limit) fields of the specs that have them, with units
SPEC_FIELDS = {"dynamic_compliance": {"band": "rad/s"}, "damping": {"frequency_limit": "rad/s"},
               "velocity_error": {"velocity": "m/s"}, "overshoot": {"horizon": "s"},
               "static_stiffness": {"omega_min": "rad/s", "omega_max": "rad/s"}}
#: spec fields given as text: the loop-breaking point of a margin, the channel of a bandwidth
TEXT_FIELDS = {"at", "channel"}
#: spec fields given as [low, high]
PAIR_FIELDS = {"band"}
MISSING = object()

#: upper limits of the sizes and counts a design file sets; a breach is a DesignFileError stating the range
MAX_FILE_BYTES = 1_000_000    # the shipped designs have about 5 kB
MAX_NESTING = 10              # the schema nests 5 levels (controller.feedbacks[0].gain.bounds)
MAX_NAME = 100                # characters of design.name, which names the report folder
MAX_TEXT = 10_000             # characters of any other string
MAX_TABLES = 20               # entries of an array of tables without a limit of its own (feedbacks, feedforward)
MAX_SPECS = 50
MAX_PUBLISHED = 200
MAX_POSITIONS = 20            # operating positions; every one is a scenario of the tuner's NLP
MAX_MULTISTART = 50           # extra tuner starts, each up to max_retries + 1 NLP solves
MAX_RETRIES = 20
MAX_TUNER_WORK = 120          # NLP solves × operating positions of a tune (about 0.3 s each), see _check_work
MAX_DRAW_EVALUATIONS = 250    # certified Monte Carlo draws × operating positions (about 90 ms each)
MAX_SEED = 2**32 - 1          # numpy's legacy seed range
MAX_DURATION = 600.0          # s of a simulated scenario step or comparison case
MAX_SAMPLES = 100_000         # samples of one sampled simulation (duration / sample time)
MAX_CONTENDERS = 8
MAX_MODEL_ERRORS = 16
MAX_HORIZON = 200             # MPC prediction steps
MAX_SUBSTEPS = 50             # nonlinear MPC integration steps per sample
MAX_MPC_STEPS = 20_000        # MPC solves in one comparison case (duration / sample time)
#: work of one MPC over a whole comparison (steps × solve size, see _check_mpc_work), measured at about 0.2 ms a
#: unit for the NMPC and 1 µs for the linear MPC; the shipped acceleration-feedback design uses 200 000 and 2.5e6
#: (about 45 s and 4 s)
MAX_MPC_WORK = {"linear_mpc": 25e6, "nonlinear_mpc": 250_000}
#: comparison cases of continuous controllers are reported on a 1 ms grid (workbench.analysis.comparison)
COMPARISON_GRID = 1e-3


@dataclass(frozen=True)
class PublishedValue:
    """A number printed in the source, to compare with the computed one.

    ``quantity`` is a sizing symbol (``"K_sa"``) or a results path (``"loop.K_v"``,
    ``"plant.characteristics.omega_h"``); ``value`` is SI; ``tolerance`` is relative.
    """

    quantity: str
    value: float
    unit: str = ""
    tolerance: float = 0.01
    note: str = ""


@dataclass(frozen=True)
class TunerSettings:
    """``enabled`` false means the design is analysed with its given gains."""

    enabled: bool = True
    objective: str = "loop_gain"
    multistart: int = 0
    seed: int = 0
    max_retries: int = 4


@dataclass(frozen=True)
class MonteCarloSettings:
    """Random plant draws for the robustness check of the final design (uniform ranges, SI).

    ``required_pass_rate`` of the ``draws`` must pass every hard spec for the design to pass. With
    ``robust`` the tuner also designs against ``training_draws`` other draws (the sampled worst case,
    see :func:`workbench.run.robust_tune`), and the check runs on the fresh ``draws``.
    """

    draws: int = 50
    seed: int = 0
    bulk_modulus: tuple[float, float] | None = None
    mass: tuple[float, float] | None = None
    centre_leakage: tuple[float, float] | None = None
    required_pass_rate: float = 1.0
    robust: bool = False
    training_draws: int = 20
    distributions: tuple = ()
    """Spreads of any servo parameters (``[monte_carlo.parameters]``, :class:`~workbench.tuning.distributions.Distribution`)."""

    PARAMETERS = ("bulk_modulus", "mass", "centre_leakage")
    #: the servo path of each of :data:`PARAMETERS`
    PATHS = {"bulk_modulus": "fluid.bulk_modulus", "mass": "load.mass", "centre_leakage": "valve.centre_leakage"}
    #: the largest counts a design file may ask for at one position (see MAX_DRAW_EVALUATIONS)
    MAX_DRAWS = MAX_DRAW_EVALUATIONS
    MAX_TRAINING_DRAWS = 35


#: [[comparison.controllers]] kinds: their scalar keys with units (pairs and integers are read apart)
CONTENDER_KEYS = {
    "backstepping_sliding_mode": {"k1": "1/s", "k2": "1/s", "k3": "1/s", "switching_gain": "N/s",
                                  "boundary_layer": "N", "load_adaptation": "N/m"},
    "adaptive_backstepping_sliding_mode": {"k1": "1/s", "k2": "1/s", "k3": "1/s", "switching_gain": "N/s",
                                           "boundary_layer": "N", "load_adaptation": "N/m",
                                           "bulk_modulus_adaptation": "1/N^2", "leakage_adaptation": "1/N^2"},
    "linear_mpc": {"sample_time": "s", "position_weight": "", "current_weight": "", "current_rate_weight": "",
                   "disturbance_gain": ""},
    "nonlinear_mpc": {"sample_time": "s", "position_weight": "", "current_weight": "", "current_rate_weight": ""},
}


#: the class whose fields each kind's keys are
CONTENDER_CLASSES = {"backstepping_sliding_mode": controllers.BacksteppingSlidingMode,
                     "adaptive_backstepping_sliding_mode": controllers.AdaptiveBacksteppingSlidingMode,
                     "linear_mpc": controllers.MPCSettings, "nonlinear_mpc": controllers.NMPCSettings}


@dataclass(frozen=True)
class ContenderSettings:
    """One controller of a ``[comparison]``: its kind, label and settings in SI (see :data:`CONTENDER_KEYS`)."""

    kind: str
    name: str
    values: dict


@dataclass(frozen=True)
class ComparisonSettings:
    """``[comparison]``: the cases (SI; ``None`` leaves a case out) and the controllers set against the design's.

    ``sine`` is (amplitude m, frequency Hz, duration s); ``trapezoid`` (distance m, velocity m/s,
    acceleration m/s², corner smoothing s, duration s); ``load_step`` (force N, time s, duration s).
    ``model_errors`` are (bulk modulus, leakage) factors of the plant over the controllers' model: the
    first motion case is run again on each such plant.
    """

    sine: tuple[float, float, float] | None
    trapezoid: tuple[float, float, float, float, float] | None
    load_step: tuple[float, float, float] | None
    controllers: tuple[ContenderSettings, ...]
    model_errors: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Design:
    """A parsed design file (or the same objects built by a design script)."""

    name: str
    title: str
    description: str
    source: str
    sha256: str
    servo: plants.ValveControlledServo
    sizing: PositionServoSizing | None
    controller: controllers.ServoController
    specs: tuple[specs.Spec, ...]
    positions: tuple[float, ...]
    load_force: float = 0.0
    step: float = 1e-3
    duration: float = 1.0
    tuner: TunerSettings = TunerSettings()
    monte_carlo: MonteCarloSettings | None = None
    published: tuple[PublishedValue, ...] = ()
    comparison: ComparisonSettings | None = None
    warnings: tuple[str, ...] = ()
    lti: object = None
    """The plant as an LTI system (``[plant] kind = "lti"``: current → position), with ``servo`` None."""

    def scenarios(self) -> tuple[Scenario, ...]:
        """One scenario per operating position (raises DesignFileError for an impossible operating point); an LTI
        plant's one scenario."""
        if self.lti is not None:
            return (Scenario(name="LTI plant", plant=self.lti, step=self.step, duration=self.duration),)
        result = []
        for k, position in enumerate(self.positions):
            try:
                result.append(Scenario.at(self.servo, position, self.load_force, step=self.step,
                                          duration=self.duration))
            except WorkbenchError as error:
                raise DesignFileError(f"{self.source}: scenarios.positions[{k}] = {position:g} m: {error}") from error
        return tuple(result)

    def problem(self) -> TuningProblem:
        """The tuning problem of this design."""
        try:
            return TuningProblem(controller=self.controller, scenarios=self.scenarios(), specs=self.specs,
                                 objective=Objective(kind=self.tuner.objective), multistart=self.tuner.multistart,
                                 seed=self.tuner.seed)
        except DesignFileError:
            raise
        except WorkbenchError as error:
            raise DesignFileError(f"{self.source}: {error}") from error


#: design-file keys accepted in a second spelling (American beside the British of the textbook), → the key read
KEY_ALIASES = {"center_leakage": "centre_leakage"}


def choice_error(value, choices, what: str = "one of") -> str:
    """``"'gain_margins' is not valid; did you mean 'gain_margin'? (valid: [...])"``, or without a close choice
    ``"'happiness' is not one of [...]"`` (``what`` names the set: ``"a loop-breaking point of this controller"``)."""
    valid = sorted(choices)
    suggestion = did_you_mean(value, valid)
    if suggestion:
        return f"{shown(value)} is not {'valid' if what == 'one of' else what}{suggestion} (valid: {valid})"
    return f"{shown(value)} is not {what} {valid}" if what == "one of" else f"{shown(value)} is not {what}; valid: {valid}"


class _Table:
    """A TOML table being read: remembers its key path, which keys were used and which are expected.

    ``bare`` (shared by every table of one file) records the numbers given without a unit in a dimensional field,
    by key path: bare numbers are SI, and a physically absurd one is the first suspect of a refusal.
    """

    def __init__(self, data, path: str, source: str, bare: dict | None = None):
        if not isinstance(data, dict):
            raise DesignFileError(f"{source}: {path or 'the file'} must be a table, got {type(data).__name__}")
        self.written: dict[str, str] = {}  # a key read under its other spelling → the spelling the file used
        for alias, name in KEY_ALIASES.items():
            if alias in data:
                if name in data:
                    raise DesignFileError(f"{source}: {f'{path}.' if path else ''}{alias}: give {alias} or {name}, "
                                          "not both (they are one key, spelt two ways)")
                data = {name if key == alias else key: value for key, value in data.items()}
                self.written[name] = alias
        self.data, self.path, self.source, self.used = data, path, source, set()
        self.expected: set[str] = set()  # valid keys not read yet: never suggested for a missing one
        self.bare = {} if bare is None else bare

    def key(self, name: str) -> str:
        name = self.written.get(name, name)
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> DesignFileError:
        return DesignFileError(f"{self.source}: {self.key(name)}: {message}")

    def has(self, name: str) -> bool:
        return name in self.data

    def expect(self, names) -> None:
        """Declare valid keys before reading them (a missing required key is then not taken for their misspelling)."""
        self.expected.update(names)

    def raw(self, name: str, default=MISSING):
        self.used.add(name)
        if name not in self.data:
            if default is MISSING:
                raise self.error(name, f"is required{self.misspelt(name)}")
            return default
        return self.data[name]

    def misspelt(self, name: str) -> str:
        """``"; the table has 'suply_pressure': did you mean 'supply_pressure'?"`` for an unknown key close to ``name``."""
        match = closest(name, [key for key in self.data if key not in self.used | self.expected], cutoff=0.5)
        return "" if match is None else f"; the table has {shown(match)}: did you mean {name!r}?"

    def _note_bare(self, name: str, value, unit: str) -> None:
        if not isinstance(value, bool) and isinstance(value, (int, float)) and unit not in ("", "dB", "deg", "rad"):
            self.bare[self.key(name)] = (value, unit)

    def number(self, name: str, unit: str, default=MISSING):
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        try:
            result = to_si(value, unit)
        except UnitError as error:
            raise self.error(name, f"{error} (expected {unit or 'a dimensionless number'})") from error
        self._note_bare(name, value, unit)
        return result

    def text(self, name: str, choices=None, default=MISSING, maximum: int = MAX_TEXT) -> str:
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {type(value).__name__} {shown(value)}")
        if choices is not None and value not in choices:
            raise self.error(name, choice_error(value, choices))
        if len(value) > maximum:
            raise self.error(name, f"is {len(value)} characters long; at most {maximum}")
        return value

    def flag(self, name: str, default: bool) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {shown(value)}")
        return value

    def integer(self, name: str, default: int, minimum: int = 0, maximum: int = MAX_SEED) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
            raise self.error(name, f"must be an integer in [{minimum}, {maximum}], got {shown(value)}")
        return value

    def pair(self, name: str, unit: str, default=MISSING):
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        if not isinstance(value, list) or len(value) != 2:
            raise self.error(name, f"must be a [low, high] pair, got {shown(value)}")
        try:
            return to_si(value[0], unit), to_si(value[1], unit)
        except UnitError as error:
            raise self.error(name, f"{error} (expected {unit})") from error

    def table(self, name: str, default=MISSING) -> _Table | None:
        if name not in self.data and default is None:
            self.used.add(name)
            return None
        return _Table(self.raw(name, default), self.key(name), self.source, self.bare)

    def tables(self, name: str, maximum: int = MAX_TABLES) -> list[_Table]:
        value = self.raw(name, [])
        if not isinstance(value, list):
            raise self.error(name, f"must be an array of tables ([[{self.key(name)}]]), got {type(value).__name__}")
        if len(value) > maximum:
            raise self.error(name, f"has {len(value)} entries; at most {maximum}")
        return [_Table(item, f"{self.key(name)}[{k}]", self.source, self.bare) for k, item in enumerate(value)]

    def done(self, valid=None) -> None:
        """Refuse the keys that were not read (``valid``: the table's keys, if not exactly those read)."""
        valid = sorted(self.used if valid is None else valid)
        unknown = sorted(key for key in self.data if key not in valid)
        if unknown:
            where = f"in [{self.path}]" if self.path else "at the top level"
            match = closest(unknown[0], valid)
            name = (f"unknown key {shown(self.key(unknown[0]))}" if unknown[0].strip()
                    else f"an empty key name {shown(unknown[0])} {where}")
            if match is None:
                raise DesignFileError(f"{self.source}: {name}; valid keys here: {valid}")
            raise DesignFileError(f"{self.source}: {name}; did you mean {shown(self.key(match))}? "
                                  f"(valid keys here: {valid})")


def _build(cls, table: _Table, skip=(), **fixed):
    """An instance of the dataclass ``cls`` from the table, reading every field of :data:`UNITS`; the fields of
    :data:`WRITTEN_RANGES` are judged as written before ``cls`` checks them against each other."""
    values = dict(fixed)
    table.expect(UNITS[cls])
    for field in dataclasses.fields(cls):
        if field.name in values or field.name in skip or field.name not in UNITS[cls]:
            continue
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        value = table.number(field.name, UNITS[cls][field.name], MISSING if required else None)
        if value is not None:
            values[field.name] = value
    table.done()
    for name, limits in WRITTEN_RANGES.get(cls, {}).items():
        if name in values and name in table.data:
            _check_written(table, name, values[name], limits)
    return _construct(cls, table, values)


#: fields with a universal physical range (:mod:`workbench.plants.sanity`), judged as the user wrote them before any
#: check that combines them with other keys (a valve drop below the supply pressure) or derives a quantity from them
#: (the sizing, ωh): the refusal names the key that was written, not the first derived quantity that trips on it
WRITTEN_RANGES = {
    PositionServoRequirements: {"supply_pressure": sanity.SUPPLY_PRESSURE, "bulk_modulus": sanity.BULK_MODULUS},
    plants.ValveControlledServo: {"supply_pressure": sanity.SUPPLY_PRESSURE},
    plants.Fluid: {"bulk_modulus": sanity.BULK_MODULUS},
    plants.FourWayValve: {"rated_flow": sanity.RATED_FLOW},
    plants.ThreeWayValve: {"rated_flow": sanity.RATED_FLOW},
    plants.FirstOrderValve: {"bandwidth": sanity.VALVE_BANDWIDTH},
    plants.SecondOrderValve: {"natural_frequency": sanity.VALVE_BANDWIDTH},
}
#: the units a bare number (SI) may have been meant in, tried for the "did you mean" of a key with a range
MEANT_UNITS = {"Pa": ("bar", "MPa", "kPa", "GPa", "psi"), "m^3/s": ("L/min", "L/s", "cm^3/s", "gal/min"),
               "rad/s": ("Hz",)}


def _check_written(table: _Table, name: str, value: float, limits: sanity.Range) -> None:
    """Refuse a value outside ``limits.refused`` under its own key (values <= 0 are left to the model's own check)."""
    low, high = limits.refused
    if not value > 0 or low <= value <= high:
        return
    key, unit = table.key(name), f" {limits.unit}" if limits.unit else ""
    word = limits.too_low if value < low else "outside physical sense"
    raise DesignFileError(f"{table.source}: {key} = {value:.4g}{unit} is {word} (expected {low:.3g} to {high:.3g}"
                          f"{unit}: {limits.why}){_bare_hint(table.bare, key, limits)}")


def _written(value) -> str:
    """A number as a TOML file would show it."""
    return repr(value)


def _bare_hint(bare: dict, key: str, limits: sanity.Range | None = None) -> str:
    """``'; bare numbers are SI: 210 is 210 Pa; did you mean "210 bar"?'`` if ``key`` was a bare number (the unit is
    guessed from :data:`MEANT_UNITS` where ``limits`` give a usual range to land in), else ``""``."""
    if key not in bare:
        return ""
    value, unit = bare[key]
    hint = f"; bare numbers are SI: {_written(value)} is {_written(value)} {unit}"
    meant = _meant_unit(value, unit, limits)
    return hint + (f'; did you mean "{_written(value)} {meant}"?' if meant else "")


def _meant_unit(value, unit: str, limits: sanity.Range | None) -> str | None:
    """The unit of :data:`MEANT_UNITS` that puts ``value`` closest to the middle of the usual range, if any does."""
    if limits is None or not value > 0:
        return None
    low, high = limits.usual
    best, distance = None, math.inf
    for meant in MEANT_UNITS.get(unit, ()):
        try:
            si = to_si(f"{_written(value)} {meant}", unit)
        except UnitError:
            continue
        if low <= si <= high:
            off = abs(math.log(si) - (math.log(low) + math.log(high)) / 2) if low > 0 else 0.0
            if off < distance:
                best, distance = meant, off
    return best


def _suspects(bare: dict, section: str, exclude: str = "") -> str:
    """``"; bare numbers are SI: requirements.stroke = 1000 is 1000 m"`` for the bare numbers of ``section``."""
    listed = [f"{key} = {_written(value)} is {_written(value)} {unit}" for key, (value, unit) in bare.items()
              if key.split(".")[0].split("[")[0] == section and key != exclude]
    return f"; bare numbers are SI: {', '.join(listed[:3])}{' ...' if len(listed) > 3 else ''}" if listed else ""


def _construct(cls, table: _Table, values: dict):
    """``cls(**values)``; a refused parameter that is a key of ``table`` is named by its key path."""
    section = table.path.split(".")[0].split("[")[0]
    try:
        return cls(**values)
    except ParameterError as error:
        if error.name not in table.data:
            raise DesignFileError(f"{table.source}: {table.path}: {error}{_suspects(table.bare, section)}") from error
        key = table.key(error.name)
        hint = _bare_hint(table.bare, key) or _suspects(table.bare, section, exclude=key)
        raise DesignFileError(f"{table.source}: {key} = {shown(error.value)} is invalid: must be "
                              f"{error.valid} ({error.owner or cls.__name__}){hint}") from error
    except WorkbenchError as error:
        raise DesignFileError(f"{table.source}: {table.path}: {error}{_suspects(table.bare, section)}") from error


def _kind(table: _Table, catalogue: dict):
    return catalogue[table.text("kind", catalogue)]


def _valve(table: _Table) -> plants.ServoValve:
    cls = _kind(table, VALVES)
    dynamics = table.table("dynamics", None)
    extra = {}
    if dynamics is not None:
        extra["dynamics"] = _build(_kind(dynamics, DYNAMICS), dynamics)
    return _build(cls, table, **extra)


def _plant(table: _Table) -> plants.ValveControlledServo:
    valve = _valve(table.table("valve"))
    actuator_table = table.table("actuator")
    actuator = _build(_kind(actuator_table, ACTUATORS), actuator_table)
    load = _build(plants.MassLoad, table.table("load"))
    fluid = _build(plants.Fluid, table.table("fluid"))
    values = {"valve": valve, "actuator": actuator, "load": load, "fluid": fluid,
              "supply_pressure": table.number("supply_pressure", "Pa"),
              "transducer_gain": table.number("transducer_gain", "V/m", 1.0)}
    table.done()
    for name, limits in WRITTEN_RANGES[plants.ValveControlledServo].items():
        _check_written(table, name, values[name], limits)
    return _construct(plants.ValveControlledServo, table, values)


def _sized_plant(table: _Table) -> tuple[plants.ValveControlledServo, PositionServoSizing]:
    dynamics = table.table("valve_dynamics", None)
    requirements = _build(PositionServoRequirements, table, skip=("valve_dynamics",))
    try:
        sizing = size_position_servo(requirements)
    except (WorkbenchError, ValueError, ArithmeticError) as error:
        raise DesignFileError(f"{table.source}: requirements: the sizing fails ({type(error).__name__}: {error}); "
                              f"check the magnitudes of the requirements{_suspects(table.bare, 'requirements')}"
                              ) from error
    servo = sizing.servo()
    if dynamics is not None:
        valve = dataclasses.replace(servo.valve, dynamics=_build(_kind(dynamics, DYNAMICS), dynamics))
        servo = dataclasses.replace(servo, valve=valve)
    return servo, sizing


def _element(cls, table: _Table):
    """A controller element: parameter fields accept a value or {value, bounds = [low, high]}."""
    values, bounds = {}, {}
    units = UNITS[cls]
    tunable = cls.parameter_units
    table.expect([*units, "name", "kind"])
    for field in dataclasses.fields(cls):
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        if required and not table.has(field.name):
            raise table.error(field.name, f"is required{table.misspelt(field.name)}")
    for name, unit in units.items():
        if not table.has(name):
            continue
        raw = table.data[name]
        if name in tunable and isinstance(raw, dict):
            inner = table.table(name)
            values[name] = inner.number("value", unit)
            if inner.has("bounds"):
                bounds[name] = low, high = inner.pair("bounds", unit)
                if low <= high and not low <= values[name] <= high:
                    raise inner.error("value", f"{values[name]:g} {unit} is outside its bounds [{low:g}, {high:g}] "
                                               f"{unit}: the tuner starts inside them")
            inner.done()
        else:
            values[name] = table.number(name, unit)
    if table.has("name"):
        values["name"] = table.text("name")
    table.raw("kind", None)
    table.done()
    return _construct(cls, table, {**values, "bounds": bounds})


def _controller(table: _Table) -> controllers.ServoController:
    pid = _element(controllers.PID, table.table("pid"))
    feedforward = tuple(_element(_kind(t, FEEDFORWARDS), t) for t in table.tables("feedforward"))
    feedbacks = tuple(_element(_kind(t, FEEDBACKS), t) for t in table.tables("feedbacks"))
    prefilter_table = table.table("prefilter", None)
    values = {"pid": pid, "feedforward": feedforward, "feedbacks": feedbacks,
              "prefilter": None if prefilter_table is None else _element(controllers.PreFilter, prefilter_table),
              "output_limits": table.pair("output_limits", "A", None),
              "anti_windup": table.text("anti_windup", controllers.servo_controller.ANTI_WINDUP, "clamping"),
              "tracking_time": table.number("tracking_time", "s", None),
              "sample_time": table.number("sample_time", "s", None),
              "discretization": table.text("discretization", controllers.servo_controller.DISCRETIZATIONS, "tustin")}
    table.done()
    return _construct(controllers.ServoController, table, values)


def _spec(table: _Table) -> specs.Spec:
    """A spec: its ``limit`` in the spec's unit and its extra fields; required exactly where the class has no default."""
    cls = specs.SPECS[table.text("kind", specs.SPECS)]
    units = {"limit": cls.unit, **SPEC_FIELDS.get(cls.kind, {})}
    table.expect([field.name for field in dataclasses.fields(cls)])
    values = {"hard": table.flag("hard", True)}
    for field in dataclasses.fields(cls):
        if field.name in TEXT_FIELDS:
            choices = specs.frequency.CHANNELS if field.name == "channel" else None
            values[field.name] = table.text(field.name, choices, field.default)
            continue
        if field.name not in units:
            continue
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        read = table.pair if field.name in PAIR_FIELDS else table.number
        value = read(field.name, units[field.name], MISSING if required else None)
        if value is not None:
            values[field.name] = value
    table.done()
    return _construct(cls, table, values)


def _check_loop_points(spec_list, controller, source: str) -> None:
    """Every margin spec's ``at`` names a loop-breaking point of the controller (or ``every``)."""
    points = [name for name, _ in loop_points(controller)]
    for k, spec in enumerate(spec_list):
        at = getattr(spec, "at", specs.frequency.EVERY)
        valid = [specs.frequency.EVERY, *points]
        if at not in valid:
            raise DesignFileError(f"{source}: specs[{k}].at: "
                                  f"{choice_error(at, valid, 'a loop-breaking point of this controller')}")


def _published(table: _Table) -> PublishedValue:
    unit = table.text("unit", default="")
    try:
        check_unit(unit)
    except UnitError as error:
        raise table.error("unit", str(error)) from error
    values = {"quantity": table.text("quantity"), "value": table.number("value", unit), "unit": unit,
              "tolerance": table.number("tolerance", "", 0.01), "note": table.text("note", default="")}
    table.done()
    if not values["tolerance"] > 0:
        raise table.error("tolerance", f"must be > 0, got {values['tolerance']!r}")
    return PublishedValue(**values)


def parse_design(data: dict, source: str = "<design>", sha256: str = "") -> Design:
    """Build a :class:`Design` from a parsed TOML document; ``source`` names it in errors."""
    root = _Table(data, "", source)
    misspelt = [key for key in data if key not in TOP_LEVEL and closest(key, TOP_LEVEL) is not None]
    if misspelt:  # a misspelt section: say so before its absence ("[requirements] or [plant]") is blamed
        root.done(TOP_LEVEL)
    header = root.table("design")
    name = header.text("name", maximum=MAX_NAME)
    if not name.replace("_", "").replace("-", "").isalnum():
        raise header.error("name", f"{name!r} must contain only letters, digits, '_' and '-' (it names the report folder)")
    title = header.text("title", default=name)
    description = header.text("description", default="")
    header.done()
    if root.has("requirements") == root.has("plant"):
        raise DesignFileError(f"{source}: give exactly one of [requirements] (Appendix-1 sizing) or [plant]")
    sizing = None
    if root.has("requirements"):
        servo, sizing = _sized_plant(root.table("requirements"))
    else:
        plant_table = root.table("plant")
        if plant_table.text("kind", PLANT_KINDS, "valve_controlled") == "lti":
            return _lti_design(root, plant_table, name, title, description, source, sha256)
        servo = _plant(plant_table)
    controller = _controller(root.table("controller"))
    spec_list = tuple(_spec(t) for t in root.tables("specs", MAX_SPECS))
    _check_loop_points(spec_list, controller, source)
    scenario = root.table("scenarios", {})
    low, high = servo.actuator.position_range
    middle = (low + high) / 2 if math.isfinite(high - low) else 0.0
    raw_positions = scenario.raw("positions", [middle])
    if not isinstance(raw_positions, list) or not 1 <= len(raw_positions) <= MAX_POSITIONS:
        raise scenario.error("positions", f"must be a list of 1 to {MAX_POSITIONS} positions, got {shown(raw_positions)}")
    positions = []
    for k, value in enumerate(raw_positions):
        try:
            positions.append(to_si(value, servo.actuator.position_unit))
        except UnitError as error:
            raise scenario.error(f"positions[{k}]", str(error)) from error
    design_values = {"load_force": scenario.number("load_force", "N", 0.0),
                     "step": scenario.number("step", servo.actuator.position_unit, 1e-3),
                     "duration": scenario.number("duration", "s", 1.0)}
    _check_scenario(scenario, servo, controller, positions, **design_values)
    scenario.done()
    tuner = _tuner(root.table("tuner", {}))
    monte_carlo_table = root.table("monte_carlo", None)
    monte_carlo = None if monte_carlo_table is None else _monte_carlo(monte_carlo_table, servo)
    _check_work(source, tuner, monte_carlo, len(positions))
    published = tuple(_published(t) for t in root.tables("published", MAX_PUBLISHED))
    comparison_table = root.table("comparison", None)
    comparison = None if comparison_table is None else _comparison(comparison_table, servo, controller, positions[0])
    root.done()
    warnings = _physical_sanity(servo, tuple(positions), design_values["load_force"], source,
                                "requirements" if sizing is not None else "plant", root.bare)
    return Design(name=name, title=title, description=description, source=source, sha256=sha256, servo=servo,
                  sizing=sizing, controller=controller, specs=spec_list, positions=tuple(positions),
                  tuner=tuner, monte_carlo=monte_carlo, published=published, comparison=comparison,
                  warnings=warnings, **design_values)


#: ``[plant] kind``: a valve-controlled cylinder (the default) or any LTI system
PLANT_KINDS = ("valve_controlled", "lti")
#: the highest order of an LTI plant a design file may give, and the largest magnitude of its poles and zeros, rad/s
MAX_LTI_ORDER = 40
MAX_LTI_FREQUENCY = 1e12
#: sections a design with an LTI plant may not have: they vary, size or simulate a hydraulic servo
SERVO_ONLY = ("monte_carlo", "comparison")
#: spec kinds that read what only a hydraulic servo has (an LTI plant is driven by the controller alone)
SERVO_SPECS = {"cavitation": "reads the chamber pressures", "static_stiffness": "needs a load-force input",
               "dynamic_compliance": "needs a load-force input"}


def _lti_design(root: _Table, plant_table: _Table, name: str, title: str, description: str, source: str,
                sha256: str) -> Design:
    """The rest of a design file whose ``[plant]`` is an LTI system: controller, specs, the step and its duration
    (no positions, load force, Monte Carlo or comparison: those are a hydraulic servo's)."""
    lti = _lti(plant_table)
    controller = _controller(root.table("controller"))
    measured = [signal for signal in controller.signals if signal != "reference" and signal not in lti.output_labels]
    if measured:
        raise root.error("controller", f"reads {measured}, which the LTI plant does not output (it outputs "
                                       f"{lti.output_labels}): an LTI plant's controller measures position only")
    spec_list = tuple(_spec(t) for t in root.tables("specs", MAX_SPECS))
    _check_loop_points(spec_list, controller, source)
    for k, spec in enumerate(spec_list):
        if spec.kind in SERVO_SPECS:
            raise root.error(f"specs[{k}].kind", f"{spec.kind} {SERVO_SPECS[spec.kind]}; an LTI plant has none")
    scenario = root.table("scenarios", {})
    for key in ("positions", "load_force"):
        if scenario.has(key):
            raise scenario.error(key, "an LTI plant has no operating positions or load force; give step and duration")
    design_values = {"step": scenario.number("step", "", 1.0), "duration": scenario.number("duration", "s", 10.0)}
    for key, value in design_values.items():
        if not 0 < value < math.inf or (key == "duration" and value > MAX_DURATION):
            raise scenario.error(key, f"must be > 0{f' and at most {MAX_DURATION:g} s' if key == 'duration' else ''}, "
                                      f"got {value:g}")
    scenario.done()
    for section in SERVO_ONLY:
        if root.has(section):
            raise root.error(section, f"[{section}] varies or simulates a hydraulic servo; an LTI plant has none")
    tuner = _tuner(root.table("tuner", {}))
    _check_work(source, tuner, None, 1)
    published = tuple(_published(t) for t in root.tables("published", MAX_PUBLISHED))
    root.done()
    return Design(name=name, title=title, description=description, source=source, sha256=sha256, servo=None,
                  sizing=None, controller=controller, specs=spec_list, positions=(0.0,), tuner=tuner,
                  published=published, lti=lti, **design_values)


def _coefficients(table: _Table, key: str, complex_ok: bool = False) -> list:
    """An array of finite numbers (or, with ``complex_ok``, ``[re, im]`` pairs) of at most MAX_LTI_ORDER + 1 entries."""
    values = table.raw(key)
    if not isinstance(values, list) or not values or len(values) > MAX_LTI_ORDER + 1:
        raise table.error(key, f"must be a list of 1 to {MAX_LTI_ORDER + 1} numbers, got {shown(values)}")
    result = []
    for k, value in enumerate(values):
        pair = complex_ok and isinstance(value, list) and len(value) == 2
        parts = value if pair else [value]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in parts):
            expected = "a finite number or a [re, im] pair" if complex_ok else "a finite number"
            raise table.error(f"{key}[{k}]", f"must be {expected}, got {shown(value)}")
        result.append(complex(parts[0], parts[1]) if pair else float(value))
    return result


def _lti(table: _Table):
    """``[plant] kind = "lti"``: ``numerator`` and ``denominator`` (highest power first), or ``zeros``, ``poles`` and
    ``gain``, or the matrices ``A``, ``B``, ``C``, ``D``; continuous, SISO, input current and output position."""
    forms = {"transfer function": ("numerator", "denominator"), "zeros and poles": ("zeros", "poles", "gain"),
             "state space": ("A", "B", "C", "D")}
    given = [form for form, keys in forms.items() if any(table.has(key) for key in keys)]
    if len(given) != 1:
        raise table.error("kind", 'an LTI plant needs exactly one of: numerator and denominator; zeros, poles and gain; '
                                  f"A, B, C and D (got {' and '.join(given) or 'none'})")
    try:
        if given == ["transfer function"]:
            numerator, denominator = _coefficients(table, "numerator"), _coefficients(table, "denominator")
            if denominator[0] == 0 or len(numerator) > len(denominator):
                raise table.error("denominator", "must have a non-zero leading coefficient and at least as many "
                                                 "coefficients as the numerator (a proper transfer function)")
            system = control.tf(numerator, denominator)
        elif given == ["zeros and poles"]:
            zeros = _coefficients(table, "zeros", True) if table.raw("zeros") != [] else []
            poles = _coefficients(table, "poles", True)
            gain = table.number("gain", "")
            if len(zeros) > len(poles):
                raise table.error("zeros", f"{len(zeros)} zeros for {len(poles)} poles: not a proper system")
            for key, roots in (("zeros", zeros), ("poles", poles)):
                if not np.allclose(np.sort_complex(np.conj(roots)), np.sort_complex(np.asarray(roots, complex))):
                    raise table.error(key, "complex values must come in conjugate pairs (a real system)")
            system = control.zpk(zeros, poles, gain)
        else:
            matrices = [np.atleast_2d(np.asarray(_matrix(table, key), dtype=float)) for key in ("A", "B", "C", "D")]
            system = control.ss(*matrices)
    except ValueError as error:
        raise table.error("kind", f"not an LTI system: {error}") from error
    table.done()
    where = {"transfer function": "denominator", "zeros and poles": "poles", "state space": "A"}[given[0]]
    try:
        plant = lti_plant(system)
    except WorkbenchError as error:
        raise table.error(where, str(error)) from error
    if plant.nstates > MAX_LTI_ORDER:
        raise table.error("kind", f"order {plant.nstates}; at most {MAX_LTI_ORDER}")
    with np.errstate(all="ignore"):
        roots = np.concatenate([plant.poles(), plant.zeros()])
    if not np.all(np.isfinite(roots)) or np.abs(roots).max(initial=0.0) > MAX_LTI_FREQUENCY:
        raise table.error(where, f"gives poles or zeros beyond {MAX_LTI_FREQUENCY:g} rad/s in magnitude (largest "
                                 f"{np.abs(roots).max(initial=0.0):.3g}): the coefficients span too many decades")
    return plant


def _matrix(table: _Table, key: str) -> list:
    """A matrix as rows of finite numbers (at most MAX_LTI_ORDER square)."""
    rows = table.raw(key)
    if not isinstance(rows, list) or not rows or len(rows) > MAX_LTI_ORDER or not all(
            isinstance(row, list) and row and len(row) <= MAX_LTI_ORDER and len(row) == len(rows[0])
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in row)
            for row in rows):
        raise table.error(key, f"must be a matrix: a list of equally long rows of finite numbers, at most "
                               f"{MAX_LTI_ORDER} × {MAX_LTI_ORDER}, got {shown(rows)}")
    return rows


#: the sections of a design file
TOP_LEVEL = ("design", "requirements", "plant", "controller", "specs", "scenarios", "tuner", "monte_carlo", "published",
             "comparison")
#: the [requirements] key of each servo parameter the sanity checks judge (a [plant] key is "plant." + the path)
REQUIREMENT_KEYS = {"fluid.bulk_modulus": "requirements.bulk_modulus",
                    "supply_pressure": "requirements.supply_pressure",
                    "valve.rated_flow": "requirements.max_velocity: the rated flow A_p·max_velocity",
                    "valve.dynamics.bandwidth": "requirements.valve_dynamics.bandwidth",
                    "valve.dynamics.natural_frequency": "requirements.valve_dynamics.natural_frequency"}


def _physical_sanity(servo, positions: tuple[float, ...], load_force: float, source: str,
                     section: str, bare: dict | None = None) -> tuple[str, ...]:
    """The warnings of :func:`workbench.plants.sanity.check_servo`; raises DesignFileError for the first refusal.
    A finding about a key given as a bare number says that bare numbers are SI; a refused derived quantity (ωh, δh,
    a position near an end stop) lists the section's bare numbers, its first suspects."""
    bare = bare or {}
    lines = []
    for finding in check_servo(servo, positions, load_force):
        derived = finding.position is not None
        if finding.subject == "position":
            key = f"scenarios.positions[{finding.position}]"
        elif derived:
            key = f"{section}: {finding.subject} at scenarios.positions[{finding.position}]"
        else:
            key = REQUIREMENT_KEYS[finding.subject] if section == "requirements" else f"plant.{finding.subject}"
        written = key.split(":")[0]
        hint = _bare_hint(bare, written) if written in bare else _suspects(bare, section) if finding.refused else ""
        if finding.refused:
            raise DesignFileError(f"{source}: {key} {finding.message}{hint}")
        lines.append(f"{key} {finding.message}{hint}")
    return tuple(lines)


def _check_scenario(table: _Table, servo, controller, positions: list[float], load_force: float, step: float,
                    duration: float) -> None:
    """The test step stays inside the stroke and is not zero; the simulation is at most :data:`MAX_DURATION`
    long and, for a sampled controller, at most :data:`MAX_SAMPLES` samples."""
    unit = servo.actuator.position_unit
    low, high = servo.actuator.position_range
    for k, position in enumerate(positions):
        if not low <= position <= high:
            raise table.error(f"positions[{k}]", f"{position:g} {unit} is outside the range [{low:g}, {high:g}] {unit}")
    if step == 0:
        raise table.error("step", f"must not be 0 {unit}: the certificate's nonlinear test step needs a size")
    for k, position in enumerate(positions):
        if not low <= position + step <= high:
            raise table.error("step", f"{step:g} {unit} from positions[{k}] = {position:g} {unit} leaves the range "
                                      f"[{low:g}, {high:g}] {unit}")
    if not 0 < duration <= MAX_DURATION:
        raise table.error("duration", f"must be in (0, {MAX_DURATION:g}] s, got {duration:g} s")
    if controller.sampled and duration / controller.sample_time > MAX_SAMPLES:
        raise table.error("duration", f"{duration:g} s is {duration / controller.sample_time:.3g} samples of "
                                      f"controller.sample_time = {controller.sample_time:g} s; at most {MAX_SAMPLES}")


def _tuner(table: _Table) -> TunerSettings:
    values = {"enabled": table.flag("enabled", True),
              "objective": table.text("objective", Objective.KINDS, "loop_gain"),
              "multistart": table.integer("multistart", 0, maximum=MAX_MULTISTART), "seed": table.integer("seed", 0),
              "max_retries": table.integer("max_retries", 4, maximum=MAX_RETRIES)}
    table.done()
    return TunerSettings(**values)


def _case(table: _Table | None, keys: tuple[tuple[str, str], ...]):
    """The SI values of one comparison case table, every key required and positive; ``None`` if absent."""
    if table is None:
        return None
    values = tuple(table.number(key, unit) for key, unit in keys)
    table.done()
    for (key, _), value in zip(keys, values):
        if not value > 0:
            raise table.error(key, f"must be > 0, got {value:g}")
    return values


def _contender(table: _Table) -> ContenderSettings:
    kind = table.text("kind", CONTENDER_KEYS)
    table.expect([*CONTENDER_KEYS[kind], *(field.name for field in dataclasses.fields(CONTENDER_CLASSES[kind]))])
    name = table.text("name", default=kind.replace("_", " "))
    values = {key: table.number(key, unit, None) for key, unit in CONTENDER_KEYS[kind].items()}
    if kind == "adaptive_backstepping_sliding_mode":
        values["bulk_modulus_range"] = table.pair("bulk_modulus_range", "Pa")
        values["leakage_range"] = table.pair("leakage_range", "", (0.5, 2.0))
    if kind.endswith("_mpc"):
        values["horizon"] = table.integer("horizon", 20, minimum=1, maximum=MAX_HORIZON)
        values["pressure_limits"] = table.pair("pressure_limits", "Pa", None)
        values["position_limits"] = table.pair("position_limits", "m", None)
        values["preview"] = table.flag("preview", False)
    if kind == "nonlinear_mpc":
        values["substeps"] = table.integer("substeps", 4, minimum=1, maximum=MAX_SUBSTEPS)
    if not kind.endswith("_mpc"):
        values["switching"] = table.text("switching", ("tanh", "saturation"), "tanh")
    table.done()
    for field in dataclasses.fields(CONTENDER_CLASSES[kind]):
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        if required and field.name in values and values[field.name] is None:
            raise table.error(field.name, "is required")
    return ContenderSettings(kind, name, {key: value for key, value in values.items() if value is not None})


def _comparison(table: _Table, servo, controller, position: float) -> ComparisonSettings:
    """``[comparison]``, its cases checked against the servo's stroke at ``position`` (the first scenario's) and
    against the sample times of the controllers that run them (:func:`_check_timing`)."""
    settings = ComparisonSettings(
        sine=_case(table.table("sine", None), (("amplitude", "m"), ("frequency", "Hz"), ("duration", "s"))),
        trapezoid=_case(table.table("trapezoid", None), (("distance", "m"), ("max_velocity", "m/s"),
                                                         ("max_acceleration", "m/s^2"), ("smoothing", "s"),
                                                         ("duration", "s"))),
        load_step=_case(table.table("load_step", None), (("force", "N"), ("time", "s"), ("duration", "s"))),
        controllers=tuple(_contender(t) for t in table.tables("controllers", MAX_CONTENDERS)))
    errors = table.raw("model_errors", [])
    low, high = MODEL_ERROR_RANGE
    if not isinstance(errors, list) or len(errors) > MAX_MODEL_ERRORS or not all(
            isinstance(e, list) and len(e) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                        and low <= v <= high for v in e) for e in errors):
        raise table.error("model_errors", f"must be a list of at most {MAX_MODEL_ERRORS} [bulk modulus factor, "
                                          f"leakage factor] pairs, each factor in [{low:g}, {high:g}], "
                                          f"got {shown(errors)}")
    settings = dataclasses.replace(settings, model_errors=tuple((float(bulk), float(leak)) for bulk, leak in errors))
    table.done()
    if (settings.sine, settings.trapezoid, settings.load_step) == (None, None, None):
        raise table.error("sine", "give at least one case: [comparison.sine], .trapezoid or .load_step")
    names = [c.name for c in settings.controllers]
    if len(set(names)) != len(names):
        raise table.error("controllers", f"names must be distinct, got {shown(names)}")
    _check_motion(table, settings, servo, position)
    _check_timing(table, settings, controller)
    return settings


#: factors a comparison's plant may be off the controllers' model by (beyond a factor 10 it is another plant)
MODEL_ERROR_RANGE = (0.1, 10.0)


def _check_motion(table: _Table, settings: ComparisonSettings, servo, position: float) -> None:
    """The sine and the trapezoid stay inside the stroke from ``position``, the trapezoid's move lasts at most
    :data:`MAX_DURATION` (it may outlast its case); the load step comes before the end."""
    low, high = servo.actuator.position_range
    travels = {"sine.amplitude": (settings.sine, (-1, 1)), "trapezoid.distance": (settings.trapezoid, (1,))}
    for key, (case, signs) in travels.items():
        if case is not None and not all(low <= position + sign * case[0] <= high for sign in signs):
            raise table.error(key, f"{case[0]:g} m from x = {position:g} m leaves the stroke [{low:g}, {high:g}] m")
    if settings.trapezoid is not None:
        distance, velocity, acceleration, smoothing, duration = settings.trapezoid
        if velocity > 0 and acceleration > 0:  # the profile itself refuses the others
            peak = min(velocity, math.sqrt(abs(distance) * acceleration))
            motion = abs(distance) / peak + peak / acceleration + smoothing
            if not motion <= MAX_DURATION:
                raise table.error("trapezoid.max_acceleration",
                                  f"{distance:g} m at {velocity:g} m/s and {acceleration:g} m/s^2 (corners {smoothing:g} "
                                  f"s) takes {motion:.3g} s; a move takes at most {MAX_DURATION:g} s: raise "
                                  "max_velocity or max_acceleration")
    if settings.load_step is not None and not settings.load_step[1] < settings.load_step[2]:
        raise table.error("load_step.time", f"{settings.load_step[1]:g} s must come before the case's duration "
                                            f"{settings.load_step[2]:g} s")


def _check_timing(table: _Table, settings: ComparisonSettings, controller) -> None:
    """Every case lasts at most :data:`MAX_DURATION`, :data:`MAX_MPC_STEPS` samples of each MPC and
    :data:`MAX_SAMPLES` of a sampled design controller, and at least one sample of each; the sine lies below the
    Nyquist frequency of every sampled controller and of the 1 ms grid continuous runs are reported on. (Bounds
    the work of a comparison: each MPC sample is one QP or NLP solve.)"""
    periods = {"the 1 ms report grid": (COMPARISON_GRID, MAX_SAMPLES)}
    if controller.sampled:
        periods["controller.sample_time"] = (controller.sample_time, MAX_SAMPLES)
    for k, contender in enumerate(settings.controllers):
        period = _mpc_period(contender)
        if contender.kind.endswith("_mpc") and period > 0:  # the controller itself refuses a period <= 0
            periods[f"controllers[{k}].sample_time"] = (period, MAX_MPC_STEPS)
    cases = {"sine": settings.sine, "trapezoid": settings.trapezoid, "load_step": settings.load_step}
    for name, case in cases.items():
        if case is None:
            continue
        duration = case[-1]
        if duration > MAX_DURATION:
            raise table.error(f"{name}.duration", f"must be at most {MAX_DURATION:g} s, got {duration:g} s")
        for label, (period, most) in periods.items():
            if not period <= duration <= most * period:
                raise table.error(f"{name}.duration", f"{duration:g} s is {duration / period:.3g} samples of {label} "
                                                      f"({period:g} s); give 1 to {most} samples")
    if settings.sine is not None:
        nyquist, label = min((0.5 / period, label) for label, (period, _) in periods.items())
        if not settings.sine[1] < nyquist:
            raise table.error("sine.frequency", f"{settings.sine[1]:g} Hz is not below the Nyquist frequency "
                                                f"{nyquist:g} Hz of {label}")
    _check_mpc_work(table, settings, cases)


def _mpc_period(contender: ContenderSettings) -> float:
    """An MPC's sample time, s (the controllers' defaults: 2 ms linear, 5 ms nonlinear)."""
    return contender.values.get("sample_time", 2e-3 if contender.kind == "linear_mpc" else 5e-3)


def _check_mpc_work(table: _Table, settings: ComparisonSettings, cases: dict) -> None:
    """Each MPC's solves over every case (the first motion case once more per model error), weighted by the size
    of one solve, stay within :data:`MAX_MPC_WORK`: steps × horizon² (a condensed QP) for ``linear_mpc``, steps ×
    horizon × substeps (multiple shooting) for ``nonlinear_mpc``."""
    durations = [case[-1] for case in cases.values() if case is not None]
    motion = next((case for name, case in cases.items() if name != "load_step" and case is not None), None)
    durations += [(motion or settings.load_step)[-1]] * len(settings.model_errors)
    for k, contender in enumerate(settings.controllers):
        if not contender.kind.endswith("_mpc"):
            continue
        values, period = contender.values, _mpc_period(contender)
        if not period > 0:
            continue  # the controller itself refuses it
        steps = sum(durations) / period
        horizon, linear = values["horizon"], contender.kind == "linear_mpc"
        size = horizon**2 if linear else horizon * values["substeps"]
        most = MAX_MPC_WORK[contender.kind]
        if steps * size > most:
            shape = f"horizon² = {horizon}²" if linear else f"horizon × substeps = {horizon} × {values['substeps']}"
            raise table.error(f"controllers[{k}]", f"{steps:.0f} MPC steps over the cases and model errors × {shape} "
                                                   f"is {steps * size:.3g}; at most {most:.3g} (shorten the cases, "
                                                   "lengthen sample_time or shrink the horizon)")


def _distributions(table: _Table | None, servo) -> tuple:
    """``[monte_carlo.parameters]``: ``"path" = { distribution = ..., ... }`` for any numeric servo parameter, each
    value read in the parameter's own unit (:data:`UNITS`)."""
    if table is None:
        return ()
    units, found = parameter_units(servo), []
    for path in list(table.data)[:MAX_TABLES + 1]:
        if len(found) == MAX_TABLES:
            raise table.error(path, f"at most {MAX_TABLES} parameters")
        unit = units.get(path)
        if unit is None or not _numeric(servo, path):
            raise table.error(path, "names no numeric parameter of the servo; give its path, e.g. "
                                    "fluid.bulk_modulus, load.mass, valve.centre_leakage, actuator.line_volume")
        spread = table.table(path)
        kind = spread.text("distribution", KINDS)
        if kind == "uniform":
            values = spread.pair("range", unit)
        elif kind == "choice":
            listed = spread.raw("values")
            if not isinstance(listed, list) or not 1 <= len(listed) <= MAX_TABLES:
                raise spread.error("values", f"must be a list of 1 to {MAX_TABLES} values, got {shown(listed)}")
            values = []
            for k, value in enumerate(listed):
                try:
                    values.append(to_si(value, unit))
                except UnitError as error:
                    raise spread.error(f"values[{k}]", str(error)) from error
        else:
            first, second = KINDS[kind]
            values = (spread.number(first, unit), spread.number(second, unit if kind == "normal" else ""))
        spread.done()
        try:
            found.append(Distribution(path, kind, tuple(float(v) for v in values)))
        except WorkbenchError as error:
            raise table.error(path, str(error)) from error
    return tuple(found)


def _numeric(servo, path: str) -> bool:
    """The servo parameter at ``path`` holds a number (an optional one may be None: nothing to draw around)."""
    value = servo
    for part in path.split("."):
        value = getattr(value, part)
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _monte_carlo(table: _Table, servo) -> MonteCarloSettings:
    values = {"draws": table.integer("draws", 50, minimum=1), "seed": table.integer("seed", 0),
              "bulk_modulus": table.pair("bulk_modulus", "Pa", None), "mass": table.pair("mass", "kg", None),
              "centre_leakage": table.pair("centre_leakage", "m^5/(N*s)", None),
              "required_pass_rate": table.number("required_pass_rate", "", 1.0),
              "robust": table.flag("robust", False), "training_draws": table.integer("training_draws", 20, minimum=1),
              "distributions": _distributions(table.table("parameters", None), servo)}
    table.done()
    for name, limit in (("draws", MonteCarloSettings.MAX_DRAWS), ("training_draws", MonteCarloSettings.MAX_TRAINING_DRAWS)):
        if values[name] > limit:
            raise table.error(name, f"must be an integer in [1, {limit}], got {values[name]}")
    for name in MonteCarloSettings.PARAMETERS:
        pair = values[name]
        if pair is not None and not 0 < pair[0] <= pair[1] < math.inf:
            raise table.error(name, f"must be 0 < low <= high < inf, got {pair}")
    if all(values[name] is None for name in MonteCarloSettings.PARAMETERS) and not values["distributions"]:
        raise table.error("bulk_modulus", f"give at least one range to draw from: {list(MonteCarloSettings.PARAMETERS)} "
                                          "or [monte_carlo.parameters]")
    written = {MonteCarloSettings.PATHS[name] for name in MonteCarloSettings.PARAMETERS if values[name] is not None}
    twice = sorted(written & {d.path for d in values["distributions"]})
    if twice:
        raise table.error(f"parameters.{twice[0]}", "is also given as a range above: give each parameter once")
    if not 0 < values["required_pass_rate"] <= 1:
        raise table.error("required_pass_rate", f"must be in (0, 1], got {values['required_pass_rate']!r}")
    return MonteCarloSettings(**values)


def _check_work(source: str, tuner: TunerSettings, monte_carlo: MonteCarloSettings | None, positions: int) -> None:
    """A tune makes at most :data:`MAX_TUNER_WORK` NLP solves × positions (every start, every retry, and with
    robust tuning every re-tune) and a Monte Carlo study at most :data:`MAX_DRAW_EVALUATIONS` draw certificates
    × positions (robust: the fresh draws twice and the training draws up to once per round), so that a run
    stays within about a minute."""
    from workbench.run import ROBUST_ROUNDS
    robust = monte_carlo is not None and monte_carlo.robust
    tunes = ROBUST_ROUNDS + 1 if robust else 1
    work = (tuner.multistart + 1) * (tuner.max_retries + 1) * positions * tunes
    if work > MAX_TUNER_WORK:
        how = " with robust tuning" if robust else ""
        raise DesignFileError(f"{source}: tuner.multistart = {tuner.multistart}, tuner.max_retries = "
                              f"{tuner.max_retries} over {positions} position(s){how}: up to {work} NLP solves × "
                              f"positions; at most {MAX_TUNER_WORK} (each solve takes about 0.3 s per position)")
    if monte_carlo is None:
        return
    draws = monte_carlo.draws + (monte_carlo.draws + tunes * monte_carlo.training_draws if robust else 0)
    if draws * positions > MAX_DRAW_EVALUATIONS:
        training = f", monte_carlo.training_draws = {monte_carlo.training_draws} (robust)" if robust else ""
        raise DesignFileError(f"{source}: monte_carlo.draws = {monte_carlo.draws}{training} over {positions} "
                              f"position(s): {draws * positions} draw certificates; at most {MAX_DRAW_EVALUATIONS} "
                              "(each takes about 90 ms)")


def _check_nesting(data: dict, source: str) -> None:
    """Raise DesignFileError for tables or arrays nested deeper than :data:`MAX_NESTING` (walked without recursion)."""
    pending = [(data, "", 1)]
    while pending:
        value, path, depth = pending.pop()
        if depth > MAX_NESTING:
            raise DesignFileError(f"{source}: {shown(path, 80)} nests {depth} levels deep; a design file nests at most "
                                  f"{MAX_NESTING} (the schema needs 5)")
        items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
        for key, item in items:
            if isinstance(item, (dict, list)):
                child = f"{path}[{key}]" if isinstance(key, int) else f"{path}.{key}" if path else key
                pending.append((item, child, depth + 1))


def load_design(path) -> Design:
    """Read and parse a TOML design file.

    Raises
    ------
    DesignFileError
        Missing path, a directory, unreadable or non-UTF-8 bytes, more than :data:`MAX_FILE_BYTES`,
        TOML syntax errors (an integer of more than 4300 digits included), tables or arrays nested
        deeper than :data:`MAX_NESTING`, every schema error (naming the key path and the valid
        choices) and physically absurd plants (:mod:`workbench.plants.sanity`).
    """
    path = Path(path)
    if not path.exists():
        raise DesignFileError(f"{path}: no such design file")
    if path.is_dir():
        raise DesignFileError(f"{path}: is a directory, not a design file")
    try:
        with path.open("rb") as stream:
            raw = stream.read(MAX_FILE_BYTES + 1)
        text = raw.decode("utf-8")
    except OSError as error:
        raise DesignFileError(f"{path}: cannot read ({error.strerror})") from error
    except UnicodeDecodeError as error:
        raise DesignFileError(f"{path}: not a UTF-8 text file (byte {error.start})") from error
    if len(raw) > MAX_FILE_BYTES:
        raise DesignFileError(f"{path}: larger than {MAX_FILE_BYTES} bytes; a design file is a few kB")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DesignFileError(f"{path}: TOML syntax error: {error}") from error
    except RecursionError as error:
        raise DesignFileError(f"{path}: arrays or inline tables nest too deeply for the TOML reader; a design "
                              f"nests at most {MAX_NESTING} levels") from error
    except ValueError as error:  # tomllib's integers: Python refuses to read more than 4300 digits
        raise DesignFileError(f"{path}: TOML value error: {error}") from error
    _check_nesting(data, str(path))
    if not data:
        raise DesignFileError(f"{path}: empty design file; a design needs [design], [plant] or [requirements], "
                              "[controller] and [[specs]]")
    return parse_design(data, str(path), hashlib.sha256(raw).hexdigest())
