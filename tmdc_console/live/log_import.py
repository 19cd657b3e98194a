"""Flight logs imported for the plots' overlay in a child process (:mod:`..isolated`): a log's
contents cost the child, and the console's memory and its other requests (KILL among them)
never depend on them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..isolated import ChildFailed, ChildLimits, run_isolated
from ..logio.errors import LogError


@dataclass
class ImportedLog:
    """What the overlay keeps of a log: its trace (``analysis.metrics.Trace``, s and SI units),
    its summary and the runner's metrics on it (JSON-ready dicts)."""

    trace: Any
    summary: dict[str, Any]
    metrics: dict[str, Any]


def read_for_overlay(path: Path) -> ImportedLog:
    """Import ``path`` and keep what the overlay draws (runs in the child)."""
    from ..logio import load_log, log_metrics, to_trace  # noqa: PLC0415 - in the import's child process: the log readers never load in the console

    log = load_log(path)
    return ImportedLog(to_trace(log), log.summary(), log_metrics(log).as_dict())


def import_for_overlay(path: Path, limits: ChildLimits | None = None) -> ImportedLog:
    """:func:`read_for_overlay` in a child under ``limits``; raises :class:`LogError` naming the
    file (and the limit, when one was reached)."""
    try:
        return run_isolated(read_for_overlay, path, what=str(path), limits=limits)
    except ChildFailed as exc:
        raise LogError(path, exc.problem) from None
