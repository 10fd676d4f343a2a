"""Any python-control LTI system as a plant: the signal the controller drives and the one it measures, named.

The loops of :mod:`workbench.analysis.closed_loop` connect a controller to a plant by signal name: the
controller drives ``current`` and reads ``position`` (and whatever its feedbacks measure). A bare transfer
function or state-space model from python-control has no such names (``u[0]``, ``y[0]``); :func:`lti_plant`
gives a SISO continuous system those two names, so that any LTI model — a lag of third order, a motor, a
model identified from test data — is designed and certified like the hydraulic servos. Its signals keep
whatever units the model has: the controller's gains are then in those units too (a gain in "A/m" is output
per measured unit).
"""

from __future__ import annotations

import warnings

import control
import numpy as np

from workbench.errors import ParameterError

OWNER = "lti_plant"

#: the plant input the controller drives and the output it measures
DRIVE, MEASURED = "current", "position"


def lti_plant(system, drive: str = DRIVE, measured: str = MEASURED) -> control.StateSpace:
    """``system`` as a continuous state-space plant with input ``current`` and output ``position``.

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        A continuous LTI system. A SISO one is taken whole, whatever its signal names; a MIMO one must name
        an input ``drive`` and an output ``measured`` (its other signals, e.g. ``load_force`` or
        ``velocity``, stay as they are).
    drive, measured : str
        Names of the SISO system's input and output in the returned plant.

    Raises
    ------
    ParameterError
        Not an LTI system, sampled, not proper, non-finite, or MIMO without the two named signals.

    Examples
    --------
    >>> plant = lti_plant(control.tf([1.0], [1.0, 3.0, 3.0, 1.0]))
    >>> plant.input_labels, plant.output_labels, plant.nstates
    (['current'], ['position'], 3)
    """
    if isinstance(system, control.TransferFunction):
        if not control.isctime(system, strict=False):
            raise ParameterError("plant", repr(system), "a continuous system (dt = 0)", OWNER)
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # an overflow is refused below, by name
                system = control.ss(system)
        except ValueError as error:  # an improper transfer function has no state-space form
            raise ParameterError("plant", repr(system), f"a proper transfer function ({error})", OWNER) from error
    if not isinstance(system, control.StateSpace):
        raise ParameterError("plant", type(system).__name__, "a control.TransferFunction or control.StateSpace",
                             OWNER)
    if not control.isctime(system, strict=False):
        raise ParameterError("plant", repr(system), "a continuous system (dt = 0): a sampled controller is "
                             "given its sample_time, the plant stays continuous", OWNER)
    matrices = [np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D)]
    if not all(np.all(np.isfinite(m)) for m in matrices):
        raise ParameterError("plant", f"a system of order {system.nstates} whose state-space matrices hold inf or "
                             "NaN", "finite matrices (a leading denominator coefficient near zero makes them "
                             "overflow)", OWNER)
    if drive in system.input_labels and measured in system.output_labels:
        return system
    if (system.ninputs, system.noutputs) != (1, 1):
        raise ParameterError("plant", f"{system.ninputs} inputs {system.input_labels}, {system.noutputs} outputs "
                             f"{system.output_labels}", f"a SISO system, or one with an input '{drive}' and an "
                             f"output '{measured}'", OWNER)
    return control.ss(*matrices, inputs=[drive], outputs=[measured],
                      states=[f"x{k}" for k in range(system.nstates)])
