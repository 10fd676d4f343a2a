"""The ``workbench`` command line. The only module that knows about argv, exit codes and the terminal.

Exit codes: 0 success; 2 bad input (one line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from workbench import __version__, controllers, plants
from workbench.errors import WorkbenchError

#: the public building blocks, in the order an engineer assembles them
MODELS = (
    plants.FourWayValve, plants.ThreeWayValve, plants.StaticValve, plants.FirstOrderValve, plants.SecondOrderValve,
    plants.SymmetricCylinder, plants.AsymmetricCylinder, plants.RotaryActuator, plants.MassLoad, plants.Fluid,
    plants.ValveControlledServo,
    controllers.PID, controllers.VelocityFeedForward, controllers.AccelerationFeedForward, controllers.PreFilter,
    controllers.VelocityFeedback, controllers.AccelerationFeedback, controllers.PressureFeedback,
    controllers.ServoController,
)


def describe(model: type) -> str:
    """One block of text: the model's summary line and its parameters with defaults (tunable ones with units)."""
    summary = (model.__doc__ or "").strip().splitlines()[0]
    units = getattr(model, "parameter_units", {})
    lines = [f"{model.__name__}: {summary}"]
    for field in dataclasses.fields(model):
        if field.default is not dataclasses.MISSING:
            default = f" = {field.default!r}"
        elif field.default_factory is not dataclasses.MISSING:
            default = f" = {field.default_factory.__name__}()"
        else:
            default = " (required)"
        unit = f" [{units[field.name]}, tunable]" if field.name in units else ""
        lines.append(f"    {field.name}{default}{unit}")
    return "\n".join(lines)


def command_list(arguments: argparse.Namespace) -> int:
    print("\n\n".join(describe(model) for model in MODELS))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="workbench", description="Controller design for electro-hydraulic servos.")
    parser.add_argument("--version", action="version", version=f"workbench {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("list", help="available plant and controller models and their parameters (SI units)").set_defaults(
        run=command_list)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    arguments = build_parser().parse_args(argv)
    try:
        return arguments.run(arguments)
    except WorkbenchError as error:
        print(f"workbench: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
