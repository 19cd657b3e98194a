"""Griffe extension for the API reference: the docstrings' reStructuredText bits as Markdown.

The project's docstrings are prose with Sphinx roles (``:class:`Gains```, ``:func:`~.x.y```) and
``::`` literal blocks; mkdocstrings renders docstrings as Markdown, so each role becomes inline
code with its target's last name, and a paragraph ending in ``::`` gets a fenced block.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj|const):`~?\.*([^`]+)`")
LITERAL = re.compile(r"::\n\n((?:(?:    .*)?\n)+)")


def _target(match: re.Match) -> str:
    return f"`{match.group(1).rsplit('.', 1)[-1]}`"


def _literal(match: re.Match) -> str:
    body = "\n".join(line[4:] for line in match.group(1).rstrip("\n").split("\n"))
    return f":\n\n```\n{body}\n```\n\n"


def markdown(text: str) -> str:
    """A docstring's roles and literal blocks as Markdown."""
    return ROLE.sub(_target, LITERAL.sub(_literal, text + "\n")).rstrip("\n")


class RstRoles(griffe.Extension):
    """Rewrites every docstring once the package is loaded."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = markdown(obj.docstring.value)
