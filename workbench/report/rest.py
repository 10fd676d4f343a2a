"""The reST inline markup of docstrings on a page: never shown raw.

Example scripts write their descriptions as docstrings, with Sphinx roles (``:class:`~a.b.C```),
literals (````x````), strong (``**x**``) and emphasis (``*x*``) and bulleted paragraphs. On a
reproduction page a role or a literal is code text (a role shows its target as Sphinx would:
``~a.b.C`` as ``C``, ``title <target>`` as ``title``), strong and emphasis are ``<strong>`` and
``<em>``, and a paragraph of ``* item`` lines is a list. Everything else is HTML-escaped.
"""

from __future__ import annotations

import re

from markupsafe import Markup, escape

_MARKUP = re.compile(
    r":(?:[\w-]+:)?[\w-]+:`(?P<role>[^`]+)`"           # :class:`x`, :py:func:`x`
    r"|``(?P<literal>.+?)``"                           # ``x``
    r"|\*\*(?P<strong>[^*\s](?:[^*]*[^*\s])?)\*\*"     # **x**
    r"|`(?P<interpreted>[^`]+)`_{0,2}"                 # `x`, `x`_ (default role, hyperlink reference)
    r"|(?<![\w*])\*(?P<emphasis>[^*\s](?:[^*]*[^*\s])?)\*(?![\w*])")  # *x*
_TITLED = re.compile(r"^(?P<title>.*?)\s*<[^<>]+>$")


def _target(text: str) -> str:
    """What Sphinx shows of a role's target: ``title <target>`` its title, ``~a.b.C`` its last part, ``!x`` ``x``."""
    titled = _TITLED.match(text)
    if titled and titled["title"]:
        return titled["title"]
    text = text.lstrip("!")
    return text.rsplit(".", 1)[-1] if text.startswith("~") else text


def _parts(text: str):
    """``(kind, text)`` pieces of ``text``: ``"text"``, ``"code"``, ``"strong"`` or ``"em"``."""
    end = 0
    for match in _MARKUP.finditer(text):
        if match.start() > end:
            yield "text", text[end:match.start()]
        kind = match.lastgroup
        if kind in ("role", "interpreted"):
            yield "code", _target(match[kind]).lstrip("~")
        else:
            yield {"literal": "code", "strong": "strong", "emphasis": "em"}[kind], match[kind]
        end = match.end()
    if end < len(text):
        yield "text", text[end:]


def inline(text) -> Markup:
    """``text`` as HTML with its inline markup rendered (roles and literals as ``<code>``).

    Examples
    --------
    >>> str(inline("the :class:`~workbench.plants.servo.ValveControlledServo` at ``x = 0.5`` & **no** <b>"))
    'the <code>ValveControlledServo</code> at <code>x = 0.5</code> &amp; <strong>no</strong> &lt;b&gt;'
    >>> str(inline("a 2*3*4 product, *emphasis* and :func:`run <workbench.run.run_design>`"))
    'a 2*3*4 product, <em>emphasis</em> and <code>run</code>'
    """
    if text is None:
        return Markup("")
    tags = {"code": "code", "strong": "strong", "em": "em"}
    return Markup("").join(escape(piece) if kind == "text" else Markup(f"<{tags[kind]}>{escape(piece)}</{tags[kind]}>")
                           for kind, piece in _parts(str(text)))


def plain(text) -> str:
    """``text`` without its inline markup (for a page's ``<title>``).

    Examples
    --------
    >>> plain("The :class:`~a.b.LuGreServo` of ``eq. (6)``")
    'The LuGreServo of eq. (6)'
    """
    return "" if text is None else "".join(piece for _, piece in _parts(str(text)))


def block(paragraph) -> Markup:
    """A paragraph as ``<p>``, or as ``<ul>`` when every line of it is a ``* item`` (or ``- item``).

    Examples
    --------
    >>> str(block("* one ``x``\\n* two"))
    '<ul><li>one <code>x</code></li><li>two</li></ul>'
    """
    lines = str(paragraph).splitlines()
    if lines and all(line[:2] in ("* ", "- ") for line in lines):
        return Markup("<ul>{}</ul>").format(Markup("").join(Markup("<li>{}</li>").format(inline(line[2:]))
                                                            for line in lines))
    return Markup("<p>{}</p>").format(inline(" ".join(lines)))
