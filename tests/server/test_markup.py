"""Text from outside stays text in the console's markdown, rendered by a CommonMark renderer
that, like viser's, passes raw HTML through."""

from __future__ import annotations

import re

import pytest
from markdown_it import MarkdownIt

from tmdc_console.ui.markup import code, md, text

RENDER = MarkdownIt("commonmark", {"html": True}).enable("table")

HOSTILE = [
    "<img src=x onerror=\"fetch('/api/flight/arm',{method:'POST'})\">",
    "<script>alert(1)</script>",
    "<a href=javascript:alert(1)>x</a>",
    "[click](javascript:alert(1))",
    "![pixel](http://evil.example/p.png)",
    "**bold** _it_ `code` ~~del~~",
    "line one\n\n<div>two</div>\n# heading",
    "&lt;img src=x onerror=alert(1)&gt;",
    "a | b | c",
    "``` fenced",
    "\\<img src=x>",
    "> quote",
    "1. list",
    "<!-- comment -->",
    "<![CDATA[x]]>",
]


def rendered_tags(markdown: str) -> set[str]:
    return set(re.findall(r"<([a-zA-Z][a-zA-Z0-9]*)", RENDER.render(markdown)))


@pytest.mark.parametrize("value", HOSTILE)
def test_a_value_is_shown_as_written_and_makes_no_element(value):
    for wrap in (text, code):
        out = RENDER.render(md(f"before {wrap(value)} after"))
        tags = set(re.findall(r"<([a-zA-Z][a-zA-Z0-9]*)", out))
        assert tags <= {"p", "code"}, (value, out)
        shown = re.sub(r"<[^>]+>", "", out).replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", '"').replace("&amp;", "&")
        assert " ".join(value.split()) in shown, (value, out)


@pytest.mark.parametrize("value", HOSTILE)
def test_a_value_in_a_table_cell_stays_in_its_cell(value):
    table = md(f"| a | b |\n|---|---|\n| {text(value)} | {code(value)} |")
    out = RENDER.render(table)
    assert out.count("<td>") == 2, out
    assert rendered_tags(table) <= {"table", "thead", "tbody", "tr", "th", "td", "code"}


def test_the_consoles_own_markdown_keeps_its_formatting():
    out = RENDER.render(md("**Recordings** — [run 1](/api/recordings/run%201/download) · `tmdc` · x < 2"))
    assert "<strong>Recordings</strong>" in out and '<a href="/api/recordings/run%201/download">' in out
    assert "<code>tmdc</code>" in out and "x &lt; 2" in out
