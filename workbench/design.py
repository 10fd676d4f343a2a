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

from workbench import controllers, plants, specs
from workbench.errors import DesignFileError, WorkbenchError
from workbench.sizing import PositionServoRequirements, PositionServoSizing, size_position_servo
from workbench.tuning.problem import Objective, Scenario, TuningProblem
from workbench.units import UnitError, to_si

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
               "velocity_error": {"velocity": "m/s"}, "overshoot": {"horizon": "s"}}
#: spec fields given as [low, high]
PAIR_FIELDS = {"band"}
MISSING = object()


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
    """Random plant draws for the robustness check of the final design (uniform ranges, SI)."""

    draws: int = 50
    seed: int = 0
    bulk_modulus: tuple[float, float] | None = None
    mass: tuple[float, float] | None = None
    centre_leakage: tuple[float, float] | None = None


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

    def scenarios(self) -> tuple[Scenario, ...]:
        """One scenario per operating position (raises DesignFileError for an impossible operating point)."""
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


class _Table:
    """A TOML table being read: remembers its key path and which keys were used."""

    def __init__(self, data, path: str, source: str):
        if not isinstance(data, dict):
            raise DesignFileError(f"{source}: {path or 'the file'} must be a table, got {type(data).__name__}")
        self.data, self.path, self.source, self.used = data, path, source, set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> DesignFileError:
        return DesignFileError(f"{self.source}: {self.key(name)}: {message}")

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default=MISSING):
        self.used.add(name)
        if name not in self.data:
            if default is MISSING:
                raise self.error(name, "is required")
            return default
        return self.data[name]

    def number(self, name: str, unit: str, default=MISSING):
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        try:
            return to_si(value, unit)
        except UnitError as error:
            raise self.error(name, f"{error} (expected {unit or 'a dimensionless number'})") from error

    def text(self, name: str, choices=None, default=MISSING) -> str:
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {type(value).__name__} {value!r}")
        if choices is not None and value not in choices:
            raise self.error(name, f"{value!r} is not one of {sorted(choices)}")
        return value

    def flag(self, name: str, default: bool) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {value!r}")
        return value

    def integer(self, name: str, default: int, minimum: int = 0) -> int:
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(name, f"must be an integer >= {minimum}, got {value!r}")
        return value

    def pair(self, name: str, unit: str, default=MISSING):
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        if not isinstance(value, list) or len(value) != 2:
            raise self.error(name, f"must be a [low, high] pair, got {value!r}")
        try:
            return to_si(value[0], unit), to_si(value[1], unit)
        except UnitError as error:
            raise self.error(name, f"{error} (expected {unit})") from error

    def table(self, name: str, default=MISSING) -> "_Table | None":
        if name not in self.data and default is None:
            self.used.add(name)
            return None
        return _Table(self.raw(name, default), self.key(name), self.source)

    def tables(self, name: str) -> list["_Table"]:
        value = self.raw(name, [])
        if not isinstance(value, list):
            raise self.error(name, f"must be an array of tables ([[{self.key(name)}]]), got {type(value).__name__}")
        return [_Table(item, f"{self.key(name)}[{k}]", self.source) for k, item in enumerate(value)]

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            valid = sorted(self.used)
            raise DesignFileError(f"{self.source}: unknown key {self.key(unknown[0])!r}; valid keys here: {valid}")


def _build(cls, table: _Table, skip=(), **fixed):
    """An instance of the dataclass ``cls`` from the table, reading every field of :data:`UNITS`."""
    values = dict(fixed)
    for field in dataclasses.fields(cls):
        if field.name in values or field.name in skip or field.name not in UNITS[cls]:
            continue
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        value = table.number(field.name, UNITS[cls][field.name], MISSING if required else None)
        if value is not None:
            values[field.name] = value
    table.done()
    return _construct(cls, table, values)


def _construct(cls, table: _Table, values: dict):
    try:
        return cls(**values)
    except WorkbenchError as error:
        raise DesignFileError(f"{table.source}: {table.path}: {error}") from error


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
    return _construct(plants.ValveControlledServo, table, values)


def _sized_plant(table: _Table) -> tuple[plants.ValveControlledServo, PositionServoSizing]:
    dynamics = table.table("valve_dynamics", None)
    requirements = _build(PositionServoRequirements, table, skip=("valve_dynamics",))
    try:
        sizing = size_position_servo(requirements)
    except (WorkbenchError, ValueError, ArithmeticError) as error:
        raise DesignFileError(f"{table.source}: requirements: the sizing fails ({type(error).__name__}: {error}); "
                              "check the magnitudes of the requirements") from error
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
    for field in dataclasses.fields(cls):
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        if required and not table.has(field.name):
            raise table.error(field.name, "is required")
    for name, unit in units.items():
        if not table.has(name):
            continue
        raw = table.data[name]
        if name in tunable and isinstance(raw, dict):
            inner = table.table(name)
            values[name] = inner.number("value", unit)
            if inner.has("bounds"):
                bounds[name] = inner.pair("bounds", unit)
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
    values = {"hard": table.flag("hard", True)}
    for field in dataclasses.fields(cls):
        if field.name not in units:
            continue
        required = field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING
        read = table.pair if field.name in PAIR_FIELDS else table.number
        value = read(field.name, units[field.name], MISSING if required else None)
        if value is not None:
            values[field.name] = value
    table.done()
    return _construct(cls, table, values)


def _published(table: _Table) -> PublishedValue:
    unit = table.text("unit", default="")
    values = {"quantity": table.text("quantity"), "value": table.number("value", unit), "unit": unit,
              "tolerance": table.number("tolerance", "", 0.01), "note": table.text("note", default="")}
    table.done()
    if not values["tolerance"] > 0:
        raise table.error("tolerance", f"must be > 0, got {values['tolerance']!r}")
    return PublishedValue(**values)


def parse_design(data: dict, source: str = "<design>", sha256: str = "") -> Design:
    """Build a :class:`Design` from a parsed TOML document; ``source`` names it in errors."""
    root = _Table(data, "", source)
    header = root.table("design")
    name = header.text("name")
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
        servo = _plant(root.table("plant"))
    controller = _controller(root.table("controller"))
    spec_list = tuple(_spec(t) for t in root.tables("specs"))
    scenario = root.table("scenarios", {})
    low, high = servo.actuator.position_range
    middle = (low + high) / 2 if math.isfinite(high - low) else 0.0
    raw_positions = scenario.raw("positions", [middle])
    if not isinstance(raw_positions, list) or not raw_positions:
        raise scenario.error("positions", f"must be a non-empty list of positions, got {raw_positions!r}")
    positions = []
    for k, value in enumerate(raw_positions):
        try:
            positions.append(to_si(value, servo.actuator.position_unit))
        except UnitError as error:
            raise scenario.error(f"positions[{k}]", str(error)) from error
    design_values = {"load_force": scenario.number("load_force", "N", 0.0),
                     "step": scenario.number("step", servo.actuator.position_unit, 1e-3),
                     "duration": scenario.number("duration", "s", 1.0)}
    scenario.done()
    tuner = _tuner(root.table("tuner", {}))
    monte_carlo_table = root.table("monte_carlo", None)
    monte_carlo = None if monte_carlo_table is None else _monte_carlo(monte_carlo_table)
    published = tuple(_published(t) for t in root.tables("published"))
    comparison_table = root.table("comparison", None)
    comparison = None if comparison_table is None else _comparison(comparison_table)
    root.done()
    design = Design(name=name, title=title, description=description, source=source, sha256=sha256, servo=servo,
                    sizing=sizing, controller=controller, specs=spec_list, positions=tuple(positions),
                    tuner=tuner, monte_carlo=monte_carlo, published=published, comparison=comparison,
                    **design_values)
    if tuner.enabled and not any(p.tunable for p in controller.parameters):
        raise DesignFileError(f"{source}: tuner.enabled is true but no controller parameter has bounds; "
                              "give bounds = [low, high] or set tuner.enabled = false")
    return design


def _tuner(table: _Table) -> TunerSettings:
    values = {"enabled": table.flag("enabled", True),
              "objective": table.text("objective", Objective.KINDS, "loop_gain"),
              "multistart": table.integer("multistart", 0), "seed": table.integer("seed", 0),
              "max_retries": table.integer("max_retries", 4)}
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
    name = table.text("name", default=kind.replace("_", " "))
    values = {key: table.number(key, unit, None) for key, unit in CONTENDER_KEYS[kind].items()}
    if kind == "adaptive_backstepping_sliding_mode":
        values["bulk_modulus_range"] = table.pair("bulk_modulus_range", "Pa")
        values["leakage_range"] = table.pair("leakage_range", "", (0.5, 2.0))
    if kind.endswith("_mpc"):
        values["horizon"] = table.integer("horizon", 20, minimum=1)
        values["pressure_limits"] = table.pair("pressure_limits", "Pa", None)
        values["position_limits"] = table.pair("position_limits", "m", None)
        values["preview"] = table.flag("preview", False)
    if kind == "nonlinear_mpc":
        values["substeps"] = table.integer("substeps", 4, minimum=1)
    if not kind.endswith("_mpc"):
        values["switching"] = table.text("switching", ("tanh", "saturation"), "tanh")
    table.done()
    return ContenderSettings(kind, name, {key: value for key, value in values.items() if value is not None})


def _comparison(table: _Table) -> ComparisonSettings:
    settings = ComparisonSettings(
        sine=_case(table.table("sine", None), (("amplitude", "m"), ("frequency", "Hz"), ("duration", "s"))),
        trapezoid=_case(table.table("trapezoid", None), (("distance", "m"), ("max_velocity", "m/s"),
                                                         ("max_acceleration", "m/s^2"), ("smoothing", "s"),
                                                         ("duration", "s"))),
        load_step=_case(table.table("load_step", None), (("force", "N"), ("time", "s"), ("duration", "s"))),
        controllers=tuple(_contender(t) for t in table.tables("controllers")))
    errors = table.raw("model_errors", [])
    if not isinstance(errors, list) or not all(
            isinstance(e, list) and len(e) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                        and v > 0 for v in e) for e in errors):
        raise table.error("model_errors", f"must be a list of [bulk modulus factor, leakage factor] pairs > 0, "
                                          f"got {errors!r}")
    settings = dataclasses.replace(settings, model_errors=tuple((float(b), float(l)) for b, l in errors))
    table.done()
    if (settings.sine, settings.trapezoid, settings.load_step) == (None, None, None):
        raise table.error("sine", "give at least one case: [comparison.sine], .trapezoid or .load_step")
    names = [c.name for c in settings.controllers]
    if len(set(names)) != len(names):
        raise table.error("controllers", f"names must be distinct, got {names}")
    return settings


def _monte_carlo(table: _Table) -> MonteCarloSettings:
    values = {"draws": table.integer("draws", 50, minimum=1), "seed": table.integer("seed", 0),
              "bulk_modulus": table.pair("bulk_modulus", "Pa", None), "mass": table.pair("mass", "kg", None),
              "centre_leakage": table.pair("centre_leakage", "m^5/(N*s)", None)}
    table.done()
    for name in ("bulk_modulus", "mass", "centre_leakage"):
        pair = values[name]
        if pair is not None and not 0 < pair[0] <= pair[1]:
            raise table.error(name, f"must be 0 < low <= high, got {pair}")
    return MonteCarloSettings(**values)


def load_design(path) -> Design:
    """Read and parse a TOML design file.

    Raises
    ------
    DesignFileError
        Missing path, a directory, unreadable or non-UTF-8 bytes, TOML syntax errors, and every
        schema error (naming the key path and the valid choices).
    """
    path = Path(path)
    if not path.exists():
        raise DesignFileError(f"{path}: no such design file")
    if path.is_dir():
        raise DesignFileError(f"{path}: is a directory, not a design file")
    try:
        raw = path.read_bytes()
        text = raw.decode("utf-8")
    except OSError as error:
        raise DesignFileError(f"{path}: cannot read ({error.strerror})") from error
    except UnicodeDecodeError as error:
        raise DesignFileError(f"{path}: not a UTF-8 text file (byte {error.start})") from error
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DesignFileError(f"{path}: TOML syntax error: {error}") from error
    if not data:
        raise DesignFileError(f"{path}: empty design file; a design needs [design], [plant] or [requirements], "
                              "[controller] and [[specs]]")
    return parse_design(data, str(path), hashlib.sha256(raw).hexdigest())
