"""The console's recordings folder: list runs, serve a run's MCAP for download."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def list_recordings(logs_dir: Path) -> list[dict[str, Any]]:
    """Runs under ``logs_dir`` that hold a recording, newest first."""
    out = []
    if not logs_dir.exists():
        return out
    for folder in logs_dir.iterdir():
        rec = folder / "recording"
        if not rec.is_dir():
            continue
        mcaps = list(rec.glob("*.mcap"))
        size = sum(f.stat().st_size for f in rec.iterdir() if f.is_file())
        out.append(
            {
                "name": folder.name,
                "path": str(folder),
                "mcap": str(mcaps[0]) if mcaps else None,
                "size_mb": size / 1e6,
                "complete": (rec / "metadata.yaml").exists(),
                "mtime": folder.stat().st_mtime,
            }
        )
    out.sort(key=lambda r: r["mtime"], reverse=True)
    return out


def recording_file(logs_dir: Path, name: str) -> Path:
    """The MCAP file of run ``name``; ValueError for a bad name, FileNotFoundError if absent."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise ValueError(f"not a recording name: {name!r}")
    rec = logs_dir / name / "recording"
    mcaps = sorted(rec.glob("*.mcap")) if rec.is_dir() else []
    if not mcaps:
        raise FileNotFoundError(f"no recording named {name!r}")
    return mcaps[0]
