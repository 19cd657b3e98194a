"""The README's code example runs as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_api_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.DOTALL)
    assert blocks, "README has no python example"
    exec(compile(blocks[0], "README.md", "exec"), {})


def test_readme_benchmark_tables_are_the_committed_results():
    """The benchmark section quotes, verbatim, the tables generated from sim/bench/results.json."""
    import json

    from tmdc_console.bench.readme_table import readme_tables

    doc = json.loads((README.parent / "sim" / "bench" / "results.json").read_text())
    assert readme_tables(doc).strip() in README.read_text()
