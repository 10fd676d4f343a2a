"""Published-versus-computed rows: one shape for design files and example scripts alike."""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import sys
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Comparison:
    """A number printed in a source and the one computed from the model.

    ``note`` must explain a row that is not ok (an error in the source, a rounding, a reading).
    """

    quantity: str
    published: float
    computed: float | None
    unit: str = ""
    tolerance: float = 0.01
    note: str = ""

    @property
    def rel_error(self) -> float | None:
        if self.computed is None:
            return None
        return abs(self.computed - self.published) / abs(self.published) if self.published else abs(self.computed)

    @property
    def ok(self) -> bool:
        return self.rel_error is not None and self.rel_error <= self.tolerance

    @classmethod
    def claim(cls, quantity: str, holds: bool, note: str) -> Comparison:
        """A source's qualitative claim checked on the model: published 1 (the claim), computed 1 if it holds."""
        return cls(quantity, 1.0, float(holds), "claim (1 = holds)", tolerance=0.0, note=note)

    def row(self) -> dict:
        """The results.json row; a failing row without a note says so."""
        note = self.note
        if self.computed is None and not note:
            note = f"not computed: no sizing step or result called {self.quantity!r}"
        elif not self.ok and not note:
            note = f"differs by {self.rel_error:.1%} (tolerance {self.tolerance:.1%}); no explanation recorded"
        return {"quantity": self.quantity, "published": self.published, "computed": self.computed,
                "unit": self.unit, "rel_error": self.rel_error, "ok": self.ok, "note": note}


def load_example(path: Path):
    """Import an example script (trusted project code) as a module, registered so its dataclasses work."""
    name = f"workbench_example_{Path(path).stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def example_rows(path: Path) -> list[dict]:
    """Run an example script's ``comparisons()`` and return its rows."""
    return [comparison.row() for comparison in load_example(path).comparisons()]


def run_example(path: Path):
    """Run an example script: its rows, its ``figures()`` (if it has them) and its docstring, as an ExampleReport."""
    from workbench.report.example_report import ExampleReport
    from workbench.results import provenance
    path = Path(path)
    module = load_example(path)
    paragraphs = [" ".join(block.split()) for block in (inspect.getdoc(module) or path.stem).split("\n\n")]
    figures = tuple(module.figures()) if hasattr(module, "figures") else ()
    return ExampleReport(
        name=path.stem, title=paragraphs[0], description=tuple(paragraphs[1:]), file=str(path),
        rows=tuple(comparison.row() for comparison in module.comparisons()), figures=figures,
        provenance=provenance(hashlib.sha256(path.read_bytes()).hexdigest()))
