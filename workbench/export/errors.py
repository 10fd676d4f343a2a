"""The error of the exporters."""

from __future__ import annotations

from workbench.errors import WorkbenchError


class ExportError(WorkbenchError, ValueError):
    """A design cannot be exported in the asked format: names the format, the controller kind or the missing input."""
