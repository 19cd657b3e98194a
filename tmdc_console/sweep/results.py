"""Finished sweeps and auto-tunes on disk, as the console lists them.

A sweep writes ``logs/sweeps/NAME/`` (``results.json``, ``maps/*.png``, ``ablation.png``); an
auto-tune writes ``logs/autotune/NAME/`` (``autotune.json``, ``autotune.png``,
``best_profile.yaml``). This module only reads those folders: a half-written or foreign
folder is listed with what can be read of it, never raised on.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass
class ResultSet:
    """One result folder: its kind ("sweep" or "autotune"), a one-line summary, its images."""

    kind: str
    name: str
    folder: Path
    summary: str
    images: list[Path] = field(default_factory=list)
    mtime: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "name": self.name,
            "folder": str(self.folder),
            "summary": self.summary,
            "images": [str(p.relative_to(self.folder)) for p in self.images],
        }


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _sweep_summary(folder: Path) -> str:
    data = _read_json(folder / "results.json")
    if data is None:
        n = sum(1 for _ in (folder / "cases.jsonl").open(encoding="utf-8")) if (folder / "cases.jsonl").exists() else 0
        return f"unfinished: {n} cases flown so far (run the sweep again to resume)"
    rows = data.get("rows") or []
    ctrls = sorted({str(r.get("controller")) for r in rows})
    crashes = sum(1 for r in rows if r.get("crash"))
    params = ", ".join((data.get("spec") or {}).get("parameters") or {})
    return f"{len(rows)} cases ({', '.join(ctrls)}), {crashes} crashed; swept: {params}"


def _tune_summary(folder: Path) -> str:
    data = _read_json(folder / "autotune.json")
    if data is None:
        return "unfinished (no autotune.json yet)"
    h = data.get("holdout") or {}
    before, after = h.get("before"), h.get("after")

    def num(x: Any) -> str:
        return f"{x:.4g}" if isinstance(x, int | float) and math.isfinite(x) else "–"

    spec = data.get("spec") or {}
    return (
        f"{spec.get('controller', '?')}: {len(data.get('history') or [])} trials; "
        f"held-out cost {num(before)} → {num(after)}; profile {Path(str(data.get('profile', '?'))).name}"
    )


def list_results(logs_dir: Path | str) -> list[ResultSet]:
    """Every sweep and auto-tune folder under ``logs_dir``, newest first."""
    logs = Path(logs_dir)
    out: list[ResultSet] = []
    for kind, sub, summarise in (("sweep", "sweeps", _sweep_summary), ("autotune", "autotune", _tune_summary)):
        base = logs / sub
        if not base.is_dir():
            continue
        for folder in base.iterdir():
            if not folder.is_dir():
                continue
            images = sorted(folder.glob("*.png")) + sorted((folder / "maps").glob("*.png"))
            stamp = max((p.stat().st_mtime for p in [folder, *images]), default=0.0)
            out.append(ResultSet(kind, folder.name, folder, summarise(folder), images, stamp))
    out.sort(key=lambda r: -r.mtime)
    return out


def image_label(rs: ResultSet, image: Path) -> str:
    """``sweep paper_ablation: maps/map0_push_peak_z_tmdc.png``: unique across result sets."""
    return f"{rs.kind} {rs.name}: {image.relative_to(rs.folder)}"
