"""The ``[comparison]`` of a design: its controllers built on the design's servo and run against the tuned design.

Kept apart from :mod:`workbench.run` so that a design without a comparison never imports the MPC
and sliding-mode machinery; the measurements themselves are :mod:`workbench.analysis.comparison`.
"""

from __future__ import annotations

from workbench.analysis import comparison as study
from workbench.controllers import (
    AdaptiveBacksteppingSlidingMode,
    BacksteppingSlidingMode,
    LinearMPC,
    MPCLimits,
    MPCSettings,
    MPCWeights,
    NMPCSettings,
    NonlinearMPC,
)
from workbench.design import ComparisonSettings, ContenderSettings, Design
from workbench.errors import DesignFileError, WorkbenchError
from workbench.plants.base import OperatingPoint

#: label of the design's own (tuned) controller in the comparison
DESIGN_LABEL = "design (tuned PID + feedback)"


def cases(settings: ComparisonSettings, position: float, servo) -> tuple[study.Case, ...]:
    """The configured cases about the design's first scenario position, then the first motion case again on
    the plant of each model error."""
    found = []
    if settings.sine is not None:
        amplitude, frequency, duration = settings.sine
        found.append(study.sine_case(position, amplitude, frequency, duration))
    if settings.trapezoid is not None:
        found.append(study.trapezoid_case(position, *settings.trapezoid))
    if settings.load_step is not None:
        force, at, duration = settings.load_step
        found.append(study.load_step_case(position, force, at, duration))
    motion = next((case for case in found if case.name != "load_step"), found[0])
    found += [study.on_plant_with_errors(motion, servo, bulk, leakage) for bulk, leakage in settings.model_errors]
    return tuple(found)


def contender(design: Design, entry: ContenderSettings, point: OperatingPoint, first: study.Case) -> study.Contender:
    """One configured controller on the design's servo (its model is the design's nominal servo)."""
    values = dict(entry.values)
    if entry.kind.endswith("_mpc"):
        weights = MPCWeights(**{key: values.pop(f"{key}_weight") for key in ("position", "current", "current_rate")
                                if f"{key}_weight" in values})
        limits = MPCLimits(pressure=values.pop("pressure_limits", None), position=values.pop("position_limits", None))
        cls, settings_cls = (LinearMPC, MPCSettings) if entry.kind == "linear_mpc" else (NonlinearMPC, NMPCSettings)
        settings = settings_cls(weights=weights, limits=limits, **values)
        cls(design.servo, point, settings)  # bad settings fail here, with the design file named
        return study.stepped(entry.name, cls.__name__, lambda: cls(design.servo, point, settings),
                             {"sample_time": settings.sample_time, "horizon": settings.horizon,
                              "weights": vars(weights), "pressure_limits": limits.pressure,
                              "position_limits": limits.position, "preview": getattr(settings, "preview", False)})
    cls = AdaptiveBacksteppingSlidingMode if entry.kind.startswith("adaptive") else BacksteppingSlidingMode
    return study.carrying_reference(entry.name, cls(model=design.servo, reference=first.reference, **values))


def run_comparison(design: Design, controller, point: OperatingPoint) -> study.ControllerComparison:
    """Every configured controller and the design's ``controller`` in every case, on the nominal servo.

    Raises
    ------
    DesignFileError
        A controller setting the controller itself rejects, naming the design file and the controller.
    """
    settings = design.comparison
    found = cases(settings, float(point.state[0]), design.servo)
    contenders = [study.fixed(DESIGN_LABEL, controller)]
    for k, entry in enumerate(settings.controllers):
        try:
            contenders.append(contender(design, entry, point, found[0]))
        except WorkbenchError as error:
            raise DesignFileError(f"{design.source}: comparison.controllers[{k}] ({entry.name}): {error}") from error
    return study.compare(design.servo, tuple(contenders), found, point)
