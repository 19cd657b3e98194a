"""A sweep's cases flown several at a time in one PyBullet world, stepped together.

Cases that share a vehicle file and a workspace fly in one world: each vehicle in a collision
group of its own (see :class:`~tmdc_console.plants.pybullet_plant.PyBulletWorld`), so they
never touch each other or each other's payloads, and one ``stepSimulation`` moves them all.
Every run keeps its own seed, clock and controller calls; between calls the vehicles step in
lockstep (:func:`~tmdc_console.plants.dynamics.lockstep`). The rows are those
:func:`~tmdc_console.bench.cases.run_case` gives for each case alone, to the last bit
(``tests/sweep/test_batch.py``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from ..bench.cases import Case, CaseFlight, resolve_scenario
from ..vehicle import DEFAULT_VEHICLE, load_vehicle

MAX_BATCH = 8  # vehicles per world


def batch_key(case: Case) -> tuple | None:
    """Cases with the same key can share a world (same vehicle file, same workspace); None:
    the case cannot be resolved here (it fails in its own run, with its message)."""
    try:
        sc = resolve_scenario(case.scenario)
        veh = load_vehicle(case.vehicle or sc.vehicle or DEFAULT_VEHICLE)
    except Exception:  # noqa: BLE001
        return None
    ws = sc.workspace
    return (veh.source or veh.name, veh.physics_hz, ws.kind, ws.ceiling, ws.wall_clearance)


def batch_size(n_cases: int, workers: int) -> int:
    """Vehicles per world for ``n_cases`` on ``workers``: about two batches per worker."""
    return max(1, min(MAX_BATCH, -(-n_cases // (2 * max(workers, 1)))))


def make_batches(cases: Sequence[Case], order: Sequence[int], size: int) -> list[list[int]]:
    """Indices of ``cases`` in batches of up to ``size`` sharing a :func:`batch_key`, taken in
    ``order`` (longest first), so each batch holds runs of about the same length."""
    groups: dict[Any, list[int]] = {}
    for i in order:
        key = batch_key(cases[i])
        groups.setdefault(key if key is not None else ("solo", i), []).append(i)
    out = []
    for idx in groups.values():
        out += [idx[k : k + size] for k in range(0, len(idx), size)]
    first = {i: n for n, i in enumerate(order)}
    out.sort(key=lambda b: first[b[0]])
    return out


def run_batch(cases: Sequence[Case | dict[str, Any]]) -> list[dict[str, Any]]:
    """Fly ``cases`` (one :func:`batch_key`) together in one world; one row per case, in order.

    A case's ``cpu_s`` is its share of the batch's CPU time by physics steps; ``wall_s`` the
    batch's wall time until that case ended.
    """
    from ..plants.dynamics import lockstep
    from ..plants.pybullet_plant import PyBulletWorld, Workspace

    cs = [c if isinstance(c, Case) else Case.from_dict(c) for c in cases]
    t0, c0 = time.perf_counter(), time.process_time()
    world = None
    try:
        sc = resolve_scenario(cs[0].scenario)
        veh = load_vehicle(cs[0].vehicle or sc.vehicle or DEFAULT_VEHICLE)
        ws = sc.workspace
        world = PyBulletWorld(veh, Workspace(kind=ws.kind, ceiling=ws.ceiling, wall_clearance=ws.wall_clearance))
    except Exception:  # noqa: BLE001 - each case then fails (or flies) on its own, with its message
        from ..bench.cases import run_case

        return [run_case(c) for c in cs]
    flights = [CaseFlight(c, world=world) for c in cs]
    rows: list[dict[str, Any] | None] = [None] * len(cs)
    wall: dict[int, float] = {}
    steps = [0] * len(cs)
    remaining = [0] * len(cs)
    started = [False] * len(cs)
    alive = list(range(len(cs)))
    try:
        while alive:
            still = []
            for i in alive:
                if remaining[i] > 0:  # between its own controller calls: judged at the next one, as alone
                    still.append(i)
                    continue
                f = flights[i]
                try:
                    if started[i]:
                        f.commanded(f.run.finish_step())
                    if f.flying:
                        remaining[i] = f.run.begin_step()
                        started[i] = True
                except Exception as exc:  # noqa: BLE001 - a failure is a result
                    f.fail(exc)
                if f.flying and remaining[i] > 0:
                    still.append(i)
                else:
                    steps[i] = f.run.plant.step_count if f.run is not None else 0
                    rows[i] = f.finish()  # its vehicle leaves the world now
                    wall[i] = time.perf_counter() - t0
            alive = still
            if not alive:
                break
            taken = lockstep([flights[i].run.plant.dyn for i in alive], world.client, [remaining[i] for i in alive])
            for i in alive:
                remaining[i] = 0 if flights[i].run.plant.crash is not None else remaining[i] - taken
    finally:
        for i, f in enumerate(flights):
            if rows[i] is None:  # an exception outside any one case: report it on each
                f.fail(RuntimeError("the batch stopped"))
                rows[i] = f.finish()
                wall[i] = time.perf_counter() - t0
        if world is not None:
            world.close()
    cpu = time.process_time() - c0
    total = sum(steps) or 1
    out = []
    for i, row in enumerate(rows):
        assert row is not None
        row["cpu_s"] = cpu * steps[i] / total
        row["wall_s"] = wall[i]
        out.append(row)
    return out
