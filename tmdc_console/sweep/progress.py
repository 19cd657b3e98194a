"""A sweep's or auto-tune's ``progress.json``: runs finished of the planned total, and what is
running now. The command line writes it as runs finish; the console's jobs read it."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

PROGRESS_FILE = "progress.json"
#: an auto-tune's best trial's gains so far, written after each better trial (kept when it is cancelled)
BEST_SO_FAR = "best_so_far.yaml"


def write_progress(out: Path, done: int, total: int, stage: str, best: dict[str, Any] | None = None) -> None:
    """Runs finished of the planned total, and what is running now (written atomically); an
    auto-tune adds its ``best`` trial so far (trial, cost, params, crashes)."""
    tmp = out / (PROGRESS_FILE + ".tmp")
    doc = {"done": done, "total": total, "stage": stage, "t": time.time()} | ({"best": best} if best is not None else {})
    tmp.write_text(json.dumps(doc), encoding="utf-8")
    os.replace(tmp, out / PROGRESS_FILE)


def read_progress(out: Path) -> dict[str, Any] | None:
    try:
        return json.loads((out / PROGRESS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
