"""Cases flown several at a time in one PyBullet world, stepped together.

Cases that share a vehicle file and a workspace fly in one world: each vehicle in a collision
group of its own (see :class:`~tmdc_console.plants.pybullet_plant.PyBulletWorld`), so they
never touch each other or each other's payloads, and one ``stepSimulation`` moves them all.
Every run keeps its own seed, clock and controller calls; between calls the vehicles step in
lockstep (:func:`~tmdc_console.plants.dynamics.lockstep`).

A world stays full (:func:`fly_stream`): when a run ends its vehicle leaves, and the next case
joins at once, so a worker never idles on the slowest run of a fixed batch. The rows are those
:func:`~tmdc_console.flights.case.run_case` gives for each case alone, to the last bit, whoever
shares the world and whenever they join (``tests/flights/test_batch.py``).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from ..vehicle import DEFAULT_VEHICLE, load_vehicle
from .case import Case, CaseFlight, error_row, resolve_scenario, run_case

MAX_BATCH = 8  # vehicles per world

Emit = Callable[[int, dict[str, Any]], None]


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


def world_size(n_cases: int, workers: int) -> int:
    """Vehicles per world for ``n_cases`` on ``workers``: each worker's share, at most MAX_BATCH."""
    return max(1, min(MAX_BATCH, -(-n_cases // max(workers, 1))))


def grouped(cases: Sequence[Case], order: Sequence[int]) -> list[int]:
    """``order`` with the cases of one :func:`batch_key` together (groups in the order their
    first case comes), so a world changes vehicle or workspace as rarely as it can."""
    groups: dict[Any, list[int]] = {}
    for i in order:
        key = batch_key(cases[i])
        groups.setdefault(key if key is not None else ("solo", i), []).append(i)
    return [i for idx in groups.values() for i in idx]


class CaseSource(Protocol):
    """Where a world gets its cases: a list here, a pipe from the parent in a worker process."""

    @property
    def ended(self) -> bool:
        """No case will come any more."""

    def take(self, wait: bool) -> tuple[int, Case] | None:
        """The next (index, case); None if there is none now (``wait`` False) or ever."""


class ListSource:
    """The cases of a list, in order."""

    def __init__(self, items: Iterable[tuple[int, Case]]) -> None:
        self._items = deque(items)

    @property
    def ended(self) -> bool:
        return not self._items

    def take(self, wait: bool) -> tuple[int, Case] | None:
        return self._items.popleft() if self._items else None


@dataclass
class _Slot:
    index: int
    flight: CaseFlight
    joined: float  # perf_counter when it joined the world
    remaining: int = 0  # physics steps to its next controller call
    started: bool = False
    cpu_s: float = 0.0
    left: bool = False
    dyn: Any = None  # its plant's VehicleDynamics (what lockstep steps)


def _open_world(case: Case) -> Any:
    from ..plants.pybullet_plant import PyBulletWorld, Workspace  # noqa: PLC0415 - pulls in PyBullet: only when this runs

    sc = resolve_scenario(case.scenario)
    veh = load_vehicle(case.vehicle or sc.vehicle or DEFAULT_VEHICLE)
    ws = sc.workspace
    return PyBulletWorld(veh, Workspace(kind=ws.kind, ceiling=ws.ceiling, wall_clearance=ws.wall_clearance))


def fly_stream(source: CaseSource, emit: Emit, size: int) -> None:
    """Fly the cases ``source`` hands out, up to ``size`` vehicles at once in one PyBullet
    world, calling ``emit(index, row)`` as each run ends (rows as :func:`run_case` gives).

    A case with another :func:`batch_key` waits until the world is empty and then opens a new
    one; ``size`` 1 flies each case alone, as :func:`run_case`. A row's ``cpu_s`` is its share
    of the world's CPU time (split evenly among the vehicles flying), ``wall_s`` the wall time
    from joining the world to leaving it.
    """
    from ..plants.dynamics import lockstep  # noqa: PLC0415 - pulls in Cython and cython: only when this runs

    world: Any = None
    key: Any = None
    held: tuple[int, Case] | None = None  # a case for the next world
    slots: list[_Slot] = []
    clock = time.process_time()

    def settle() -> None:
        """The CPU time since the world's vehicles last changed, split evenly among them (read
        only when one joins or leaves: the clock is a system call)."""
        nonlocal clock
        now = time.process_time()
        flying = [s for s in slots if not s.left]
        for s in flying:
            s.cpu_s += (now - clock) / len(flying)
        clock = now

    def leave(s: _Slot) -> None:
        settle()
        s.left = True
        row = s.flight.finish()  # its vehicle leaves the world now
        row["cpu_s"] = s.cpu_s
        row["wall_s"] = time.perf_counter() - s.joined
        emit(s.index, row)

    try:
        while True:
            while len(slots) < size:  # fill the free slots
                item, held = (held if held is not None else source.take(wait=not slots)), None
                if item is None:
                    break
                i, case = item
                k = batch_key(case) if size > 1 else None
                if k is None:  # alone (or it cannot be resolved: it fails in its own run)
                    emit(i, run_case(case))
                    clock = time.process_time()
                    continue
                if world is not None and k != key:
                    if slots:
                        held = item
                        break
                    world.close()
                    world = None
                if world is None:
                    try:
                        world, key = _open_world(case), k
                    except Exception:  # noqa: BLE001 - the case then fails (or flies) on its own, with its message
                        emit(i, run_case(case))
                        clock = time.process_time()
                        continue
                settle()
                slot = _Slot(i, CaseFlight(case, world=world), time.perf_counter())
                slot.dyn = slot.flight.run.plant.dyn if slot.flight.run is not None else None
                slots.append(slot)
            if not slots:
                if held is None and source.ended:
                    break
                continue
            still = []
            for s in slots:
                if s.remaining > 0:  # between its own controller calls: judged at the next one, as alone
                    still.append(s)
                    continue
                f = s.flight
                try:
                    if s.started:
                        f.commanded(f.run.finish_step())
                    if f.flying:
                        s.remaining = f.run.begin_step()
                        s.started = True
                except Exception as exc:  # noqa: BLE001 - a failure is a result
                    f.fail(exc)
                if f.flying and s.remaining > 0:
                    still.append(s)
                else:
                    leave(s)
            slots = still
            if still:
                taken = lockstep([s.dyn for s in still], world.client, [s.remaining for s in still])
                for s in still:
                    s.remaining = 0 if s.dyn.crash is not None else s.remaining - taken
    finally:
        gone = RuntimeError("the batch stopped")
        for s in slots:  # an exception outside any one case: report it on each
            if not s.left:
                s.flight.fail(gone)
                leave(s)
        if held is not None:
            emit(held[0], error_row(held[1], f"{type(gone).__name__}: {gone}"))
        if world is not None:
            world.close()


def run_batch(cases: Sequence[Case | dict[str, Any]]) -> list[dict[str, Any]]:
    """Fly ``cases`` (one :func:`batch_key`) together in one world; one row per case, in order."""
    cs = [c if isinstance(c, Case) else Case.from_dict(c) for c in cases]
    rows: list[dict[str, Any] | None] = [None] * len(cs)
    fly_stream(ListSource(enumerate(cs)), rows.__setitem__, max(len(cs), 1))
    return [r for r in rows if r is not None]
