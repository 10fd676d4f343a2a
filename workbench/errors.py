"""The workbench exception tree.

Every error the library raises on bad input derives from :class:`WorkbenchError`, so a caller
(the CLI above all) can catch one type and print one clear line.
"""

from __future__ import annotations


class WorkbenchError(Exception):
    """Base class of every error raised by workbench."""


class ParameterError(WorkbenchError, ValueError):
    """A physical parameter is outside its valid range.

    Parameters
    ----------
    name : str
        Parameter name as the user wrote it (``"piston_area"``).
    value : object
        The offending value.
    valid : str
        The valid range in words (``"> 0 m^2"``).
    owner : str, optional
        The model the parameter belongs to (``"SymmetricCylinder"``).
    """

    def __init__(self, name: str, value: object, valid: str, owner: str | None = None):
        self.name = name
        self.value = value
        self.valid = valid
        self.owner = owner
        where = f"{owner}.{name}" if owner else name
        super().__init__(f"{where} = {value!r} is invalid: must be {valid}")


class OperatingPointError(ParameterError):
    """An operating point lies outside the physical range of the plant."""


class ConvergenceError(WorkbenchError, RuntimeError):
    """A numerical solve (equilibrium, root refinement) did not converge."""


class MPCSolveError(ConvergenceError):
    """An MPC problem has no solution (hard constraints infeasible) or its solver failed: no current is returned."""


class ResultsError(WorkbenchError, ValueError):
    """A results dictionary (or results.json) does not follow the results schema."""


class DesignFileError(WorkbenchError):
    """A design file is malformed: names the file, the key path and the valid choices."""
