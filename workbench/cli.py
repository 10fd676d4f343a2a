"""The ``workbench`` command line. The only module that knows about argv, exit codes and the terminal.

Exit codes: 0 every hard spec met; 1 a hard spec failed or the problem is infeasible (the report
is still written); 2 bad input (one line on stderr, no traceback); 3 an internal error (a bug:
one line on stderr, please report it).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from workbench import __version__
from workbench.errors import (
    DesignFileError,
    ImplausibleResultError,
    ResultsError,
    WorkbenchError,
)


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


def describe(model: type) -> str:
    """One block of text: the model's summary line and its parameters (with units where the design file has them)."""
    from workbench.design import UNITS
    summary = (model.__doc__ or "").strip().splitlines()[0]
    units = UNITS.get(model, {})
    tunable = getattr(model, "parameter_units", {})
    lines = [f"{model.__name__}: {summary}"]
    for field in dataclasses.fields(model):
        if field.default is not dataclasses.MISSING:
            default = f" = {field.default!r}"
        elif field.default_factory is not dataclasses.MISSING:
            default = f" = {field.default_factory.__name__}()"
        else:
            default = " (required)"
        unit = f" [{units[field.name] or '-'}]" if field.name in units else ""
        lines.append(f"    {field.name}{default}{unit}{' tunable' if field.name in tunable else ''}")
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


def _number(value) -> str:
    """4 significant digits; the JSON strings "inf"/"nan" as they are."""
    return value if isinstance(value, str) else f"{value:.4g}"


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
    return "\n".join(lines)


def _percent(value) -> str:
    return value if isinstance(value, str) else f"{100 * value:.1f} %"


def _write_design_report(results: dict, directory: Path, terminal: Terminal) -> None:
    """``results.json`` and ``index.html`` of a design run (:func:`workbench.report.write_report`)."""
    from workbench.report import write_report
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
    from workbench.plausibility import implausible_numbers
    from workbench.report.folder import check_output_folder
    from workbench.run import run_design
    from workbench.serialization import finite_json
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
        results = finite_json(run_design(design, tune=tune, progress=progress))
    except DesignFileError:
        raise
    except WorkbenchError as error:  # a solver that gave up on this design's numbers: name the file and the section
        raise DesignFileError(f"{design.source}: {_stage_key(stage[-1] if stage else '')}: {error}") from error
    implausible = implausible_numbers(results)
    if implausible and results["passed"]:
        raise ImplausibleResultError(f"{design.source}: the run would pass on {implausible[0]}"
                                     f"{f' (and {len(implausible) - 1} more)' if len(implausible) > 1 else ''}; "
                                     "no verdict rests on such a number, so nothing is certified: check the "
                                     "magnitudes of the plant")
    results["warnings"] = [*design.warnings, *(f"{line} (the analysis broke down here)" for line in implausible)]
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


def _reproduce(path: Path, directory: Path | None, terminal: Terminal) -> list[dict]:
    """The rows of one reproduction; with ``directory``, its report is written there too."""
    from workbench.design import load_design
    from workbench.report import write_example_report
    from workbench.reproduction import run_example
    from workbench.run import run_design
    from workbench.serialization import finite_json
    if path.suffix == ".py":
        report = run_example(path)
        if directory is not None:
            terminal.progress(f"wrote {write_example_report(report, directory)}")
        return report.to_json()["rows"]
    design = load_design(path)
    results = finite_json(run_design(design, tune=design.tuner.enabled, progress=terminal.progress))
    if directory is not None:
        _write_design_report(results, directory, terminal)
    return results["reproduction"]


def command_reproduce(arguments, terminal: Terminal) -> int:
    from workbench.serialization import finite_json
    available = _reproductions()
    names = sorted(available) if arguments.all or not arguments.names else arguments.names
    unknown = [name for name in names if name not in available]
    if unknown:
        raise DesignFileError(f"no reproduction called {unknown[0]!r}; available: {sorted(available)}")
    folder = None if arguments.no_report else Path(arguments.output or Path("reports") / "reproductions")
    rows = {}
    for name in names:
        terminal.progress(f"reproducing {name}")
        rows[name] = _reproduce(available[name], None if folder is None else folder / name, terminal)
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
    # a row that is not ok must explain itself; an unexplained failure is a failed reproduction
    return 1 if any(not row["ok"] and "no explanation recorded" in row["note"] for table in rows.values()
                    for row in table) else 0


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


def command_list(arguments, terminal: Terminal) -> int:
    from workbench import specs
    blocks = ([describe(model) for model in models()] + [describe_spec(cls) for cls in specs.SPECS.values()]
              + describe_contenders())
    terminal.out("\n\n".join(blocks))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="workbench", description="Controller design for electro-hydraulic servos.")
    parser.add_argument("--version", action="version", version=f"workbench {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    for name, help_text, tune in (("tune", "size (if requirements are given), tune, certify, write the report", True),
                                  ("analyse", "certify the design with its given gains and write the report", False)):
        command = commands.add_parser(name, help=help_text)
        command.add_argument("design", help="TOML design file")
        command.add_argument("-o", "--output", help="report folder (default reports/<design name>/)")
        command.add_argument("--json", action="store_true", help="print results.json to stdout")
        command.add_argument("--quiet", action="store_true", help="no progress messages")
        command.set_defaults(run=lambda a, t, tune=tune: command_run(a, t, tune))
    size = commands.add_parser("size", help="the Appendix-1 sizing derivation only")
    size.add_argument("design")
    size.add_argument("--json", action="store_true")
    size.add_argument("--quiet", action="store_true")
    size.set_defaults(run=command_size)
    reproduce = commands.add_parser("reproduce", help="run the textbook reproductions: published vs computed")
    reproduce.add_argument("names", nargs="*", help="design or example names (default: all)")
    reproduce.add_argument("--all", action="store_true")
    reproduce.add_argument("--json", action="store_true")
    reproduce.add_argument("-o", "--output", help="report folder (default reports/reproductions/; one sub-folder each)")
    reproduce.add_argument("--no-report", action="store_true", help="print the rows only, write no reports")
    reproduce.add_argument("--quiet", action="store_true")
    reproduce.set_defaults(run=command_reproduce)
    baseline = commands.add_parser("baseline", help="re-tune designs and compare with their committed tuned results")
    baseline.add_argument("designs", nargs="+", help="TOML design files")
    baseline.add_argument("--update", action="store_true", help="rewrite the baselines instead of comparing")
    baseline.add_argument("--folder", default=str(Path("tuning") / "baselines"),
                          help="baseline folder (default tuning/baselines/)")
    baseline.add_argument("--quiet", action="store_true")
    baseline.set_defaults(run=command_baseline)
    report = commands.add_parser("report", help="re-render index.html from a results.json")
    report.add_argument("results")
    report.add_argument("-o", "--output")
    report.add_argument("--quiet", action="store_true")
    report.set_defaults(run=command_report)
    listing = commands.add_parser("list", help="plants, controllers and specs with their parameters and units")
    listing.add_argument("--quiet", action="store_true")
    listing.set_defaults(run=command_list)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    arguments = build_parser().parse_args(argv)
    terminal = Terminal(getattr(arguments, "quiet", False))
    try:
        return arguments.run(arguments, terminal)
    except WorkbenchError as error:
        print(f"workbench: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("workbench: interrupted", file=sys.stderr)
        return 130
    except Exception as error:  # noqa: BLE001 -- a bug: one line, no traceback (WORKBENCH_DEBUG is not consulted)
        print(f"workbench: internal error: {type(error).__name__}: {error}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
