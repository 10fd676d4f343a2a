"""Ways forward when a hard spec fails: plant and structure changes, each re-tuned and certified.

A failing design gets concrete remedies, each tried rather than guessed: the servo or the controller is
changed, the changed design is tuned by the same CasADi tuner against the same specs and certified by
the same exact analysis, and the remedy is reported as "would pass" or "would still fail" with the new
certified values of the specs that failed. The candidates follow the textbook's own path (Rydberg,
§7): a stiffer fluid or a larger piston (ωh and the hydraulic spring up, §4.2), less valve leakage
(K_c0 down: stiffer, less damped), and the stabilizing feedbacks that let the loop gain rise — dynamic
pressure feedback (§7.2, damping near ωh without losing static stiffness), acceleration feedback (§7.3)
— and integral action (§6, static stiffness at low frequency). A structure already present is not
proposed again. Every number comes from the changed design's own certificate.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

from workbench.controllers import AccelerationFeedback, PressureFeedback, ServoController
from workbench.design import Design
from workbench.errors import WorkbenchError
from workbench.plants.base import OperatingPoint
from workbench.specs.base import Verdict
from workbench.tuning.casadi_tuner import CasadiTuner
from workbench.tuning.distributions import with_values

#: plant changes tried: (description, servo path, factor)
PLANT_CHANGES = (
    ("bulk modulus ×1.5 (de-aerated oil, stiffer lines)", "fluid.bulk_modulus", 1.5),
    ("piston area ×1.3", "actuator.piston_area", 1.3),
    ("valve centre leakage K_c0 ×0.5", "valve.centre_leakage", 0.5),
)
#: the range of a proposed gain around its start, as (low, high) factors
GAIN_RANGE = (1e-2, 1e3)


@dataclass(frozen=True)
class Remedy:
    """One change tried on a failing design.

    Attributes
    ----------
    kind : {"plant", "structure"}
    change : str
        What was changed, in words.
    passed : bool
        The changed design, re-tuned, meets every hard spec (certified).
    verdicts : tuple of Verdict
        Its certified verdicts.
    values : dict
        Its tuned controller parameters (SI).
    message : str
        The tuner's message, or why the change could not be tried.
    """

    kind: str
    change: str
    passed: bool
    verdicts: tuple[Verdict, ...]
    values: dict
    message: str

    @property
    def still_failing(self) -> tuple[str, ...]:
        return tuple(f"{v.kind} @ {v.scenario}" for v in self.verdicts if v.hard and not v.passed)


def _scaled(servo, path: str, factor: float):
    """``servo`` with the parameter at ``path`` (``"fluid.bulk_modulus"``) multiplied by ``factor``."""
    value = servo
    for part in path.split("."):
        value = getattr(value, part)
    return with_values(servo, {path: value * factor})


def _structures(design: Design, controller: ServoController, point: OperatingPoint) -> list[tuple[str, ServoController]]:
    """The stabilizing structures the controller lacks, each with a start and bounds scaled from the plant at
    ``point`` (the first position's) and the present proportional gain (see the module docstring)."""
    plant = design.servo.characteristics(point)
    pid, kinds = controller.pid, {type(element) for element in controller.feedbacks}
    kp = max(pid.kp, 1e-12)
    low, high = GAIN_RANGE
    found = []
    if PressureFeedback not in kinds and math.isfinite(plant.omega_h) and plant.K_qi > 0:
        start = plant.K_ce / plant.K_qi  # doubles the damping coefficient K_ce near ωh
        feedback = PressureFeedback(gain=start, high_pass_time=5.0 / plant.omega_h,
                                    bounds={"gain": (start * low, start * high)})
        found.append((f"add dynamic pressure feedback (high-pass τ = 5/ωh = {5.0 / plant.omega_h:.3g} s)", feedback))
    if AccelerationFeedback not in kinds and math.isfinite(plant.omega_h):
        start = kp / plant.omega_h**2
        found.append(("add acceleration feedback",
                      AccelerationFeedback(gain=start, bounds={"gain": (start * low, start * high)})))
    changed = [(change, dataclasses.replace(controller, feedbacks=controller.feedbacks + (element,)))
               for change, element in found]
    if pid.ki == 0.0 and "ki" not in pid.bounds:
        start = kp  # an integral time of 1 s
        integral = dataclasses.replace(pid, ki=start, bounds={**pid.bounds, "ki": (start * low, start * high)})
        changed.append(("add integral action (PI)", dataclasses.replace(controller, pid=integral)))
    return changed


def _tuned(design: Design, kind: str, change: str) -> Remedy:
    """Tune and certify the changed ``design``; a change the model refuses is a remedy that could not be tried."""
    try:
        problem = design.problem()
        if not any(p.tunable for p in design.controller.parameters):  # fixed gains: certified as they are
            verdicts = problem.certify(design.controller)
            return Remedy(kind, change, all(v.passed for v in verdicts if v.hard), verdicts,
                          design.controller.values(), "certified with the design's fixed gains")
        result = CasadiTuner(max_retries=design.tuner.max_retries).tune(problem)
    except WorkbenchError as error:
        return Remedy(kind, change, False, (), {}, f"could not be tried: {error}")
    return Remedy(kind, change, all(v.passed for v in result.verdicts if v.hard), result.verdicts, result.values,
                  result.message)


def advise(design: Design, controller: ServoController, point: OperatingPoint,
           progress: Callable[[str], None] = lambda message: None) -> tuple[Remedy, ...]:
    """Every remedy of :data:`PLANT_CHANGES` and :func:`_structures`, re-tuned from ``controller`` (the failing
    design's gains) and certified.

    Parameters
    ----------
    design : Design
        The failing design (its specs, positions and tuner settings are kept).
    controller : ServoController
        Its controller with the failing gains, the start of every re-tune.
    point : OperatingPoint
        The design's first operating point (the structures' gains are scaled from the plant there).
    """
    start = dataclasses.replace(design, controller=controller)
    candidates = [("plant", change, dataclasses.replace(start, servo=_scaled(design.servo, path, factor)))
                  for change, path, factor in PLANT_CHANGES]
    candidates += [("structure", change, dataclasses.replace(start, controller=changed))
                   for change, changed in _structures(design, controller, point)]
    remedies = []
    for k, (kind, change, changed) in enumerate(candidates, 1):
        progress(f"advice {k}/{len(candidates)}: {change}, re-tuned and certified")
        remedies.append(_tuned(changed, kind, change))
    return tuple(remedies)
