"""Sweep and auto-tune specifications (YAML), and the one loader that reads either.

A sweep: which parameters to vary, how, over which seeds and controllers.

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

An auto-tune (a file with a ``suite``) searches gains to minimise a cost over a scenario suite:

    name: tune_tmaf_z
    controller: tmdc
    base: null                         # a gain profile to start from (default: the paper's)
    suite: [hover_push, grasp_centre]
    space:                             # gains searched, absolute ranges
      tmaf.alpha_z: {range: [0.2, 2.0], log: true}
      tmaf.beta_z: {range: [0.0, 0.08]}
    blocks: []                         # or: every z gain of these blocks, base/3 .. 3 x base (log)
    cost:
      metrics: [event:push:*:peak_z, event:grasp:*:peak_z]
      reduce: max                      # worst case over the suite (max) or its mean
      crash_penalty: 1.0               # what a crashed run costs (in the metrics' unit)
      chatter_limit: 0.5               # % tick-to-tick hover thrust std; above it the run costs
      chatter_penalty: 1.0             #   this much more (a tuner otherwise rides the edge)
    seeds: {tune: [100, 101], holdout: [0, 1, 2]}
    trials: 24
    sampler_seed: 0

A spec file is resolved and read once (:func:`load_spec`) and comes back typed by its kind: a
:class:`SweepSpec` or a :class:`TuneSpec` (:data:`Spec`), each saying its ``kind`` and the
``folder`` of its results. Errors name the file and the key (an unknown parameter, an empty
range, a bad metric path).
"""

from __future__ import annotations

import fnmatch
import math
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..core import PRESETS, GainError, Gains, spec, specs
from ..core.gains import block_names
from ..datafiles import describe_validation, read_yaml, resolve_data_file
from ..flights.case import metric_value
from ..flights.case import metric_value as mv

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
    kind: ClassVar[Literal["sweep"]] = "sweep"
    folder: ClassVar[str] = "sweeps"  # its results: logs/sweeps/NAME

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


class Cost(_M):
    metrics: list[str] = ["event:push:*:peak_z", "event:grasp:*:peak_z"]
    reduce: str = Field("max", pattern="^(max|mean)$")
    crash_penalty: float = Field(1.0, ge=0)
    chatter_limit: float | None = Field(0.5, gt=0)
    chatter_penalty: float = Field(1.0, ge=0)


class Seeds(_M):
    tune: list[int] = [100, 101]
    holdout: list[int] = [0, 1, 2]

    @model_validator(mode="after")
    def _apart(self) -> Seeds:
        if not self.tune or not self.holdout:
            raise ValueError("seeds: give tune and holdout seeds")
        if set(self.tune) & set(self.holdout):
            raise ValueError(
                f"seeds: the held-out seeds must not be tuning seeds (both have {sorted(set(self.tune) & set(self.holdout))})"
            )
        return self


class TuneSpec(_M):
    kind: ClassVar[Literal["autotune"]] = "autotune"
    folder: ClassVar[str] = "autotune"  # its results: logs/autotune/NAME

    name: str
    description: str = ""
    controller: str = "tmdc"
    base: str | None = None
    vehicle: str | None = None
    suite: list[str]
    space: dict[str, Parameter] = Field(default_factory=dict)
    blocks: list[str] = []
    cost: Cost = Cost()
    seeds: Seeds = Seeds()
    trials: int = Field(24, ge=1, le=10_000)
    sampler_seed: int = 0
    max_time: float = Field(300.0, gt=0)
    source: str = Field("", exclude=True)

    @model_validator(mode="after")
    def _check(self) -> TuneSpec:
        if self.controller not in PRESETS:
            raise ValueError(f"controller: unknown {self.controller!r} (known: {', '.join(PRESETS)})")
        if not self.suite:
            raise ValueError("suite: give at least one scenario")
        if not self.space and not self.blocks:
            raise ValueError("space: give the gains to search (or blocks)")
        for name, p in self.space.items():
            keys = gain_keys(name)
            if not keys or len(keys) > 1:
                raise ValueError(f"space.{name}: give one declared gain per entry")
            if p.range is None:
                raise ValueError(f"space.{name}: give a range [low, high]")
            s = spec(name)
            lo, hi = p.range
            if lo < s.min or hi > s.max:
                raise ValueError(f"space.{name}: range {list(p.range)} leaves the declared {s.min:g} .. {s.max:g} {s.unit}")

        for b in self.blocks:
            if b not in block_names():
                raise ValueError(f"blocks: unknown block {b!r}")

        probe = {"ok": True, "metrics": {"phases": [], "events": []}, "extra": {}}
        for m in self.cost.metrics:
            try:
                mv(probe, m)
            except ValueError as exc:
                raise ValueError(f"cost.metrics: {exc}") from None
        return self

    @property
    def runs(self) -> int:
        """Flights it makes: every trial over the suite x tuning seeds, then base and best over
        the suite x held-out seeds."""
        return self.trials * len(self.suite) * len(self.seeds.tune) + 2 * len(self.suite) * len(self.seeds.holdout)

    def search_space(self, base: Gains) -> dict[str, tuple[float, float, bool]]:
        """key -> (low, high, log) for every searched gain."""
        out = {k: (*p.range, p.log) for k, p in self.space.items()}  # type: ignore[misc]
        for b in self.blocks:
            for s in (s for s in _block_specs(b) if s.key not in out):
                v = float(base.get(s.key))
                if v > 0:
                    out[s.key] = (max(s.min, v / 3), min(s.max, v * 3), True)
                else:
                    out[s.key] = (s.min, min(s.max, s.min + 20 * (s.step or 0.01)), False)
        return out


def _block_specs(block: str) -> list:

    # z-axis gains (and the unsuffixed ones): what a vertical suite can tell apart
    return [s for s in specs() if s.block == block and s.kind == "gain" and s.name[-2:] not in ("_x", "_y")]


def sweep_from_mapping(data: Any, source: str = "<sweep>") -> SweepSpec:
    if not isinstance(data, dict):
        raise SweepError(f"{source}: a sweep spec must be a mapping, got {type(data).__name__}")
    try:
        return SweepSpec(**data, source=source)
    except ValidationError as exc:
        raise SweepError(f"{source}: {describe_validation(exc)}") from None
    except TypeError as exc:
        raise SweepError(f"{source}: {exc}") from None


def tune_from_mapping(data: Any, source: str = "<tuning>") -> TuneSpec:
    if not isinstance(data, dict):
        raise SweepError(f"{source}: a tuning spec must be a mapping")
    try:
        return TuneSpec(**data, source=source)
    except ValidationError as exc:
        raise SweepError(f"{source}: {describe_validation(exc)}") from None


#: a spec by its kind; ``spec.kind`` tells them apart
Spec = SweepSpec | TuneSpec

#: kind -> the folder under logs/ its results go to
RESULT_FOLDERS = {s.kind: s.folder for s in (SweepSpec, TuneSpec)}


def read_spec_file(name_or_path: str | Path, what: str = "sweep") -> tuple[Path, Any]:
    """The file a spec name or path stands for (in sim/sweeps/ or as given), and its parsed
    YAML: the one place a spec file is resolved and read."""
    path = resolve_data_file(name_or_path, SWEEP_DIR, what, SweepError)
    return path, read_yaml(path, SweepError)


def spec_from_mapping(data: Any, source: str = "<spec>") -> Spec:
    """A tuning spec when the mapping names a scenario ``suite``, else a sweep spec."""
    if isinstance(data, dict) and "suite" in data:
        return tune_from_mapping(data, source)
    return sweep_from_mapping(data, source)


def load_spec(name_or_path: str | Path) -> Spec:
    """A sweep or tuning spec, read once, typed by its kind."""
    path, data = read_spec_file(name_or_path)
    return spec_from_mapping(data, str(path))


def load_sweep(name_or_path: str | Path) -> SweepSpec:
    path, data = read_spec_file(name_or_path, "sweep")
    return sweep_from_mapping(data, str(path))


def load_tune(name_or_path: str | Path) -> TuneSpec:
    path, data = read_spec_file(name_or_path, "tuning")
    return tune_from_mapping(data, str(path))
