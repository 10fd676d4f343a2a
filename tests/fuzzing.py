"""Seeded mutants of the shipped design files and the invariants a CLI run of any of them must keep (issue 11).

A :class:`Mutant` is a shipped design (:func:`bases`) with one to three mutations: a deleted key, a
wrong type, an extreme or non-finite number (bare or with its unit), a bad unit, deep nesting, a
huge array, a huge string, a count at or beyond its limit, an optional section added with odd
values, or damaged TOML text. :func:`random_mutant` draws one from ``(seed, index)`` alone, so a
campaign is reproducible case by case; :func:`targeted` builds a chosen one.

:func:`problems` judges one run of ``workbench analyse|tune MUTANT -o OUTPUT --quiet``: exit code 2
with one line naming the file and a key, or 0/1 with a results.json whose claimed numbers are
finite (:func:`nonfinite_claims`); never exit 3, never a traceback, no temporary files left beside
the output. ``tests/test_fuzz_cli.py`` and ``benchmarks/fuzz_campaign.py`` share this module.
"""

from __future__ import annotations

import copy
import datetime
import functools
import json
import math
import random
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import tomli_w

from workbench import design as limits
from workbench.plausibility import implausible_numbers
from workbench.serialization import restore_json

DESIGNS = Path(__file__).parents[1] / "designs"
#: the shipped designs by short name
FILES = {"appendix": "rydberg_appendix1.toml", "pressure": "rydberg_appendix1_pressure_feedback.toml",
         "acceleration": "rydberg_appendix1_acceleration_feedback.toml", "lti": "lti_third_order_lag.toml"}
#: the acceleration design's comparison cut to 0.1 s cases and one model error (the full one takes about a minute)
SHORT_COMPARISON = {"model_errors": [[1.3, 0.7]], "sine": {"duration": "0.1 s"},
                    "trapezoid": {"distance": "10 mm", "duration": "0.1 s"},
                    "load_step": {"time": "0.05 s", "duration": "0.1 s"}}
DELETE = object()


@dataclass(frozen=True)
class Raw:
    """A value given as its TOML text (nesting no writer recurses through, megabytes no writer is quick with)."""

    text: str
    label: str


def deep(depth: int, table: bool = False) -> Raw:
    """Arrays (or inline tables) nested ``depth`` levels deep."""
    text = "{a = " * depth + "1" + "}" * depth if table else "[" * depth + "]" * depth
    return Raw(text, f"<{depth} levels of {'tables' if table else 'arrays'}>")


def repeated(item, count: int) -> Raw:
    """An inline array of ``count`` copies of ``item`` (a finite number, an ASCII string or an array of them)."""
    def inline(value) -> str:
        return f"[{', '.join(map(inline, value))}]" if isinstance(value, list) else json.dumps(value)
    return Raw(f"[{', '.join([inline(item)] * count)}]", f"<{count} x {item!r}>")


def long_string(character: str, length: int) -> Raw:
    """A string of ``length`` copies of ``character`` (one that needs no escaping)."""
    return Raw(f'"{character * length}"', f"<{length} x {character!r}>")


@dataclass(frozen=True)
class Mutant:
    """A mutated design: its base, what was done, the key paths touched (``""`` for text damage) and the TOML."""

    base: str
    label: str
    keys: tuple[str, ...]
    text: str
    command: str = "analyse"


def bases() -> dict[str, dict]:
    """The shipped designs as parsed TOML (a fresh copy), the acceleration design with :data:`SHORT_COMPARISON`."""
    return copy.deepcopy(_bases())


@functools.cache
def _bases() -> dict[str, dict]:
    data = {name: tomllib.loads((DESIGNS / file).read_text(encoding="utf-8")) for name, file in FILES.items()}
    comparison = data["acceleration"]["comparison"]
    for key, value in SHORT_COMPARISON.items():
        if isinstance(value, dict):
            comparison[key].update(value)
        else:
            comparison[key] = value
    return data


def key_of(path: tuple) -> str:
    """``("specs", 0, "limit")`` → ``"specs[0].limit"``."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else f".{part}" if text else part
    return text


def mutate(data: dict, path: tuple, value) -> dict:
    """A deep copy of ``data`` with ``path`` set to ``value`` (:data:`DELETE` removes it; missing tables are made)."""
    data = copy.deepcopy(data)
    target = data
    for part, after in zip(path[:-1], path[1:]):
        if isinstance(target, dict) and not isinstance(target.get(part), list if isinstance(after, int) else dict):
            target[part] = {}  # an earlier mutation may have put a scalar where this path needs a table
        target = target[part]
    if value is DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


def dump(data: dict) -> str:
    """TOML text of ``data``; :class:`Raw` values are written in after the rest."""
    raw = []

    def placeholders(value):
        if isinstance(value, Raw):
            raw.append(value.text)
            return f"@@raw{len(raw) - 1}@@"
        if isinstance(value, dict):
            return {key: placeholders(item) for key, item in value.items()}
        if isinstance(value, list):
            return [placeholders(item) for item in value]
        return value

    return re.sub(r'"@@raw(\d+)@@"', lambda token: raw[int(token.group(1))], tomli_w.dumps(placeholders(data)))


def targeted(base: str, path: tuple, value, command: str = "analyse") -> Mutant:
    """The shipped design ``base`` with ``path`` set to ``value`` (or deleted)."""
    shown = "deleted" if value is DELETE else f"= {_label(value)}"
    return Mutant(base, f"{key_of(path)} {shown}", (key_of(path),), dump(mutate(bases()[base], path, value)), command)


def _label(value) -> str:
    if isinstance(value, Raw):
        return value.label
    text = repr(value)
    if len(text) <= 60:
        return text
    return f"<{type(value).__name__} of {len(value)}>" if isinstance(value, (str, list)) else f"{text[:25]}..."


# -- the value pools -----------------------------------------------------------------------------
EXTREMES = [1e308, -1e308, 1e-320, 5e-324, -1e-320, math.nan, math.inf, -math.inf, 0, -0.0, 1e-30, 1e30,
            2**63 - 1, -2**63, 10**400]
#: number strings: a unit is appended where the value had one
EXTREME_TEXT = ["1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "1e999", "0", "-0", "1e-300"]
#: whole strings, the unit included (brief of issue 11)
LITERALS = ["10^400 Pa", "9**9**9 Pa", "1e999 bar", "10^300 * 10^300 Pa", "nan bar", "2**1024 Pa", "(10^308)^2 Pa",
            "1e308 * 10 Pa", "inf MPa", "-1e999 m", "1/0 Pa", "0/0 Pa"]
WRONG_TYPES = [True, False, "text", "", 42, 4.2, -1, [1, 2], [], {"value": 1}, {}, [[1]], ["0.2 A/m"],
               datetime.date(1979, 5, 27), datetime.datetime(1979, 5, 27, 7, 32), datetime.time(7, 32)]
BAD_UNITS = ["{x} zorkmids", "{x} kg", "{x} s", "{x}", "", "   ", "{unit}", "{x} {unit}^99", "{x} {unit}**2**2",
             "{x} (((((({unit}))))))", "{x} {unit} {unit}", "{x} Hz", "{x} dB", "0x10 {unit}", "{x} {unit}^(1/0)",
             "{x} {unit}^", "{x} * {unit}", "{x} {unit}/{unit}", "{x} degC", "{x} %", "{x} {unit}\u00b2", "- {unit}",
             "{x} m^12^1", "{x} {unit}^1e3", "{x} __import__", "{x} {unit}; rm -rf /"]
DEPTHS = [6, 11, 50, 200, 1000, 5000]
STRING_LENGTHS = [101, 10_001, 200_000, 900_000, 1_100_000]
ARRAY_LENGTHS = [3, 21, 1000, 100_000, 400_000]
UNKNOWN_KEYS = ["colour", "kp ", "Kp", "__class__", "", " ", "value.bounds", "ümlaut", "0", "bounds"]
#: counts the schema limits: path → largest valid value (read from workbench.design, so they stay in step)
COUNTS = {("tuner", "multistart"): limits.MAX_MULTISTART, ("tuner", "max_retries"): limits.MAX_RETRIES,
          ("tuner", "seed"): limits.MAX_SEED, ("monte_carlo", "draws"): limits.MonteCarloSettings.MAX_DRAWS,
          ("monte_carlo", "training_draws"): limits.MonteCarloSettings.MAX_TRAINING_DRAWS,
          ("monte_carlo", "seed"): limits.MAX_SEED}
CONTENDER_COUNTS = {"horizon": limits.MAX_HORIZON, "substeps": limits.MAX_SUBSTEPS}
#: arrays of tables and their limits
TABLE_ARRAYS = {("specs",): limits.MAX_SPECS, ("published",): limits.MAX_PUBLISHED,
                ("controller", "feedbacks"): limits.MAX_TABLES, ("comparison", "controllers"): limits.MAX_CONTENDERS}
#: optional sections the shipped designs lack, added so their code runs too (values then mutated)
ADDITIONS = [
    (("monte_carlo",), {"bulk_modulus": ["800 MPa", "1200 MPa"], "mass": ["800 kg", "1000 kg"], "draws": 5}),
    (("monte_carlo",), {"centre_leakage": ["1e-12 m^5/(N*s)", "2e-11 m^5/(N*s)"], "draws": 3,
                        "required_pass_rate": 0.5}),
    (("monte_carlo",), {"draws": 4, "parameters": {"load.mass": {"distribution": "normal", "mean": "900 kg",
                                                                   "std": "50 kg"}}}),
    (("monte_carlo",), {"draws": 3, "parameters": {
        "actuator.line_volume": {"distribution": "choice", "values": ["0 cm^3", "300 cm^3"]},
        "valve.centre_leakage": {"distribution": "log_normal", "median": "1e-11 m^5/(N*s)", "factor": 2.0}}}),
    (("controller", "sample_time"), "1 ms"),
    (("controller", "output_limits"), ["-50 mA", "50 mA"]),
    (("controller", "pid", "ki"), "0.5 A/(m*s)"),
    (("controller", "pid", "kd"), {"value": "0.001 A*s/m"}),
    (("controller", "prefilter"), {"bandwidth": "30 rad/s", "damping": 0.9}),
    (("controller", "feedforward"), [{"kind": "velocity", "gain": "0.01 A*s/m"}]),
    (("scenarios", "positions"), ["0.2 m", "0.5 m", "0.8 m"]),
    (("scenarios", "load_force"), "5 kN"),
    (("specs",), [{"kind": "overshoot", "limit": 0.1}]),
    (("specs",), [{"kind": "settling_time", "limit": "0.5 s"}]),
    (("specs",), [{"kind": "cavitation", "limit": "1 bar"}]),
    (("specs",), [{"kind": "peak_current", "limit": "40 mA"}]),
    (("specs",), [{"kind": "dynamic_compliance", "limit": "1e-6 m/N", "band": ["1 rad/s", "100 rad/s"]}]),
    (("specs",), [{"kind": "static_stiffness", "limit": "1e6 N/m", "omega_max": "10 rad/s"}]),
    (("specs",), [{"kind": "disk_margin", "limit": 0.3, "at": "position_feedback"}]),
]


def _leaves(value, path=()):
    """Every key path of ``value``, tables and arrays included (depth first)."""
    yield path
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        yield from _leaves(item, (*path, key))


def _get(data, path):
    for part in path:
        data = data[part]
    return data


def _number_and_unit(value) -> tuple[float, str]:
    """``"21 MPa"`` → (21.0, "MPa"); a bare number → (number, "")."""
    if isinstance(value, str):
        match = re.match(r"^\s*([-+0-9.eE]+)\s*(.*)$", value)
        if match:
            try:
                return float(match.group(1)), match.group(2)
            except ValueError:
                pass
        return 1.0, value
    return (float(value) if abs(value) < 1e308 else math.copysign(1e308, value)), ""


class Mutator:
    """Draws mutations of the design ``data`` with ``rng`` (a :class:`random.Random`)."""

    def __init__(self, data: dict, rng: random.Random):
        self.data, self.rng = data, rng

    def scalars(self) -> list[tuple]:
        """Key paths of numbers and strings (unit strings above all)."""
        return [path for path in _leaves(self.data)
                if path and type(_get(self.data, path)) in (int, float, str)]

    def numeric(self) -> list[tuple]:
        """Key paths of numbers and strings that start with a number."""
        return [path for path in self.scalars() if not isinstance(_get(self.data, path), str)
                or re.match(r"^\s*[-+0-9.]", _get(self.data, path))]

    def choose_path(self, paths):
        """One of ``paths``; ``design.title`` once earlier mutations left none."""
        return paths[self.rng.randrange(len(paths))] if paths else ("design", "title")

    def delete(self):
        path = self.choose_path([p for p in _leaves(self.data) if p])
        return path, DELETE

    def wrong_type(self):
        return self.choose_path(self.scalars()), self.rng.choice(WRONG_TYPES)

    def extreme(self):
        path = self.choose_path(self.numeric())
        old = _get(self.data, path)
        if isinstance(old, str) and self.rng.random() < 0.7:
            _, unit = _number_and_unit(old)
            pick = self.rng.random()
            if pick < 0.3:
                return path, self.rng.choice(LITERALS)
            return path, f"{self.rng.choice(EXTREME_TEXT)} {unit}".strip()
        return path, self.rng.choice(EXTREMES)

    def scaled(self):
        """A number scaled by a power of ten: the plausible-looking values the sanity checks must judge."""
        path = self.choose_path(self.numeric())
        number, unit = _number_and_unit(_get(self.data, path))
        factor = 10.0 ** self.rng.choice([-30, -12, -6, -3, -2, -1, 1, 2, 3, 6, 12, 30])
        sign = -1 if self.rng.random() < 0.15 else 1
        value = sign * (number or 1.0) * factor
        return path, f"{value:.6g} {unit}".strip() if unit else value

    def bad_unit(self):
        path = self.choose_path(self.numeric())
        number, unit = _number_and_unit(_get(self.data, path))
        return path, self.rng.choice(BAD_UNITS).format(x=f"{number:g}", unit=unit or "m")

    def deep(self):
        return self.choose_path([p for p in _leaves(self.data) if p]), deep(self.rng.choice(DEPTHS),
                                                                           table=self.rng.random() < 0.4)

    def huge_string(self):
        path = self.choose_path([p for p in self.scalars() if isinstance(_get(self.data, p), str)])
        return path, long_string(self.rng.choice(["x", "9", "é", "(", "m*"]), self.rng.choice(STRING_LENGTHS))

    def huge_array(self):
        if self.rng.random() < 0.5:
            arrays = [p for p in TABLE_ARRAYS if _has(self.data, p) and isinstance(_get(self.data, p), list)
                      and _get(self.data, p)]
            if arrays:
                path = self.rng.choice(arrays)
                entries = _get(self.data, path)
                count = self.rng.choice([TABLE_ARRAYS[path], TABLE_ARRAYS[path] + 1, 1000])
                return path, [entries[k % len(entries)] for k in range(count)]
        path = self.choose_path([p for p in _leaves(self.data) if p])
        item = self.rng.choice([0.5, "0.5 m", 1, [1.3, 0.7], "1 MPa"])
        return path, repeated(item, self.rng.choice(ARRAY_LENGTHS))

    def count(self):
        paths = list(COUNTS)
        contenders = _get(self.data, ("comparison", "controllers")) if _has(self.data, ("comparison", "controllers")) \
            else []
        for k, contender in enumerate(contenders if isinstance(contenders, list) else []):
            if isinstance(contender, dict) and str(contender.get("kind", "")).endswith("_mpc"):
                paths += [("comparison", "controllers", k, key) for key in CONTENDER_COUNTS]
        path = self.rng.choice(paths)
        limit = COUNTS.get(path) or CONTENDER_COUNTS[path[-1]]
        value = self.rng.choice([limit, limit + 1, limit * 10, -1, 0, 2**31, 2**63 - 1, 10**20, 1.5, "5", True])
        if path[0] == "monte_carlo" and not _has(self.data, ("monte_carlo",)):
            self.data = mutate(self.data, ("monte_carlo",), dict(ADDITIONS[0][1]))
        return path, value

    def unknown_key(self):
        tables = [p for p in _leaves(self.data) if isinstance(_get(self.data, p), dict)]
        return (*self.choose_path(tables), self.rng.choice(UNKNOWN_KEYS)), self.rng.choice([1, "x", {}, []])

    def addition(self):
        path, value = self.rng.choice(ADDITIONS)
        if path == ("specs",) and isinstance(self.data.get("specs"), list):
            value = self.data["specs"] + value
        return path, copy.deepcopy(value)

    #: the mutation classes, drawn uniformly
    CLASSES = ("delete", "wrong_type", "extreme", "scaled", "bad_unit", "deep", "huge_string", "huge_array", "count",
               "unknown_key", "addition")


def _has(data, path) -> bool:
    try:
        _get(data, path)
    except (KeyError, IndexError, TypeError):
        return False
    return True


def _damage(text: str, rng: random.Random) -> tuple[str, str]:
    """TOML text damaged at the byte level: cut, a line dropped or doubled, bytes inserted."""
    lines = text.splitlines(keepends=True)
    kind = rng.choice(["cut", "drop", "double", "insert"])
    if kind == "cut":
        at = rng.randrange(len(text))
        return f"text cut at {at}", text[:at]
    k = rng.randrange(len(lines))
    if kind == "drop":
        return f"line {k + 1} dropped", "".join(lines[:k] + lines[k + 1:])
    if kind == "double":
        return f"line {k + 1} doubled", "".join(lines[:k + 1] + lines[k:])
    junk = rng.choice(["\x00", "=", "[", "]]", '"', "\ufeff", "\\u0000", "[[specs]]\n", "\x7f", "{"])
    at = rng.randrange(len(text))
    return f"{junk!r} inserted at {at}", text[:at] + junk + text[at:]


def random_mutant(seed: int, index: int, tune_share: float = 0.1) -> Mutant:
    """Mutant ``index`` of the campaign ``seed``: a base (appendix 1/3, pressure and acceleration 1/4 each, the LTI
    design 1/6),
    one mutation (two or three in a quarter of the cases) or damaged text (5 %), ``tune`` in ``tune_share``."""
    rng = random.Random(f"{seed}:{index}")
    base = rng.choices(list(FILES), weights=(4, 3, 3, 2))[0]
    command = "tune" if rng.random() < tune_share else "analyse"
    data = bases()[base]
    if rng.random() < 0.05:
        label, text = _damage(dump(data), rng)
        return Mutant(base, label, ("",), text, command)
    mutator = Mutator(data, rng)
    labels, keys = [], []
    for _ in range(rng.choice([1, 1, 1, 1, 1, 1, 2, 3])):
        kind = rng.choice(Mutator.CLASSES)
        path, value = getattr(mutator, kind)()
        mutator.data = mutate(mutator.data, path, value)
        labels.append(f"{kind}: {key_of(path)} {'deleted' if value is DELETE else '= ' + _label(value)}")
        keys.append(key_of(path))
    return Mutant(base, "; ".join(labels), tuple(keys), dump(mutator.data), command)


# -- the invariants ------------------------------------------------------------------------------
#: messages about the file as a whole, which have no key to name
FILE_LEVEL = ("TOML syntax error", "TOML value error", "nests", "larger than", "empty design file", "not a UTF-8",
              "give exactly one of", "nest too deeply")
#: the top-level tables of a design file
SECTIONS = {"design", "requirements", "plant", "controller", "specs", "scenarios", "tuner", "monte_carlo",
            "published", "comparison"}
#: a key path in a message: a dotted path or an indexed name
_KEY = re.compile(r"\b[A-Za-z_][\w-]*(?:\[\d+\])?(?:\.[\w-]+(?:\[\d+\])?)+|\b[A-Za-z_]\w*\[\d+\]")
_LEFTOVER = re.compile(r"^\..+\.(?:new|old)-\d+-[0-9a-f]+$|\.tmp$")


def names_key(message: str, keys: tuple[str, ...], design: Path) -> str:
    """How an error message about ``design`` names its key after the file: ``"mutated"`` (a touched key's last
    name), ``"other"`` (some key path), ``"file"`` (a whole-file error) or ``""`` (none)."""
    message = message.removeprefix(f"workbench: error: {design}: ")
    leaves = {re.split(r"[.\[]", key.rsplit(".", 1)[-1])[0] for key in keys if key}
    if any(leaf and leaf in message for leaf in leaves):
        return "mutated"
    if (_KEY.search(message) or message.split(":")[0].split(" ")[0] in SECTIONS
            or any(f"in [{section}" in message for section in SECTIONS)):
        return "other"
    return "file" if any(marker in message for marker in FILE_LEVEL) else ""


def nonfinite_claims(results: dict) -> list[str]:
    """The claimed numbers of a results.json that are NaN or an impossible infinity: those of
    :func:`workbench.plausibility.implausible_numbers` and every number of the plant parameters, the sizing, the
    controller parameters, the spec limits, the Monte Carlo study and the comparison outcomes."""
    found = list(implausible_numbers(results))

    def walk(value, where):
        value = restore_json(value)
        if isinstance(value, dict):
            for key, item in value.items():
                walk(item, f"{where}.{key}")
        elif isinstance(value, list):
            for k, item in enumerate(value):
                walk(item, f"{where}[{k}]")
        elif isinstance(value, float) and not math.isfinite(value):
            found.append(f"{where} = {value}")

    walk(results.get("plant", {}).get("parameters", {}), "plant.parameters")
    walk([step.get("value") for step in results.get("sizing") or []], "sizing")
    walk([{key: p.get(key) for key in ("value", "lower", "upper")} for p in results["controller"]["parameters"]],
         "controller.parameters")
    walk([spec.get("limit") for spec in results.get("specs", [])], "specs.limit")
    # an unstable draw is infinitely far from its limits: the normalized measures (worst, the worst draw's) may be inf
    study = {key: value for key, value in (results.get("monte_carlo") or {}).items() if key != "worst"}
    if isinstance(study.get("worst_draw"), dict):
        study["worst_draw"] = {key: value for key, value in study["worst_draw"].items() if key != "normalized"}
    walk(study, "monte_carlo")
    walk((results.get("comparison") or {}).get("outcomes", []), "comparison.outcomes")
    return found


def leftovers(folder: Path) -> list[str]:
    """Staging (``.NAME.new-*``) and retired (``.NAME.old-*``) folders and ``*.tmp`` files under ``folder``."""
    return sorted(str(path.relative_to(folder)) for path in folder.rglob("*") if _LEFTOVER.search(path.name))


def problems(mutant: Mutant, design: Path, output: Path, code: int, stderr: str) -> list[tuple[str, str]]:
    """``(category, detail)`` for every invariant the run broke; ``output`` is the ``-o`` folder, whose parent holds
    nothing but the design and the output."""
    found = []
    if "Traceback" in stderr:
        found.append(("traceback", stderr.strip().splitlines()[-1][:200]))
    if code == 3:
        found.append(("exit 3", stderr.strip()[-300:]))
    elif code not in (0, 1, 2):
        found.append(("unexpected exit code", f"{code}: {stderr.strip()[-200:]}"))
    lines = stderr.strip().splitlines()
    if code == 2:
        message = lines[-1] if lines else ""
        if len(lines) != 1:
            found.append(("message not one line", f"{len(lines)} lines: {stderr[:200]!r}"))
        if not message.startswith(f"workbench: error: {design}: "):
            found.append(("message does not name the file", message[:200]))
        elif not names_key(message, mutant.keys, design):
            found.append(("message names no key", message[:200]))
    if code in (0, 1):
        try:
            results = json.loads((output / "results.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            found.append(("no results.json", str(error)[:200]))
        else:
            found.extend(("non-finite claimed number", line) for line in nonfinite_claims(results)[:3])
    found.extend(("leftover temp file", name) for name in leftovers(output.parent))
    return found
