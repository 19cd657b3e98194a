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
    its summary and the runner's metrics on it (JSON-ready dicts), and the review's whole-flight
    picture (RGB uint8, :func:`~tmdc_console.logio.report.review_image`; None if it failed)."""

    trace: Any
    summary: dict[str, Any]
    metrics: dict[str, Any]
    review_image: Any = None


def read_for_overlay(path: Path) -> ImportedLog:
    """Import ``path`` and keep what the overlay draws and the review shows (runs in the child)."""
    from ..logio import load_log, log_metrics, to_trace  # noqa: PLC0415 - in the import's child process: the log readers never load in the console
    from ..logio.report import review_image  # noqa: PLC0415 - matplotlib too: in the child only

    log = load_log(path)
    return ImportedLog(to_trace(log), log.summary(), log_metrics(log).as_dict(), review_image(log))


def resolve_log(logs_dir: Path, text: str) -> Path:
    """A log named by ``text`` (relative to ``logs_dir``, or absolute) that lies inside it and
    exists (a console run's folder stands for its recording); ValueError naming only ``logs_dir``
    otherwise: the console opens files in its logs folder only."""
    base = logs_dir.resolve()
    text = text.strip()
    if not text:
        raise ValueError(f"name a log in {logs_dir} (relative to it)")
    try:
        p = Path(text)
        candidate = (p if p.is_absolute() else base / p).resolve()
    except (OSError, ValueError) as exc:
        raise ValueError(f"not a usable path: {exc}") from None
    if candidate != base and base not in candidate.parents:
        raise ValueError(f"the console opens logs in {logs_dir} only; copy the file there")
    if not candidate.exists():
        raise ValueError(f"no {text!r} in {logs_dir}")
    return candidate / "recording" if (candidate / "recording").is_dir() else candidate


def import_for_overlay(path: Path, limits: ChildLimits | None = None) -> ImportedLog:
    """:func:`read_for_overlay` in a child under ``limits``; raises :class:`LogError` naming the
    file (and the limit, when one was reached)."""
    try:
        return run_isolated(read_for_overlay, path, what=str(path), limits=limits)
    except ChildFailed as exc:
        raise LogError(path, exc.problem) from None


@dataclass
class SimBeside:
    """A flight log flown again in the simulator (``logio.compare_log``): whether the comparison
    holds (``problems``: why not), the offset (s: log time = sim time + offset), the residuals
    per signal (log - sim: rmse, mean, max_abs; m, m/s, %, rad), the share of the log's airborne
    time compared, notes, and the two flights on one time axis (RGB uint8)."""

    vehicle: str
    controller: str
    problems: list[str]
    offset_s: float
    residuals: dict[str, dict[str, float]]
    coverage: float
    notes: list[str]
    image: Any = None


def _fly(path: Path, vehicle: Any, controller: str) -> SimBeside:
    """In the child: import, fly, compare, draw."""
    from ..logio import compare_log, load_log  # noqa: PLC0415 - in the child process only
    from ..logio.report import compare_image  # noqa: PLC0415

    log = load_log(path)
    res = compare_log(log, vehicle, controller)
    return SimBeside(
        vehicle.name, controller, list(res.problems), res.offset_s, res.residuals, res.coverage, list(res.notes),
        compare_image(res, log),
    )  # fmt: skip


def fly_beside(path: Path, vehicle: Any, controller: str, limits: ChildLimits | None = None) -> SimBeside:
    """Fly the log at ``path`` in the simulator on ``vehicle`` (a VehicleSpec) under
    ``controller``, in a child under ``limits``; raises :class:`LogError` naming the file."""
    try:
        return run_isolated(_fly, path, vehicle, controller, what=str(path), limits=limits)
    except ChildFailed as exc:
        raise LogError(path, exc.problem) from None
