"""Markdown for viser's elements from text the console did not write.

viser's markdown element renders raw HTML, and much of what the console shows comes from
outside: file and log names, a vehicle's STATUSTEXT, profile notes, scenario labels, reference
names, error messages that quote a request. Two layers keep such text text:

- :func:`md` is the only way the UI hands markdown to viser: it turns every ``<`` into
  ``&lt;``, so no HTML element can come out of it, whoever wrote the pieces (the console's own
  templates use markdown only, never HTML).
- :func:`text` and :func:`code` put one value into a template as what it is: markdown's own
  punctuation backslash-escaped (a name like ``*x*`` or ``[a](b)`` is shown, not formatted or
  linked), line breaks flattened, and ``|`` escaped so a table row stays one row.

The page's Content-Security-Policy (no inline script) is the wall behind both.
"""

from __future__ import annotations

import re

_PUNCT = re.compile(r"([\\`*_{}\[\]()#+\-.!|~>])")


def text(value: object) -> str:
    """``value`` as literal text inside markdown: shown as written, never formatted or linked."""
    s = " ".join(str(value).split())  # no line breaks: a value cannot start a block of its own
    return _PUNCT.sub(r"\\\1", s.replace("&", "&amp;").replace("<", "&lt;"))


def code(value: object) -> str:
    """``value`` as inline code, or as :func:`text` where a code span could not hold it (a
    backtick, a ``|`` that would split a table cell, an ``<`` or ``&`` shown literally inside it)."""
    s = " ".join(str(value).split())
    if s and not any(c in s for c in "`|<&"):
        return f"`{s}`"
    return text(s)


def md(markdown: str) -> str:
    """Markdown as viser may render it: no raw HTML can survive (``<`` becomes ``&lt;``)."""
    return markdown.replace("<", "&lt;")
