"""The README's and the manual's code examples run as written; the benchmark page quotes the committed results."""

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), re.DOTALL)


def test_readme_api_example_runs():
    blocks = python_blocks(README)
    assert blocks, "README has no python example"
    exec(compile(blocks[0], "README.md", "exec"), {})


def test_getting_started_example_is_the_readme_one():
    """The manual's first page shows the same example (so it runs too)."""
    assert python_blocks(DOCS / "getting-started.md")[0] == python_blocks(README)[0]


def test_benchmark_page_tables_are_the_committed_results():
    """The benchmark page quotes, verbatim, the tables generated from sim/bench/results.json."""
    from tmdc_console.bench.readme_table import readme_tables

    doc = json.loads((ROOT / "sim" / "bench" / "results.json").read_text())
    assert readme_tables(doc).strip() in (DOCS / "benchmark.md").read_text()


def test_the_manuals_benchmark_figures_are_the_committed_ones():
    """The figures the manual shows are copies of the committed ones (``python -m tests.docs_screenshots`` copies them)."""
    from tests.docs_screenshots import FIGURES

    for src, rel in FIGURES.items():
        assert (DOCS / "assets" / rel).read_bytes() == src.read_bytes(), rel


def test_recording_page_lists_every_topic():
    """The recording format's topic table is the one the recorder declares."""
    from tmdc_console.recording.schema import topics_markdown

    assert topics_markdown() in (DOCS / "simulation.md").read_text()
