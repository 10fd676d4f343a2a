"""The workbench exception tree.

Every error the library raises on bad input derives from :class:`WorkbenchError`, so a caller
(the CLI above all) can catch one type and print one clear line.
"""

from __future__ import annotations

import difflib
import reprlib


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


class SolverError(ConvergenceError):
    """A numerical solver gave up (CVODES ``CV_TOO_MUCH_WORK``, IPOPT, an MPC QP): names the solver, its status and the run.

    Raised for well-formed designs whose numbers make the solve impossible within its bounded
    work (an extremely stiff plant, a resonance far above the simulated horizon's resolution), so
    the CLI reports it as bad input (exit 2): no verdict can be certified without the evidence.
    """


class OutputPathError(WorkbenchError):
    """A report folder cannot be written (a file in its place, no write permission, a name too long)."""


class ImplausibleResultError(WorkbenchError):
    """A run produced a number no certified verdict may rest on (NaN, or an infinity the loop cannot have)."""


def shown(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to about ``limit`` characters and a few nesting levels, for one-line error messages.

    Examples
    --------
    >>> len(shown("x" * 10_000)) <= 60
    True
    >>> shown([[[[[[[[1]]]]]]]])
    '[[[[[[...]]]]]]'
    """
    text = _REPR.repr(value)
    return text if len(text) <= limit else f"{text[:limit // 2 - 3]}...{text[-(limit // 2):]}"


def _repr() -> reprlib.Repr:
    short = reprlib.Repr()  # Python 3.11's Repr takes no keyword arguments
    short.maxlevel, short.maxlist, short.maxdict, short.maxstring, short.maxlong, short.maxother = 5, 6, 6, 60, 40, 60
    return short


_REPR = _repr()


def closest(word, choices, cutoff: float = 0.6) -> str | None:
    """The choice closest to a misspelt ``word`` (difflib, case ignored), or ``None``."""
    if not isinstance(word, str):
        return None
    names = {str(choice).lower(): str(choice) for choice in choices}
    close = difflib.get_close_matches(word.lower(), list(names), n=1, cutoff=cutoff)
    return names[close[0]] if close else None


def did_you_mean(word, choices, cutoff: float = 0.6) -> str:
    """``"; did you mean 'X'?"`` for the choice closest to a misspelt ``word`` (:func:`closest`), or ``""``.

    Examples
    --------
    >>> did_you_mean("gain_margins", ["gain_margin", "phase_margin"])
    "; did you mean 'gain_margin'?"
    >>> did_you_mean("happiness", ["gain_margin"]), did_you_mean("spec", ["plants", "specs"])
    ('', "; did you mean 'specs'?")
    """
    match = closest(word, choices, cutoff)
    return "" if match is None else f"; did you mean {match!r}?"
