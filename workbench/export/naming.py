"""Identifiers and comments of generated code: valid in C99 and in IEC 61131-3 Structured Text, plain ASCII."""

from __future__ import annotations

import re
import unicodedata

_REPLACEMENTS = {"—": "-", "–": "-", "·": "*", "²": "^2", "³": "^3", "µ": "u", "≤": "<=", "≥": ">=", "→": "->"}


def identifier(text: str) -> str:
    """``text`` as an identifier: letters, digits and single underscores, not starting with a digit or underscore.

    Examples
    --------
    >>> identifier("Rydberg appendix-1 (v2)")
    'rydberg_appendix_1_v2'
    """
    name = re.sub(r"[^0-9a-z]+", "_", ascii_text(text).lower()).strip("_")
    return f"x_{name}" if not name or name[0].isdigit() else name


def ascii_text(text: str) -> str:
    """``text`` in plain ASCII for a comment of generated code (dashes and symbols spelled out, accents dropped)."""
    for character, replacement in _REPLACEMENTS.items():
        text = text.replace(character, replacement)
    return unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")


def c_comment(text: str) -> str:
    """``text`` safe inside ``/* ... */``."""
    return ascii_text(text).replace("*/", "* /").replace("/*", "/ *")


def st_comment(text: str) -> str:
    """``text`` safe inside ``(* ... *)``."""
    return ascii_text(text).replace("*)", "* )").replace("(*", "( *")
