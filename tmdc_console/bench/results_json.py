"""The benchmark's results.json: the whole document of a run (cells, rankings, gains, tuning,
failures, provenance), read back by :mod:`.readme_table` and the tests."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..jsonio import json_default


def write_json(doc: Mapping[str, Any], path: Path) -> Path:
    path.write_text(json.dumps(doc, indent=1, default=json_default) + "\n", encoding="utf-8")
    return path
