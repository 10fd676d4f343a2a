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


#: what a row of a reproduction came to: it agrees, it differs with a note explaining why, or it failed (it differs
#: with no explanation recorded, or the quantity was not computed at all)
STATUSES = ("ok", "explained", "failed")


def row_status(row: dict) -> str:
    """``"ok"``, ``"explained"`` or ``"failed"`` for a :meth:`Comparison.row` (a failed row fails the reproduction).

    Examples
    --------
    >>> [row_status(Comparison("x", 1.0, c, note=n).row()) for c, n in ((1.0, ""), (2.0, "a rounding"), (2.0, ""))]
    ['ok', 'explained', 'failed']
    >>> row_status(Comparison("y", 1.0, None).row())
    'failed'
    """
    if row["ok"]:
        return "ok"
    note = row["note"] or ""
    unexplained = not note or "no explanation recorded" in note or note.startswith("not computed: no sizing step")
    return "failed" if unexplained else "explained"


def tally(rows: list[dict]) -> dict:
    """The rows of one reproduction counted by :func:`row_status`, and its status: ``"fail"`` if any row failed,
    else ``"explained"`` if any differs (with its note), else ``"pass"``."""
    counts = {status: 0 for status in STATUSES}
    for row in rows:
        counts[row_status(row)] += 1
    status = "fail" if counts["failed"] else "explained" if counts["explained"] else "pass"
    return {"rows": len(rows), **counts, "status": status}


def docstring_paragraphs(text: str) -> list[str]:
    r"""The paragraphs of a docstring, each on one line; a bulleted paragraph keeps one ``* item`` per line.

    Examples
    --------
    >>> docstring_paragraphs("Title.\n\nSome\n  text.\n\n* one\n  more\n* two")
    ['Title.', 'Some text.', '* one more\n* two']
    """
    paragraphs = []
    for block in text.split("\n\n"):
        items = []
        for line in block.strip().splitlines():
            line = line.strip()
            if line[:2] in ("* ", "- ") or not items:
                items.append(line)
            else:
                items[-1] += f" {line}"
        bulleted = bool(items) and all(item[:2] in ("* ", "- ") for item in items)
        text_ = "\n".join(items) if bulleted else " ".join(" ".join(items).split())
        if text_:
            paragraphs.append(text_)
    return paragraphs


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
    paragraphs = docstring_paragraphs(inspect.getdoc(module) or path.stem)
    figures = tuple(module.figures()) if hasattr(module, "figures") else ()
    return ExampleReport(
        name=path.stem, title=paragraphs[0], description=tuple(paragraphs[1:]), file=str(path),
        rows=tuple(comparison.row() for comparison in module.comparisons()), figures=figures,
        provenance=provenance(hashlib.sha256(path.read_bytes()).hexdigest()))
