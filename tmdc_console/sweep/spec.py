"""Sweep specifications (YAML): which parameters to vary, how, over which seeds and controllers.

    name: alpha_vs_rates
    scenario: hover_push                  # a shipped name or a file
    controllers: [tmdc, da]
    seeds: [0, 1]                         # or a count: 3 -> 0, 1, 2
    design: grid                          # grid | random | oat (one at a time, the others at base)
    samples: 20                           # random designs only
    parameters:
      tmaf.alpha_z: {values: [0.3, 0.6, 0.9]}          # a declared gain, absolute
      pid_v.kp_*: {scale: [0.5, 1.0, 1.5]}             # a glob of gains, factors on the base value
      rates.scale: {range: [0.33, 1.25], steps: 5}     # every controller loop rate, a factor
      rates.jitter_ms: {values: [0, 5]}                # +- ms on every loop
      payload.mass: {values: [0.3, 0.7, 1.2]}          # every grasp in the scenario (kg)
      push.force: {values: [10, 15, 20]}               # every push's magnitude (N), its direction kept
      wind.rms: {values: [0, 0.4, 0.8]}                # gusts from t = 0 (N per horizontal axis)
      battery.factor: {values: [1.0, 0.8]}             # thrust for the same command
    metrics:                               # name: path (see flights.case.metric_value)
      hover_rmse_z: phase:hover:0:rmse_z
      push_peak_z: event:push:*:peak_z
    maps:                                  # two parameters -> a heat map of a metric
      - {x: tmaf.alpha_z, y: rates.scale, metric: push_peak_z, controller: tmdc}

Errors name the file and the key (an unknown parameter, an empty range, a bad metric path).
"""

from __future__ import annotations

import fnmatch
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..core import PRESETS, GainError, spec, specs
from ..datafiles import describe_validation, read_yaml, resolve_data_file

SWEEP_DIR = Path(__file__).resolve().parent.parent.parent / "sim" / "sweeps"

#: parameters that are not gains: what they act on, and the unit of their values
SCENARIO_PARAMETERS: dict[str, str] = {
    "rates.scale": "factor on every declared controller loop rate",
    "rates.jitter_ms": "+- ms of execution jitter on every loop",
    "payload.mass": "kg, every grasp event of the scenario",
    "push.force": "N, magnitude of every push event (its direction kept)",
    "push.duration": "s, every push event",
    "wind.rms": "N per horizontal axis, Dryden-type gusts from t = 0",
    "battery.factor": "thrust for the same command, from t = 0 (0-1]",
    "sensor.latency": "s, SLAM position latency from t = 0",
    "sensor.vibration": "m/s^2 peak per rotor at hover thrust, rotor vibration on the accelerometer from t = 0",
}

DEFAULT_METRICS: dict[str, str] = {
    "hover_rmse_z": "phase:hover:0:rmse_z",
    "hover_rmse_x": "phase:hover:0:rmse_x",
    "max_tilt_deg": "run:max_tilt_deg",
}


class SweepError(ValueError):
    """A sweep spec was refused; the message names the file and the key."""


class _M(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Parameter(_M):
    """One swept parameter: explicit ``values``, or a ``range`` with ``steps`` (grid) or sampled
    (random; ``log`` for a log-uniform draw). ``scale``: the values are factors on the base."""

    values: list[float] | None = None
    scale: list[float] | None = None
    range: tuple[float, float] | None = None
    steps: int | None = Field(None, ge=2, le=1000)
    log: bool = False

    @model_validator(mode="after")
    def _one(self) -> Parameter:
        given = [k for k in ("values", "scale", "range") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of values, scale or range")
        for k in ("values", "scale"):
            v = getattr(self, k)
            if v is not None and len(v) == 0:
                raise ValueError(f"{k} is empty: give at least one value")
            if v is not None and not all(math.isfinite(x) for x in v):
                raise ValueError(f"{k} must be finite numbers")
        if self.range is not None:
            lo, hi = self.range
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
                raise ValueError(f"range must be [low, high] with low < high, got {list(self.range)}")
            if self.log and lo <= 0:
                raise ValueError("a log range must be positive")
        return self

    @property
    def relative(self) -> bool:
        return self.scale is not None

    def grid(self) -> list[float]:
        if self.values is not None:
            return list(self.values)
        if self.scale is not None:
            return list(self.scale)
        lo, hi = self.range  # type: ignore[misc]
        n = self.steps or 5
        pts = np.geomspace(lo, hi, n) if self.log else np.linspace(lo, hi, n)
        return [float(round(x, 10)) for x in pts]

    def sample(self, rng: np.random.Generator) -> float:
        if self.range is None:
            return float(rng.choice(self.grid()))
        lo, hi = self.range
        return float(np.exp(rng.uniform(math.log(lo), math.log(hi)))) if self.log else float(rng.uniform(lo, hi))


class HeatMap(_M):
    x: str
    y: str
    metric: str
    controller: str | None = None


class SweepSpec(_M):
    name: str
    description: str = ""
    scenario: str
    vehicle: str | None = None
    controllers: list[str] = ["tmdc"]
    gains: dict[str, str] = Field(default_factory=dict, description="controller -> gain profile (default: the paper's)")
    seeds: list[int] | int = [0]
    design: Literal["grid", "random", "oat"] = "grid"
    samples: int = Field(16, ge=1, le=100_000)
    random_seed: int = 0
    parameters: dict[str, Parameter]
    metrics: dict[str, str] = Field(default_factory=lambda: dict(DEFAULT_METRICS))
    maps: list[HeatMap] = []
    max_time: float = Field(300.0, gt=0)
    source: str = Field("", exclude=True)

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    @model_validator(mode="after")
    def _check(self) -> SweepSpec:
        if not self.parameters:
            raise ValueError("parameters: give at least one parameter to sweep")
        for c in self.controllers:
            if c not in PRESETS:
                raise ValueError(f"controllers: unknown controller {c!r} (known: {', '.join(PRESETS)})")
        if isinstance(self.seeds, int) and self.seeds < 1 or isinstance(self.seeds, list) and not self.seeds:
            raise ValueError("seeds: give at least one seed")
        for name, p in self.parameters.items():
            gain_keys(name)  # raises naming the parameter
            if name in SCENARIO_PARAMETERS and p.relative:
                raise ValueError(f"parameters.{name}: give values or a range, not scale (it is not a gain)")
            if len(gain_keys(name)) > 1 and not p.relative:
                raise ValueError(f"parameters.{name}: a pattern matching several gains needs scale (factors), not values")
        from ..flights.case import metric_value

        probe = {"ok": True, "metrics": {"phases": [], "events": []}, "extra": {}}
        for mname, path in self.metrics.items():
            try:
                metric_value(probe, path)
            except ValueError as exc:
                raise ValueError(f"metrics.{mname}: {exc}") from None
        for i, m in enumerate(self.maps):
            for axis in ("x", "y"):
                if getattr(m, axis) not in self.parameters:
                    raise ValueError(f"maps[{i}].{axis}: {getattr(m, axis)!r} is not a swept parameter")
            if m.metric not in self.metrics and m.metric != "crash_rate":
                raise ValueError(f"maps[{i}].metric: {m.metric!r} is not one of the sweep's metrics (or crash_rate)")
            if m.controller is not None and m.controller not in self.controllers:
                raise ValueError(f"maps[{i}].controller: {m.controller!r} is not swept")
        return self


def gain_keys(name: str) -> list[str]:
    """The declared gain keys a parameter name addresses ([] for a scenario parameter).

    Raises ValueError naming the parameter when it is neither."""
    if name in SCENARIO_PARAMETERS:
        return []
    if any(ch in name for ch in "*?["):
        keys = [s.key for s in specs() if s.kind == "gain" and fnmatch.fnmatchcase(s.key, name)]
        if not keys:
            raise ValueError(f"parameters.{name}: the pattern matches no declared gain")
        return keys
    try:
        s = spec(name)
    except GainError:
        raise ValueError(
            f"parameters.{name}: unknown parameter (a declared gain like tmaf.alpha_z, a pattern like pid_v.kp_*, or one of {', '.join(SCENARIO_PARAMETERS)})"
        ) from None
    if s.kind != "gain":
        raise ValueError(f"parameters.{name}: {name} is a switch, not a number to sweep")
    return [name]


def sweep_from_mapping(data: Any, source: str = "<sweep>") -> SweepSpec:
    if not isinstance(data, dict):
        raise SweepError(f"{source}: a sweep spec must be a mapping, got {type(data).__name__}")
    try:
        return SweepSpec(**data, source=source)
    except ValidationError as exc:
        raise SweepError(f"{source}: {describe_validation(exc)}") from None
    except TypeError as exc:
        raise SweepError(f"{source}: {exc}") from None


def load_sweep(name_or_path: str | Path) -> SweepSpec:
    path = resolve_data_file(name_or_path, SWEEP_DIR, "sweep", SweepError)
    return sweep_from_mapping(read_yaml(path, SweepError), str(path))
