"""A sweep's design: its points (grid, random or one at a time) and, for each point, controller
and seed, the plain-data case the flights fly (:class:`~tmdc_console.flights.case.Case`)."""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from typing import Any

import numpy as np

from ..datafiles import read_yaml
from ..flights.case import Case, resolve_gains
from ..scenarios.model import ScenarioError, resolve_scenario_path
from .spec import SCENARIO_PARAMETERS, SweepError, SweepSpec, gain_keys


def design_points(spec: SweepSpec) -> list[dict[str, float]]:
    """The parameter combinations to fly (the base values are implied for ``oat``)."""
    names = list(spec.parameters)
    if spec.design == "grid":
        grids = [spec.parameters[n].grid() for n in names]
        return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*grids)]
    if spec.design == "random":
        rng = np.random.default_rng(spec.random_seed)
        return [{n: spec.parameters[n].sample(rng) for n in names} for _ in range(spec.samples)]
    # one at a time: each parameter over its values, the others left at their base
    pts: list[dict[str, float]] = []
    for n in names:
        pts.extend({n: v} for v in spec.parameters[n].grid())
    return pts


def scenario_mapping(name: str) -> dict[str, Any]:
    try:
        path = resolve_scenario_path(name)
    except ScenarioError as exc:
        raise SweepError(str(exc)) from None
    data = read_yaml(path, SweepError)
    return copy.deepcopy(data)


def apply_scenario_parameters(base: dict[str, Any], point: dict[str, float]) -> dict[str, Any]:
    """The scenario mapping with the point's non-gain parameters applied (events edited/added)."""
    sc = copy.deepcopy(base)
    events = list(sc.get("events") or [])
    setup: list[dict[str, Any]] = []
    if "rates.scale" in point or "rates.jitter_ms" in point:
        setup.append({"at": 0, "rates": {"scale": point.get("rates.scale", 1.0), "jitter_ms": point.get("rates.jitter_ms", 0.0)}})
    if "wind.rms" in point and point["wind.rms"] > 0:
        setup.append({"at": 0, "gusts": {"rms": point["wind.rms"]}})
    if "battery.factor" in point:
        setup.append({"at": 0, "battery": {"level": point["battery.factor"]}})
    if "sensor.latency" in point:
        setup.append({"at": 0, "sensor": {"latency": point["sensor.latency"]}})
    if "sensor.vibration" in point:
        setup.append({"at": 0, "sensor": {"vibration": point["sensor.vibration"]}})
    for ev in events:
        if "grasp" in ev and "payload.mass" in point:
            ev["grasp"] = dict(ev["grasp"], mass=point["payload.mass"])
        if "push" in ev and ("push.force" in point or "push.duration" in point):
            push = dict(ev["push"] or {})
            if "push.force" in point:
                f = np.asarray(push.get("force", (0.0, 0.0, -15.0)), dtype=float)
                norm = float(np.linalg.norm(f)) or 1.0
                push["force"] = [float(x) for x in f / norm * point["push.force"]]
            if "push.duration" in point:
                push["duration"] = point["push.duration"]
            ev["push"] = push
    needs = {"payload.mass": "grasp", "push.force": "push", "push.duration": "push"}
    for param, kind in needs.items():
        if param in point and not any(kind in ev for ev in events):
            raise SweepError(f"parameters.{param}: scenario {sc.get('name')!r} has no {kind} event to vary")
    sc["events"] = setup + events
    return sc


def gain_overrides(point: dict[str, float], spec: SweepSpec, controller: str) -> dict[str, float]:
    """Dotted gain values for the point: absolute, or factors on the controller's base gains."""
    base = resolve_gains(spec.gains.get(controller))
    out: dict[str, float] = {}
    for name, value in point.items():
        if name in SCENARIO_PARAMETERS:
            continue
        relative = spec.parameters[name].relative
        for key in gain_keys(name):
            out[key] = float(base.get(key)) * value if relative else float(value)
    return out


def case_key(case: Case) -> str:
    """A stable identity of a case (its full content), for resuming."""
    blob = json.dumps(case.to_dict(), sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def build_cases(spec: SweepSpec) -> list[tuple[dict[str, float], Case]]:
    """(point, case) for every design point x controller x seed, in a stable order."""
    base = scenario_mapping(spec.scenario)
    out = []
    for point in design_points(spec):
        for p, v in point.items():
            if not math.isfinite(v):
                raise SweepError(f"parameters.{p}: non-finite value {v!r}")
        sc = apply_scenario_parameters(base, point)
        sc["name"] = f"{base.get('name', spec.scenario)}"
        for controller in spec.controllers:
            overrides = gain_overrides(point, spec, controller)
            for seed in spec.seed_list:
                case = Case(
                    scenario=sc,
                    controller=controller,
                    seed=seed,
                    gains=spec.gains.get(controller),
                    overrides=overrides,
                    vehicle=spec.vehicle,
                    tag=json.dumps(point, sort_keys=True),
                    max_time=spec.max_time,
                )
                out.append((point, case))
    return out
