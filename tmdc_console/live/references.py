"""A/B references for the live plots: a kept flight (or a flight log) that the live flight, B,
is drawn against.

A reference says what it is -- which flight (its recording, scenario, vehicle), the preset and
the gains that flew it, when it was kept -- and carries what the plots draw (every plotted
series on its own flight-time axis, s since arming) and what the metrics compare (its RMSE
and its events' frozen responses). Kept flights are saved as ``NAME.npz`` + ``NAME.json`` in
the console's references folder (``logs/references/``), so they survive a restart.
"""

from __future__ import annotations

import json
import math
import re
import zipfile
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..jsonio import json_default
from .gain_book import flown_label
from .telemetry import INDEX

#: what a reference holds for the plots (the telemetry field names; all but t_flight optional)
SERIES = (
    "z",
    "z_sp",
    "thrust",
    "gamma",
    "d_gamma",
    "e_a",
    "x_err",
    "y_err",
    "tilt_deg",
    "roll_cmd_deg",
    "pitch_cmd_deg",
)
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 _.-]{0,63}$")
MAX_REFERENCE_BYTES = 64 * 1024 * 1024  # bytes: a kept reference's arrays, uncompressed (a long flight is a few MB)
DISTURBANCES = ("push", "grasp", "release", "fan", "gusts", "battery", "rates", "sensor")


@dataclass
class Reference:
    """A flight to compare against. ``t``: s since that flight's arming; ``series``: name ->
    array on ``t`` (m, %, m/s^2, deg); ``meta``: what it is; ``metrics``: its RMSE and events."""

    name: str
    kind: str  # "flight" (kept in the console) or "log" (a flight log / recording loaded)
    t: np.ndarray
    series: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """One line: what A is."""
        m = self.meta
        if self.kind == "log":
            return f"log {m.get('file', self.name)}"
        if m.get("gains_flown") is not None:  # what flew over the whole flight, not only at its end
            g = flown_label(m["gains_flown"])
        else:  # kept before flights recorded that: the gains at the moment it was kept
            gains = m.get("gains_changed") or {}
            g = (
                "paper gains"
                if not gains
                else ", ".join(
                    f"{k.split('.', 1)[1]} {v:g}" if not isinstance(v, bool) else k for k, v in list(gains.items())[:3]
                )
            )
            if len(gains) > 3:
                g += f" +{len(gains) - 3}"
        start = max(float(self.t[0]), 0.0) if m.get("armed_at") is not None else float(self.t[0]) if self.t.size else 0.0
        span = f"{start:.0f}-{self.t[-1]:.0f} s" if self.t.size else "empty"
        return f"'{self.name}': {m.get('scenario', '?')} flight of {m.get('flight_started', '?')}, {m.get('preset', '?')}, {g}; flight time {span}; kept {m.get('kept', '?')}"


def from_rows(name: str, rows: np.ndarray, armed_at: float | None, meta: dict[str, Any], metrics: dict[str, Any]) -> Reference:
    """A reference from telemetry rows (the console's ring): every plotted series."""
    t0 = armed_at if armed_at is not None else (float(rows[0, INDEX["t"]]) if rows.shape[0] else 0.0)
    t = rows[:, INDEX["t"]] - t0
    x_sp = np.where(np.isfinite(rows[:, INDEX["x_sp"]]), rows[:, INDEX["x_sp"]], rows[:, INDEX["x"]])
    y_sp = np.where(np.isfinite(rows[:, INDEX["y_sp"]]), rows[:, INDEX["y_sp"]], rows[:, INDEX["y"]])
    z_sp = np.where(np.isfinite(rows[:, INDEX["z_sp"]]), rows[:, INDEX["z_sp"]], rows[:, INDEX["z"]])
    series = {
        "z": rows[:, INDEX["z"]],
        "z_sp": z_sp,
        "thrust": rows[:, INDEX["thrust"]],
        "gamma": rows[:, INDEX["gamma"]],
        "d_gamma": rows[:, INDEX["d_gamma"]],
        "e_a": rows[:, INDEX["e_a"]],
        "x_err": rows[:, INDEX["x"]] - x_sp,
        "y_err": rows[:, INDEX["y"]] - y_sp,
        "tilt_deg": rows[:, INDEX["tilt_deg"]],
        "roll_cmd_deg": np.degrees(rows[:, INDEX["roll_cmd"]]),
        "pitch_cmd_deg": np.degrees(rows[:, INDEX["pitch_cmd"]]),
    }
    return Reference(name, "flight", t, series, meta, metrics)


def from_trace(name: str, trace: Any, offset: float, meta: dict[str, Any]) -> Reference:
    """A reference from an analysis Trace (a flight log): what a log can have."""
    err = trace.p - trace.p_sp
    roll, pitch = trace.rpy[:, 0], trace.rpy[:, 1]
    tilt = np.degrees(np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0)))
    series = {
        "z": trace.p[:, 2],
        "z_sp": trace.p_sp[:, 2],
        "thrust": trace.thrust,
        "gamma": trace.gamma,
        "d_gamma": trace.d_gamma,
        "e_a": trace.e_a,
        "x_err": err[:, 0],
        "y_err": err[:, 1],
        "tilt_deg": tilt,
    }
    series = {k: np.asarray(v, float) for k, v in series.items() if np.isfinite(np.asarray(v, float)).any()}
    return Reference(name, "log", np.asarray(trace.t, float) + offset, series, meta, {})


def last_event(events: list[dict[str, Any]], kind: str | None = None) -> dict[str, Any] | None:
    """The newest disturbance (or of ``kind``) in an event list, None if there is none."""
    for e in reversed(events):
        if (kind is None and e["kind"] in DISTURBANCES) or e["kind"] == kind:
            return e
    return None


def check_npz(npz: Path, limit: int = MAX_REFERENCE_BYTES) -> None:
    """Refuse (ValueError naming the file) a ``.npz`` whose arrays declare more than ``limit``
    bytes uncompressed in all, or whose array headers ask for more than their member holds:
    nothing is inflated here, and zipfile stops each member's decompression at its declared
    size, so loading it afterwards costs at most ``limit`` bytes."""
    try:
        with zipfile.ZipFile(npz) as zf:
            members = zf.infolist()
            total = sum(m.file_size for m in members)
            if total > limit:
                raise ValueError(f"{npz}: its arrays declare {total:,} bytes uncompressed, over the {limit:,} byte limit")
            for m in members:
                with zf.open(m) as fh:
                    try:
                        version = np.lib.format.read_magic(fh)
                        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                        shape, _, dtype = read(fh)
                    except ValueError as exc:
                        raise ValueError(f"{npz}: {m.filename} is not a numpy array ({exc})") from None
                    need = math.prod(shape) * dtype.itemsize
                    if need > m.file_size:
                        raise ValueError(f"{npz}: {m.filename} asks for {need:,} bytes, its member holds {m.file_size:,}")
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise ValueError(f"{npz}: not a readable reference file ({exc})") from None


class ReferenceStore:
    """Kept flights in a folder: ``NAME.npz`` (series) and ``NAME.json`` (meta, metrics)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def names(self) -> list[str]:
        if not self.folder.is_dir():
            return []
        return sorted(p.stem for p in self.folder.glob("*.json") if (p.with_suffix(".npz")).is_file())

    def _paths(self, name: str) -> tuple[Path, Path]:
        if not isinstance(name, str) or not NAME.match(name):
            raise ValueError(f"a reference name is 1-64 letters, digits, spaces, '_', '-' or '.', got {name!r}")
        return self.folder / f"{name}.npz", self.folder / f"{name}.json"

    def save(self, ref: Reference) -> None:
        npz, js = self._paths(ref.name)
        self.folder.mkdir(parents=True, exist_ok=True)
        tmp = npz.with_suffix(".tmp.npz")
        np.savez_compressed(tmp, t=ref.t.astype(np.float64), **{k: v.astype(np.float32) for k, v in ref.series.items()})
        tmp.replace(npz)
        doc = {"name": ref.name, "kind": ref.kind, "meta": ref.meta, "metrics": ref.metrics}
        tmpj = js.with_suffix(".json.tmp")
        tmpj.write_text(json.dumps(doc, indent=1, default=json_default), encoding="utf-8")
        tmpj.replace(js)

    def load(self, name: str) -> Reference:
        npz, js = self._paths(name)
        if not js.is_file() or not npz.is_file():
            raise ValueError(f"no reference named {name!r} (kept: {', '.join(self.names()) or 'none'})")
        doc = json.loads(js.read_text(encoding="utf-8"))
        check_npz(npz)
        with np.load(npz) as data:
            t = data["t"]
            series = {k: data[k].astype(float) for k in data.files if k != "t"}
        return Reference(doc["name"], doc.get("kind", "flight"), t, series, doc.get("meta", {}), doc.get("metrics", {}))

    def delete(self, name: str) -> None:
        for p in self._paths(name):
            if not p.is_file():
                raise ValueError(f"no reference named {name!r}")
            p.unlink()

    def summaries(self) -> list[dict[str, Any]]:
        """Name, label and meta of every kept reference, newest first (no series loaded)."""
        out = []
        for n in self.names():
            try:
                doc = json.loads((self.folder / f"{n}.json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            out.append({"name": n, "kind": doc.get("kind", "flight"), "meta": doc.get("meta", {})})
        return sorted(out, key=lambda d: d["meta"].get("kept", ""), reverse=True)


def now_label() -> str:
    return datetime.now().strftime("%Y-%m-%d %H:%M:%S")


__all__ = ["DISTURBANCES", "SERIES", "Reference", "ReferenceStore", "from_rows", "from_trace", "last_event", "now_label"]
