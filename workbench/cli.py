"""The ``workbench`` command line. The only module that knows about argv, exit codes and the terminal.

Exit codes: 0 every hard spec met; 1 a hard spec failed or the problem is infeasible (the report
is still written); 2 bad input (one line on stderr, no traceback; a bad command line too); 3 an
internal error (a bug: one line on stderr, please report it); 130 interrupted (Ctrl-C: one line
``workbench: interrupted``, at any moment, the lazy imports of the numerical libraries included;
a report being written is left as it was). A closed output pipe (``workbench list | head -1``)
ends the command quietly with exit code 0, as the reader asked for no more.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import signal
import sys
import warnings
from pathlib import Path

from workbench import __version__
from workbench.errors import (
    DesignFileError,
    ImplausibleResultError,
    ResultsError,
    WorkbenchError,
    did_you_mean,
)


def _entry_point() -> bool:
    """This process is the ``workbench`` console script or ``python -m workbench`` (not a program importing main)."""
    script = (sys.argv[:1] or [""])[0]
    name, folder = os.path.basename(script), os.path.basename(os.path.dirname(script))
    return os.path.splitext(name)[0] == "workbench" or (name == "__main__.py" and folder == "workbench")


def _quiet_interrupt(signum, frame) -> None:
    """Ctrl-C where nothing needs unwinding (the CLI still loading, the command done): one line, exit 130."""
    try:
        sys.stdout.flush()
    except Exception:  # noqa: BLE001 -- a closed pipe or stream: nothing more can be said there
        pass
    if not _STATE["interrupted"]:
        os.write(2, b"workbench: interrupted\n")
    os._exit(130)


def _interrupt(signum, frame) -> None:
    """Ctrl-C while a command runs (SIGINT, then SIGALRM): raise KeyboardInterrupt, and again every 0.1 s until it
    reaches :func:`main`, so that a library that catches it (CasADi's IPOPT interface logs it and returns) cannot
    swallow it. From the first Ctrl-C on stderr is muted (no library's own interrupt messages or tracebacks) until
    main prints the one line; main's own frame is never interrupted, so its handler runs to the end."""
    if _STATE["handled"]:
        return
    if not _STATE["sigint"]:
        _STATE["sigint"] = True
        _mute_stderr()
        if hasattr(signal, "setitimer"):
            signal.signal(signal.SIGALRM, _interrupt)
            signal.setitimer(signal.ITIMER_REAL, 0.1, 0.1)
    if frame is not None and frame.f_code is main.__code__:
        return  # main raises it itself where it checks
    raise KeyboardInterrupt


def _mute_stderr() -> None:
    try:
        sys.stderr.flush()
        saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
        os.close(null)
        _STATE["stderr"] = saved
    except (AttributeError, OSError, ValueError):
        pass


def _unmute_stderr() -> None:
    saved = _STATE.pop("stderr", None)
    if saved is not None:
        try:
            sys.stderr.flush()  # what was written meanwhile goes to /dev/null
        except (OSError, ValueError):
            pass
        os.dup2(saved, 2)
        os.close(saved)


#: per run of :func:`main`: ``sigint`` Ctrl-C was pressed, ``handled`` main is handling it, ``interrupted`` the one
#: line was printed, ``outputs`` the report folders the command writes
_STATE = {"sigint": False, "handled": False, "interrupted": False, "outputs": []}
#: the console script is quiet on Ctrl-C from its first import to its last instruction (``main`` lets the interrupt
#: unwind while a command runs, so that report writes clean up after themselves)
ENTRY_POINT = _entry_point()
if ENTRY_POINT:
    signal.signal(signal.SIGINT, _quiet_interrupt)


def models() -> tuple[type, ...]:
    """The public building blocks, in the order an engineer assembles them (imported here: ``--help`` stays light)."""
    from workbench import controllers, plants
    return (
        plants.FourWayValve, plants.ThreeWayValve, plants.StaticValve, plants.FirstOrderValve,
        plants.SecondOrderValve, plants.SymmetricCylinder, plants.AsymmetricCylinder, plants.RotaryActuator,
        plants.MassLoad, plants.Fluid, plants.ValveControlledServo,
        controllers.PID, controllers.VelocityFeedForward, controllers.AccelerationFeedForward, controllers.PreFilter,
        controllers.VelocityFeedback, controllers.AccelerationFeedback, controllers.PressureFeedback,
        controllers.ServoController,
    )


DESIGN_FOLDERS = (Path("designs"), Path("designs") / "examples")


def design_kinds() -> dict[type, tuple[str, str]]:
    """Each model's place in a design file: ``(table, kind)`` — the table it is written in and the ``kind`` that
    names it there ("" where the table takes no kind)."""
    from workbench import controllers, plants
    from workbench.design import ACTUATORS, DYNAMICS, FEEDBACKS, FEEDFORWARDS, VALVES
    places = {cls: ("plant.valve", kind) for kind, cls in VALVES.items()}
    places.update({cls: ("plant.valve.dynamics", kind) for kind, cls in DYNAMICS.items()})
    places.update({cls: ("plant.actuator", kind) for kind, cls in ACTUATORS.items()})
    places.update({cls: ("controller.feedforward", kind) for kind, cls in FEEDFORWARDS.items()})
    places.update({cls: ("controller.feedbacks", kind) for kind, cls in FEEDBACKS.items()})
    places.update({plants.MassLoad: ("plant.load", ""), plants.Fluid: ("plant.fluid", ""),
                   plants.ValveControlledServo: ("plant", ""), controllers.PID: ("controller.pid", ""),
                   controllers.PreFilter: ("controller.prefilter", ""), controllers.ServoController: ("controller", "")})
    return places


def model_entry(model: type) -> dict:
    """A model as data: its class, design-file table and kind, summary and parameters (default, unit, tunable)."""
    from workbench.design import UNITS
    table, kind = design_kinds().get(model, ("", ""))
    units = UNITS.get(model, {})
    tunable = getattr(model, "parameter_units", {})
    parameters = []
    for field in dataclasses.fields(model):
        if field.default is not dataclasses.MISSING:
            default = field.default if isinstance(field.default, (int, float, str, bool, type(None))) else repr(field.default)
        elif field.default_factory is not dataclasses.MISSING:
            default = f"{field.default_factory.__name__}()"
        else:
            default = None
        parameters.append({"name": field.name, "required": default is None and field.default is dataclasses.MISSING
                           and field.default_factory is dataclasses.MISSING, "default": default,
                           "unit": units.get(field.name), "tunable": field.name in tunable})
    return {"class": model.__name__, "table": table, "kind": kind,
            "summary": (model.__doc__ or "").strip().splitlines()[0], "parameters": parameters}


def describe(model: type) -> str:
    """One block of text: the model's summary line, where a design file writes it, and its parameters (with units
    where the design file has them)."""
    entry = model_entry(model)
    place = f" [{entry['table']}]" + (f' kind = "{entry["kind"]}"' if entry["kind"] else "") if entry["table"] else ""
    lines = [f"{entry['class']}{place}: {entry['summary']}"]
    for parameter in entry["parameters"]:
        if parameter["required"]:
            default = " (required)"
        else:
            default = f" = {parameter['default']!r}" if not isinstance(parameter["default"], str) or not \
                parameter["default"].endswith("()") else f" = {parameter['default']}"
        unit = f" [{parameter['unit'] or '-'}]" if parameter["unit"] is not None else ""
        lines.append(f"    {parameter['name']}{default}{unit}{' tunable' if parameter['tunable'] else ''}")
    return "\n".join(lines)


def describe_spec(cls) -> str:
    """The spec's kind, unit and sense, and its keys beside ``limit`` and ``hard`` (with units or choices)."""
    from workbench import specs
    from workbench.design import SPEC_FIELDS
    summary = (cls.__doc__ or "").strip().splitlines()[0]
    units = SPEC_FIELDS.get(cls.kind, {})
    choices = {"at": f"{specs.frequency.EVERY!r}, 'valve_input', 'position_feedback' or a feedback's name",
               "channel": " or ".join(repr(c) for c in specs.frequency.CHANNELS)}
    keys = []
    for field in dataclasses.fields(cls):
        if field.name in ("limit", "hard"):
            continue
        default = "required" if field.default is dataclasses.MISSING else f"default {field.default!r}"
        kind = f"[{units[field.name]}]" if field.name in units else choices.get(field.name, "")
        keys.append(f"{field.name} {kind} ({default})".replace("  ", " "))
    listed = f"; keys: {', '.join(keys)}" if keys else ""
    return f"spec {cls.kind} [{cls.unit or '-'}, {cls.sense}]: {summary.rstrip('.')}{listed}"


def describe_contenders() -> list[str]:
    """The ``[[comparison.controllers]]`` kinds with their keys and units (pairs and integers in words)."""
    from workbench.design import CONTENDER_KEYS
    extra = {"adaptive_backstepping_sliding_mode": "bulk_modulus_range [Pa, Pa] (required), leakage_range [-, -]",
             "linear_mpc": "horizon (integer), preview (true/false), pressure_limits [Pa, Pa], position_limits [m, m]",
             "nonlinear_mpc": "horizon (integer), substeps (integer), preview (true/false), pressure_limits [Pa, Pa], "
                              "position_limits [m, m]"}
    blocks = []
    for kind, keys in CONTENDER_KEYS.items():
        listed = ", ".join(f"{key} [{unit or '-'}]" for key, unit in keys.items())
        blocks.append(f"comparison controller {kind}: {listed}" + (f", {extra[kind]}" if kind in extra else ""))
    return blocks


class Terminal:
    """Where output goes: progress and errors to stderr, results to stdout; ``quiet`` silences progress."""

    def __init__(self, quiet: bool):
        self.quiet = quiet

    def progress(self, message: str) -> None:
        if not self.quiet:
            print(f"workbench: {message}", file=sys.stderr, flush=True)

    @staticmethod
    def warn(message: str) -> None:
        """A warning about the design or its results, shown even when quiet."""
        print(f"workbench: warning: {message}", file=sys.stderr, flush=True)

    @staticmethod
    def out(text: str) -> None:
        print(text)


def _writes(directory) -> None:
    """Note a report folder the command is about to write: an interrupt removes what its write left half done."""
    _STATE["outputs"].append(Path(directory))


def _clean_interrupted_writes() -> None:
    """After Ctrl-C: remove this process's staging and retired siblings of the report folders it was writing
    (:func:`workbench.report.folder.clean_leftovers`; each write cleans up after itself, this catches a second
    Ctrl-C during that cleanup). Nothing is imported for a command that wrote no report."""
    folder = sys.modules.get("workbench.report.folder")
    if folder is None:
        return
    for directory in _STATE["outputs"]:
        try:
            folder.clean_leftovers(Path(os.path.realpath(directory)))
        except OSError:
            pass


def _number(value) -> str:
    """4 significant digits; the JSON strings "inf"/"nan" as they are, "—" for a measure not defined (None)."""
    return "—" if value is None else value if isinstance(value, str) else f"{value:.4g}"


def _results_summary(results: dict) -> str:
    """The terminal verdict: the headline of the worst scenario, every certified row (closed-loop stability
    included), the Monte Carlo check, an infeasible tune's conflicting specs and parameters left at a bound."""
    loop = results["loop"]
    lines = [f"{results['design']['name']}: {'PASS' if results['passed'] else 'FAIL'}",
             f"  worst scenario {loop.get('scenario', '')}: K_v = {_number(loop['K_v'])} 1/s, "
             f"gain margin = {_number(loop['gain_margin_db'])} dB at {loop.get('gain_margin_at', 'valve_input')}, "
             f"phase margin = {_number(loop['phase_margin_deg'])} deg at {loop.get('phase_margin_at', 'valve_input')}, "
             f"bandwidth = {_number(loop['bandwidth_rad_s'])} rad/s, "
             f"static stiffness = {_number(loop['static_stiffness_N_per_m'])} N/m"]
    for spec in results["specs"]:
        where = f" [{spec['at']}]" if spec.get("at") else ""
        measured = (("stable" if spec["passed"] else "UNSTABLE") if spec["kind"] == "closed_loop_stable"
                    else f"{_number(spec['value'])} vs {_number(spec['limit'])} {spec['unit']}")
        lines.append(f"  {'ok  ' if spec['passed'] else 'FAIL'} {spec['kind']:20s} {spec['scenario']:12s} "
                     f"{measured} ({'hard' if spec['hard'] else 'soft'}){where}")
    study = results.get("monte_carlo")
    if study is not None:
        if "error" in study:
            lines.append(f"  FAIL monte_carlo: {study['error']}")
        else:
            lines.append(f"  {'ok  ' if study['meets_requirement'] else 'FAIL'} monte_carlo          "
                         f"{study['passed']}/{study['draws']} draws pass ({_percent(study['pass_rate'])}, "
                         f"95 % interval {_percent(study['confidence_interval'][0])}–"
                         f"{_percent(study['confidence_interval'][1])}) vs {_percent(study['required_pass_rate'])} "
                         "required")
            worst = study["worst_draw"]
            if worst is not None and not worst["passed"]:
                drawn = ", ".join(f"{name} = {_number(value)}" for name, value in worst["parameters"].items())
                lines.append(f"       worst draw {worst['index']} ({drawn}) fails {', '.join(worst['failed'])}")
            if study.get("robust"):
                lines.append(f"       robust tuning: pass rate {_percent(study['robust']['before_pass_rate'])} before, "
                             f"{_percent(study['pass_rate'])} after; {study['robust']['message']}")
    tuning = results.get("tuning")
    if tuning is not None and not tuning["success"]:
        message = tuning["message"]
        lines.append(f"  {message}" if message.startswith("infeasible") else f"  infeasible: {message}")
        if tuning["conflicting"]:
            lines.append(f"  conflicting specs: {', '.join(tuning['conflicting'])}")
    if tuning is not None and tuning.get("at_bounds"):
        lines.append(f"  note: tuned parameter(s) ended at a bound: {', '.join(tuning['at_bounds'])}")
    advice = results.get("advice")
    if advice and advice["remedies"]:
        lines.append("  ways forward (each re-tuned and certified; see the report):")
        for remedy in advice["remedies"]:
            measured = ", ".join(f"{v['kind']} {_number(v['value'])} {v['unit']}" for v in remedy["verdicts"])
            outcome = "would pass      " if remedy["passed"] else "would still fail"
            lines.append(f"    {outcome} {remedy['change']}" + (f" ({measured})" if measured else ""))
    return "\n".join(lines)


def _percent(value) -> str:
    return value if isinstance(value, str) else f"{100 * value:.1f} %"


def _write_design_report(results: dict, directory: Path, terminal: Terminal) -> None:
    """``results.json`` and ``index.html`` of a design run (:func:`workbench.report.write_report`)."""
    from workbench.report import write_report
    _writes(directory)
    write_report(results, directory, with_results=True)
    terminal.progress(f"wrote {directory / 'index.html'} and {directory / 'results.json'}")


#: the design-file section behind each stage of :func:`workbench.run.run_design`, by its progress line's start
STAGE_KEYS = (("robust tuning", "monte_carlo.robust"), ("tuning", "tuner"), ("Monte Carlo", "monte_carlo"),
              ("comparing", "comparison"), ("simulating the nonlinear step", "scenarios.step"))


def _stage_key(progress: str) -> str:
    """``"comparison (while comparing ...)"``: the section a run's last progress line is about (default scenarios)."""
    key = next((key for start, key in STAGE_KEYS if progress.startswith(start)), "scenarios")
    return f"{key} (while {progress})" if progress else key


def command_run(arguments, terminal: Terminal, tune: bool) -> int:
    """``tune`` / ``analyse``: the report folder is checked before the run; a passing run whose numbers include a
    NaN or an impossible infinity is refused (:mod:`workbench.plausibility`), a failing one lists them as warnings
    beside the design's own (:mod:`workbench.plants.sanity`) in the results, the report and on stderr. A solver
    that gives up on the design's numbers is bad input naming the file and the section it was running."""
    from workbench.design import load_design
    from workbench.report.folder import check_output_folder
    from workbench.run import certified_results
    design = load_design(arguments.design)
    directory = Path(arguments.output) if arguments.output else Path("reports") / design.name
    check_output_folder(directory)
    if tune and not any(p.tunable for p in design.controller.parameters):
        raise DesignFileError(f"{design.source}: no controller parameter has bounds, so there is nothing to tune; "
                              "give a gain as { value = ..., bounds = [low, high] } or run `workbench analyse`")
    stage = []

    def progress(message: str) -> None:
        stage.append(message)
        terminal.progress(message)
    try:
        results = certified_results(design, tune, progress, advice=not arguments.no_advice)
    except (DesignFileError, ImplausibleResultError):
        raise
    except WorkbenchError as error:  # a solver that gave up on this design's numbers: name the file and the section
        raise DesignFileError(f"{design.source}: {_stage_key(stage[-1] if stage else '')}: {error}") from error
    _write_design_report(results, directory, terminal)
    for warning in results["warnings"]:
        terminal.warn(warning)
    terminal.out(json.dumps(results, indent=1, ensure_ascii=False) if arguments.json else _results_summary(results))
    return 0 if results["passed"] else 1


def command_size(arguments, terminal: Terminal) -> int:
    from workbench.design import load_design
    design = load_design(arguments.design)
    if design.sizing is None:
        raise DesignFileError(f"{arguments.design}: has no [requirements] to size from")
    if arguments.json:
        terminal.out(json.dumps([dataclasses.asdict(step) for step in design.sizing.steps], indent=1))
    else:
        for step in design.sizing.steps:
            note = f"   [{step.note}]" if step.note else ""
            terminal.out(f"{step.symbol:15s} = {step.value:11.4g} {step.unit:11s} {step.formula}  ({step.reference}){note}")
    return 0


def _reproductions() -> dict[str, Path]:
    """Design files with [[published]] values and example scripts (``designs/examples/*.py``), by name."""
    from workbench.design import load_design
    found = {}
    for folder in DESIGN_FOLDERS:
        for path in sorted(folder.glob("*.toml")):
            design = load_design(path)
            if design.published:
                found[design.name] = path
        if folder.name == "examples":
            found.update({path.stem: path for path in sorted(folder.glob("*.py"))})
    return found


def _reproduce(path: Path, directory: Path | None, terminal: Terminal) -> tuple[str, list[dict]]:
    """The title and the rows of one reproduction; with ``directory``, its report is written there too."""
    from workbench.design import load_design
    from workbench.report import write_example_report
    from workbench.reproduction import run_example
    from workbench.run import run_design
    from workbench.serialization import finite_json
    if path.suffix == ".py":
        report = run_example(path)
        if directory is not None:
            _writes(directory)
            terminal.progress(f"wrote {write_example_report(report, directory)}")
        return report.title, report.to_json()["rows"]
    design = load_design(path)
    results = finite_json(run_design(design, tune=design.tuner.enabled, progress=terminal.progress))
    if directory is not None:
        _write_design_report(results, directory, terminal)
    return design.title, results["reproduction"]


def _reproduction_summary(counts: dict[str, dict]) -> str:
    """One line: reproductions run, rows, ok, explained discrepancies, failed (and which reproductions failed)."""
    total = {key: sum(count[key] for count in counts.values()) for key in ("rows", "ok", "explained", "failed")}
    failed = [name for name, count in counts.items() if count["failed"]]
    return (f"{len(counts)} reproduction{'' if len(counts) == 1 else 's'} run: {total['rows']} rows, {total['ok']} ok, "
            f"{total['explained']} explained discrepanc{'y' if total['explained'] == 1 else 'ies'}, "
            f"{total['failed']} failed" + (f" (in {', '.join(failed)})" if failed else ""))


def command_reproduce(arguments, terminal: Terminal) -> int:
    """Run the reproductions, print their rows and a summary line; write each page and the folder's index.html.
    Exit 1 if a row failed (it differs with no explanation recorded, or was not computed)."""
    from workbench.reproduction import tally
    from workbench.serialization import finite_json
    available = _reproductions()
    names = sorted(available) if arguments.all or not arguments.names else arguments.names
    unknown = [name for name in names if name not in available]
    if unknown:
        suggestion = did_you_mean(unknown[0], available)
        listed = f" (available: {sorted(available)})" if suggestion else f"; available: {sorted(available)}"
        raise DesignFileError(f"no reproduction called {unknown[0]!r}{suggestion}{listed}")
    folder = None if arguments.no_report else Path(arguments.output or Path("reports") / "reproductions")
    titles, rows = {}, {}
    for name in names:
        terminal.progress(f"reproducing {name}")
        titles[name], rows[name] = _reproduce(available[name], None if folder is None else folder / name, terminal)
    counts = {name: tally(table) for name, table in rows.items()}
    if folder is not None:
        from workbench.report import write_reproductions_index
        entries = [{"name": name, "title": titles[name], "file": str(available[name]), "href": f"{name}/index.html",
                    **counts[name]} for name in rows]
        terminal.progress(f"wrote {write_reproductions_index(entries, folder)}")
    if arguments.json:
        terminal.out(json.dumps(finite_json(rows), indent=1, ensure_ascii=False))
    else:
        for name, table in rows.items():
            terminal.out(f"{name}")
            terminal.out(f"  {'quantity':60s} {'published':>11s} {'computed':>11s} {'rel.err':>8s}  ok")
            for row in table:
                computed = "-" if row["computed"] is None else f"{row['computed']:11.4g}"
                error = "-" if row["rel_error"] is None else f"{row['rel_error']:8.2%}"
                terminal.out(f"  {row['quantity']:60s} {row['published']:11.4g} {computed:>11s} {error:>8s}  "
                             f"{'yes' if row['ok'] else 'NO '} {row['note']}")
    summary = _reproduction_summary(counts)
    if arguments.json:
        terminal.progress(summary)  # stdout is the JSON alone
    else:
        terminal.out(summary)
    # a row that is not ok must explain itself; an unexplained failure is a failed reproduction
    return 1 if any(count["failed"] for count in counts.values()) else 0


def command_baseline(arguments, terminal: Terminal) -> int:
    """Re-tune each design and compare with its committed baseline (exit 1 on drift); ``--update`` rewrites it."""
    from workbench import baselines
    from workbench.design import load_design
    folder = Path(arguments.folder)
    drifted = False
    for name in arguments.designs:
        design = load_design(name)
        terminal.progress(f"tuning {design.name}")
        tuned = baselines.tune(design)
        if arguments.update:
            terminal.out(f"{design.name}: wrote {baselines.update(design, tuned, folder)}")
            continue
        lines = baselines.drift(baselines.load(baselines.path_of(design, folder)), tuned)
        drifted = drifted or bool(lines)
        terminal.out(f"{design.name}: {'DRIFT' if lines else 'matches its baseline'}")
        for line in lines:
            terminal.out(f"  {line}")
    return 1 if drifted else 0


def command_report(arguments, terminal: Terminal) -> int:
    from workbench.report import write_report
    path = Path(arguments.results)
    if not path.is_file():
        raise DesignFileError(f"{path}: no such results file")
    try:
        results = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise DesignFileError(f"{path}: not a results.json file ({error})") from error
    if not isinstance(results, dict):
        raise DesignFileError(f"{path}: not a workbench results file (a JSON object is expected)")
    directory = Path(arguments.output) if arguments.output else path.parent
    try:
        write_report(results, directory)
    except ResultsError as error:
        raise DesignFileError(f"{path}: {error}") from error
    terminal.progress(f"wrote {directory / 'index.html'}")
    return 0 if results.get("passed") else 1


#: ``workbench list TOPIC``: the blocks each topic shows
LIST_TOPICS = ("plants", "controllers", "specs", "comparison")


#: the most points of a `workbench tradeoff` sweep (each a tune)
MAX_TRADEOFF_POINTS = 50


def command_tradeoff(arguments, terminal: Terminal) -> int:
    """``tradeoff``: :func:`workbench.run.tradeoff_front`, printed as a table (or JSON)."""
    from workbench import specs
    from workbench.design import load_design
    from workbench.run import tradeoff_front
    from workbench.serialization import finite_json
    design = load_design(arguments.design)
    cls = specs.SPECS.get(arguments.spec)
    if cls is None:
        raise DesignFileError(f"--spec {arguments.spec!r}: not a spec kind{did_you_mean(arguments.spec, specs.SPECS)}")
    if len(arguments.limits) > MAX_TRADEOFF_POINTS:
        raise DesignFileError(f"--limits: {len(arguments.limits)} points; at most {MAX_TRADEOFF_POINTS}")
    limits = [_quantity_argument("--limits", text, cls.unit) for text in arguments.limits]
    terminal.progress(f"tuning {len(limits)} point(s) of {arguments.spec}")
    rows = tradeoff_front(design, arguments.spec, limits, arguments.measure)
    if arguments.json:
        terminal.out(json.dumps(finite_json(rows), indent=1, ensure_ascii=False))
        return 0
    kinds = [kind for kind in rows[0]["measured"] if kind != "closed_loop_stable"] if rows else []
    lines = [f"{design.name}: {arguments.spec} limit swept" + (f", {arguments.measure} traced" if arguments.measure
                                                              else ""),
             "  " + "  ".join(f"{name:>16s}" for name in [f"{arguments.spec} limit", "met", "K_v", *kinds])]
    for row in rows:
        cells = [_number(row["limit"]), "yes" if row["success"] else "no", _number(row["K_v"]),
                 *(_number(row["measured"][kind]) for kind in kinds)]
        lines.append("  " + "  ".join(f"{cell:>16s}" for cell in cells))
    terminal.out("\n".join(lines))
    return 0


def command_schema(arguments, terminal: Terminal) -> int:
    """``schema``: the JSON Schema of design files (:mod:`workbench.schema`)."""
    from workbench.schema import design_schema
    terminal.out(json.dumps(design_schema(), indent=1, ensure_ascii=False))
    return 0


def command_export(arguments, terminal: Terminal) -> int:
    """``export``: the designed controller as a parameter sheet (csv, json) or its sampled law (c, st)."""
    from workbench.export import write_export
    sample_time = (None if arguments.sample_time is None
                   else _quantity_argument("--sample-time", arguments.sample_time, "s"))
    for path in write_export(Path(arguments.results), arguments.format, Path(arguments.output), sample_time):
        terminal.progress(f"wrote {path}")
    return 0


def _quantity_argument(option: str, text: str, unit: str) -> float:
    """A command-line quantity in SI: a bare number is SI (as in a design file), else a string with a unit."""
    from workbench.units import UnitError, to_si
    try:
        number = float(text)
    except ValueError:
        number = None
    try:
        return to_si(text if number is None else number, unit)
    except UnitError as error:
        raise DesignFileError(f"{option} {text!r}: {error}") from error


def command_list(arguments, terminal: Terminal) -> int:
    from workbench import specs
    topic = getattr(arguments, "topic", None)
    chosen = [model for model in models()
              if topic in (None, "plants" if model.__module__.startswith("workbench.plants") else "controllers")]
    spec_classes = list(specs.SPECS.values()) if topic in (None, "specs") else []
    if getattr(arguments, "json", False):
        listing = {"models": [model_entry(model) for model in chosen],
                   "specs": [{"kind": cls.kind, "unit": cls.unit, "sense": cls.sense,
                              "summary": (cls.__doc__ or "").strip().splitlines()[0]} for cls in spec_classes]}
        terminal.out(json.dumps(listing, indent=1, ensure_ascii=False))
        return 0
    blocks = [describe(model) for model in chosen] + [describe_spec(cls) for cls in spec_classes]
    if topic in (None, "comparison"):
        blocks += describe_contenders()
    terminal.out("\n\n".join(blocks))
    return 0


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2) and a "did you mean" for a misspelt choice (a command, a list topic)."""

    def error(self, message: str):
        hint = f"see '{self.prog} --help'"
        invalid = re.search(r"invalid choice: '?([^'\s]+)'?", message)
        if invalid:
            choices = [choice for action in self._actions if action.choices for choice in action.choices]
            message = re.sub(r"\s*\(choose from .*\)$", "", message) + did_you_mean(invalid[1], choices)
            hint = f"choose from {', '.join(map(str, choices))}; {hint}"
        self.exit(2, f"{self.prog}: error: {message} ({hint})\n")


QUIET = "no progress lines on stderr (warnings and errors still show)"
EPILOG = """\
exit codes: 0 every hard spec met (or the command succeeded), 1 a hard spec failed or the problem
is infeasible (the report is still written; reproduce: a row differs unexplained),
2 bad input (one line naming the file, the key, the value and the valid choices), 3 an internal
error (a bug), 130 interrupted (Ctrl-C). A closed output pipe (workbench list | head -1) ends the
command quietly with 0.

Numbers in design files are SI; strings carry units ("210 bar", "90 L/min", "50 Hz").
`workbench list` shows every kind with its parameters and units."""


def build_parser() -> argparse.ArgumentParser:
    """The command line: one sub-parser per command, each argument with its help (a new command adds a block)."""
    parser = ArgumentParser(prog="workbench", description="Controller design for electro-hydraulic servos: size, "
                            "tune and certify a design file,\nreproduce the textbook examples.", epilog=EPILOG,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"workbench {__version__}",
                        help="print the version and exit")
    commands = parser.add_subparsers(dest="command", required=True, title="commands", metavar="COMMAND")
    for name, help_text, tune in (("tune", "size (if requirements are given), tune, certify, write the report", True),
                                  ("analyse", "certify the design with its given gains and write the report "
                                              "(also spelt analyze)", False)):
        command = commands.add_parser(name, help=help_text, description=help_text[0].upper() + help_text[1:] + ".",
                                      aliases=["analyze"] if name == "analyse" else [])
        command.add_argument("design", help="TOML design file (see designs/rydberg_appendix1.toml)")
        command.add_argument("-o", "--output", metavar="DIR",
                             help="report folder for index.html and results.json (default reports/<design name>/); "
                                  "an existing one may hold nothing but an earlier report")
        command.add_argument("--json", action="store_true", help="print results.json to stdout instead of the summary")
        command.add_argument("--no-advice", action="store_true",
                             help="when a hard spec fails, skip trying the remedies (each a re-tune and certificate)")
        command.add_argument("--quiet", action="store_true", help=QUIET)
        command.set_defaults(run=lambda a, t, tune=tune: command_run(a, t, tune))
    size = commands.add_parser("size", help="the Appendix-1 sizing derivation only",
                               description="Print the Appendix-1 sizing derivation of a design's [requirements].")
    size.add_argument("design", help="TOML design file with a [requirements] section")
    size.add_argument("--json", action="store_true", help="print the sizing steps as JSON")
    size.add_argument("--quiet", action="store_true", help=QUIET)
    size.set_defaults(run=command_size)
    reproduce = commands.add_parser(
        "reproduce", help="run the textbook reproductions: published vs computed",
        description="Run the design files with [[published]] values and the example scripts in designs/examples/, "
                    "print published vs computed and a summary line, write each one's page and an index.html "
                    "linking them. Exit 1 only if a row differs with no explanation recorded (or "
                    "was not computed).")
    reproduce.add_argument("names", nargs="*", metavar="NAME",
                           help="design or example script name, e.g. rydberg_4_1_1 (default: all)")
    reproduce.add_argument("--all", action="store_true", help="run every reproduction (the default without NAME)")
    reproduce.add_argument("--json", action="store_true",
                           help="print the rows as JSON, by name (the summary line goes to stderr)")
    reproduce.add_argument("-o", "--output", metavar="DIR",
                           help="report folder (default reports/reproductions/): DIR/NAME/index.html for each and "
                                "DIR/index.html linking them")
    reproduce.add_argument("--no-report", action="store_true", help="print the rows only, write no pages")
    reproduce.add_argument("--quiet", action="store_true", help=QUIET)
    reproduce.set_defaults(run=command_reproduce)
    baseline = commands.add_parser(
        "baseline", help="re-tune designs and compare with their committed tuned results",
        description="Re-tune each design and compare with its committed baseline (exit 1 on drift).")
    baseline.add_argument("designs", nargs="+", metavar="DESIGN", help="TOML design file(s)")
    baseline.add_argument("--update", action="store_true", help="rewrite the baselines instead of comparing")
    baseline.add_argument("--folder", default=str(Path("tuning") / "baselines"), metavar="DIR",
                          help="baseline folder (default tuning/baselines/)")
    baseline.add_argument("--quiet", action="store_true", help=QUIET)
    baseline.set_defaults(run=command_baseline)
    report = commands.add_parser("report", help="re-render index.html from a results.json",
                                 description="Re-render index.html from a results.json (exit 1 if it records a "
                                             "failed hard spec).")
    report.add_argument("results", metavar="RESULTS.json", help="results.json written by `workbench tune` or `analyse`")
    report.add_argument("-o", "--output", metavar="DIR",
                        help="folder for index.html (default: the folder of RESULTS.json)")
    report.add_argument("--quiet", action="store_true", help=QUIET)
    report.set_defaults(run=command_report)
    listing = commands.add_parser("list", help="plants, controllers and specs with their parameters and units",
                                  description="The plants, controllers, specs and comparison controllers a design "
                                              "file may name, with their parameters, units and defaults.")
    listing.add_argument("topic", nargs="?", choices=LIST_TOPICS, metavar="TOPIC",
                         help=f"show only one of: {', '.join(LIST_TOPICS)} (default: everything)")
    listing.add_argument("--json", action="store_true",
                         help="the models (class, design-file table and kind, parameters with units) and specs as JSON")
    listing.add_argument("--quiet", action="store_true", help="accepted for symmetry: list prints no progress")
    listing.set_defaults(run=command_list)
    front = commands.add_parser(
        "tradeoff", help="what the plant allows: one spec's limit swept, another spec's certified value traced",
        description="Sweep the limit of one of the design's specs (each point a certified tune from the previous "
                    "one) and print the certified value of every spec at each point, with the --measure spec set "
                    "aside (soft) so that its values trace the front, e.g. static stiffness against gain margin.")
    front.add_argument("design", help="TOML design file")
    front.add_argument("--spec", required=True, help="the spec kind whose limit is swept, e.g. gain_margin")
    front.add_argument("--limits", required=True, nargs="+", metavar="LIMIT",
                       help="the limits, in the spec's unit or with one (\"6 dB\", \"45 deg\"); at most 50")
    front.add_argument("--measure", help="the spec kind set aside and traced, e.g. static_stiffness")
    front.add_argument("--json", action="store_true", help="print the points as JSON")
    front.add_argument("--quiet", action="store_true", help=QUIET)
    front.set_defaults(run=command_tradeoff)
    schema = commands.add_parser("schema", help="print the JSON Schema of design files",
                                 description="Print the JSON Schema (draft 2020-12) of design files, built from the "
                                             "loader's own tables: every key with its type, units, kinds and "
                                             "limits (for editors and validators of the parsed TOML).")
    schema.add_argument("--quiet", action="store_true", help="accepted for symmetry: schema prints no progress")
    schema.set_defaults(run=command_schema)
    export = commands.add_parser(
        "export", help="the designed controller as a parameter sheet (csv, json) or code (c, st)",
        description="Export the designed controller of a results.json: a parameter sheet with units (csv, json), "
                    "or its sampled control law as C99 (header and implementation) or IEC 61131-3 Structured "
                    "Text (c, st). The code is rebuilt from the design file the results name (refused if it "
                    "changed since the run).")
    export.add_argument("results", metavar="RESULTS.json", help="results.json written by `workbench tune` or `analyse`")
    export.add_argument("--format", required=True, choices=("c", "st", "csv", "json"), help="what to write")
    export.add_argument("-o", "--output", required=True, metavar="DIR",
                        help="folder for the exported files (not a report folder: a report folder holds only its report)")
    export.add_argument("--sample-time", metavar="TIME",
                        help='sample time of a continuous design\'s law for c and st, e.g. "1 ms" (a bare number is s)')
    export.add_argument("--quiet", action="store_true", help=QUIET)
    export.set_defaults(run=command_export)
    return parser


def _mute_output() -> None:
    """After a closed pipe: point stdout and stderr at /dev/null, so that flushing them at exit raises nothing."""
    null = os.open(os.devnull, os.O_WRONLY)
    for stream in (sys.stdout, sys.stderr):
        try:
            os.dup2(null, stream.fileno())
        except (AttributeError, OSError, ValueError):
            pass
    os.close(null)


def _interrupted(entry: bool) -> int:
    """The end of an interrupted command: stderr back, leftovers of report writes removed, one line, 130."""
    if entry:
        if hasattr(signal, "setitimer"):
            signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGINT, _quiet_interrupt)
        _unmute_stderr()
    _clean_interrupted_writes()
    print("workbench: interrupted", file=sys.stderr, flush=True)
    _STATE["interrupted"] = True
    return 130


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code.

    A closed pipe on stdout or stderr returns 0 without a word; Ctrl-C (:class:`KeyboardInterrupt`), while a
    command runs or while it imports the numerical libraries, prints ``workbench: interrupted`` and returns 130.
    In the console script (``argv`` None) an interrupt that a library catches is raised again (:func:`_interrupt`)
    and one before or after this function exits the same way (:func:`_quiet_interrupt`)."""
    _STATE.update(sigint=False, handled=False, interrupted=False, outputs=[])
    entry = ENTRY_POINT and argv is None
    if entry:
        signal.signal(signal.SIGINT, _interrupt)
    try:
        try:
            try:
                arguments = build_parser().parse_args(argv)
            except SystemExit:  # --help, --version, a bad command line: their text must reach a closed pipe now
                sys.stdout.flush()
                raise
            terminal = Terminal(getattr(arguments, "quiet", False))
            # numerical RuntimeWarnings (an overflow the checks then refuse by name) would break the one-line rule
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                code = arguments.run(arguments, terminal)
            if _STATE["sigint"]:
                raise KeyboardInterrupt  # a library caught it and carried on
            sys.stdout.flush()  # a closed pipe shows here, not at the interpreter's exit
            return code
        except Exception as error:
            if _STATE["sigint"]:  # a library turned the interrupt into an error of its own
                raise KeyboardInterrupt from error
            raise
    except KeyboardInterrupt:
        _STATE["handled"] = True
        return _interrupted(entry)
    except WorkbenchError as error:
        print(f"workbench: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (``| head``): it asked for no more, so no error either
        if entry:
            _mute_output()
        return 0
    except Exception as error:  # noqa: BLE001 -- a bug: one line, no traceback (WORKBENCH_DEBUG is not consulted)
        print(f"workbench: internal error: {type(error).__name__}: {error}", file=sys.stderr)
        return 3
    finally:
        if entry:
            signal.signal(signal.SIGINT, _quiet_interrupt)


if __name__ == "__main__":
    sys.exit(main())
