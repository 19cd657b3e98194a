"""Run many cases in parallel: one process per core, a progress bar, rows back in case order.

    rows = run_cases(cases, workers=2)

``cases`` are :class:`~tmdc_console.flights.case.Case` objects (or their dicts); each row is
the plain-data result of :func:`~tmdc_console.flights.case.run_case`. Runs are independent
and deterministic in their seed, so the rows do not depend on ``workers`` or on the order in
which the pool finishes them. The longest scenarios are started first so the last minutes
are not spent waiting on one long run. Any other runner (a cluster, Ray) only has to honour
the same signature: ``runner(cases, workers) -> rows``.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import os
import signal
import sys
from collections import deque
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

from ..loop.runner import expected_duration
from .batch import ListSource, fly_stream, grouped
from .case import Case, error_row, resolve_scenario

Runner = Callable[[Sequence[Case], int], list[dict[str, Any]]]


def _init_worker(niceness: int) -> None:
    # Ctrl-C reaches the whole process group: the parent stops the workers, they say nothing
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if niceness:
        try:
            os.nice(niceness)
        except OSError:
            pass
    # A worker is ours alone, so its garbage collector can be tuned to what it does: the
    # project's imported objects never become garbage (frozen: no collection walks them
    # again), and a flight allocates many short-lived tuples and floats but few cycles, so
    # the young generation is collected every 10000 allocations, not 700. A worker's time in
    # the collector drops from about 2.5 % to under 1 %.
    gc.freeze()
    gc.set_threshold(10_000, 10, 10)


class _PipeSource:
    """A worker's cases, sent by the parent one at a time (see :class:`_Worker`)."""

    def __init__(self, conn: Connection) -> None:
        self.conn = conn
        self.ended = False

    def take(self, wait: bool) -> tuple[int, Case] | None:
        if self.ended or (not wait and not self.conn.poll()):
            return None
        try:
            msg = self.conn.recv()
        except EOFError:  # the parent is gone: finish what flies, take nothing more
            msg = ("end",)
        if msg[0] == "end":
            self.ended = True
            return None
        return msg[1], Case.from_dict(msg[2])


def _serve(conn: Connection, niceness: int, size: int) -> None:
    """A worker process: fly what the parent sends, send each row back as its run ends."""

    _init_worker(niceness)
    fly_stream(_PipeSource(conn), lambda i, row: conn.send((i, row)), size)
    conn.close()


class _Worker:
    """One worker process and the cases sent to it that have no row yet. A ``solo`` worker
    flies one case at a time, alone: the cases a dead worker left."""

    def __init__(self, ctx: Any, niceness: int, size: int, solo: bool = False) -> None:
        self.solo = solo
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, niceness, 1 if solo else size), daemon=True)
        self.proc.start()
        child.close()
        self.inflight: list[int] = []
        self.ended = False  # told that no more cases will come

    def send(self, i: int, case: Case) -> None:
        self.conn.send(("case", i, case.to_dict()))
        self.inflight.append(i)

    def end(self) -> None:
        self.conn.send(("end",))
        self.ended = True

    def stop(self) -> None:
        if self.proc.is_alive():
            self.proc.terminate()
        self.proc.join(5)
        self.conn.close()


def _died(proc: Any) -> str:
    code = proc.exitcode
    how = f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"
    return f"WorkerDied: the process flying this case alone died ({how}); so did the one that flew it first"


def _fly_pool(
    cs: Sequence[Case],
    order: Sequence[int],
    workers: int,
    size: int,
    niceness: int,
    done: Callable[[int, dict[str, Any]], None],
    on_idle: Callable[[], None] | None,
) -> None:
    """Fly ``cs`` on ``workers`` processes, each with a world of ``size`` vehicles.

    Cases go out in ``order``, one at a time, as rows come back: each worker holds its world's
    ``size`` cases and one more waiting in its pipe, so a freed slot fills at once and the
    workers finish together. A worker that dies (killed, out of memory, a crash in PyBullet)
    is replaced, and each case it was flying is flown again, alone, in a solo worker: a case
    whose solo worker dies too gets an error row, and the others their rows. The parent never
    waits on a dead worker.
    """
    # fork: workers inherit the imported project, and a caller's script needs no
    # `if __name__ == "__main__"` guard; each worker opens its own PyBullet clients
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    pending = deque(order)
    retry: deque[int] = deque()  # left by a dead worker: each flies again, alone
    n_workers = min(workers, len(cs))
    pool = [_Worker(ctx, niceness, size) for _ in range(n_workers)]
    idle_told = False

    def feed() -> None:
        sent = True
        while pending and sent:  # round robin, so a short list still spreads over every worker
            sent = False
            for w in pool:
                if pending and not w.solo and not w.ended and len(w.inflight) <= size:
                    i = pending.popleft()
                    w.send(i, cs[i])
                    sent = True
        if retry and not any(w.solo and not w.ended for w in pool):
            pool.append(_Worker(ctx, niceness, size, solo=True))
        for w in pool:
            if w.solo and not w.ended and not w.inflight:  # one at a time: a death names its case
                if retry:
                    i = retry.popleft()
                    w.send(i, cs[i])
                else:
                    w.end()
            elif not w.solo and not pending and not w.ended:
                w.end()

    def receive(w: _Worker) -> bool:
        """Take one row from ``w``'s pipe; False if the pipe is closed (the worker is gone)."""
        try:
            i, row = w.conn.recv()
        except (EOFError, OSError):
            return False
        w.inflight.remove(i)
        done(i, row)
        return True

    def retire(w: _Worker) -> None:
        while w.conn.poll() and receive(w):  # rows it sent before it went are still in the pipe
            pass
        w.stop()
        pool.remove(w)
        for i in w.inflight:
            if w.solo:
                done(i, error_row(cs[i], _died(w.proc)))
            else:
                retry.append(i)
        if pending and not w.solo:
            pool.append(_Worker(ctx, niceness, size))

    try:
        feed()
        while pool:
            ready = wait([w.conn for w in pool] + [w.proc.sentinel for w in pool])
            for r in ready:
                w = next((w for w in pool if r is w.conn or r == w.proc.sentinel), None)
                if w is None:
                    continue  # retired a moment ago
                if r is not w.conn or not receive(w):  # it died, or is exiting
                    w.proc.join(5)
                    retire(w)
            feed()
            busy = sum(1 for w in pool if w.inflight)
            if not busy and not pending and not retry:
                break
            if on_idle is not None and not idle_told and not pending and busy < n_workers:
                idle_told = True
                on_idle()
    finally:
        for w in pool:
            w.stop()


def _order(cases: Sequence[Case]) -> list[int]:
    """Indices longest-first (by the scenario's nominal duration; TMAF+GT lands slowly)."""

    def cost(c: Case) -> float:
        try:
            d = expected_duration(resolve_scenario(c.scenario))
        except Exception:  # noqa: BLE001 - a bad case fails in its worker, with its message
            d = 0.0
        return d * (1.5 if c.controller == "tmaf-gt" else 1.0)

    return sorted(range(len(cases)), key=lambda i: -cost(cases[i]))


def run_cases(
    cases: Sequence[Case | dict[str, Any]],
    workers: int = 2,
    progress: bool = True,
    desc: str = "bench",
    niceness: int = 0,
    on_row: Callable[[int, dict[str, Any]], None] | None = None,
    batch: int = 1,
    on_idle: Callable[[], None] | None = None,
) -> list[dict[str, Any]]:
    """Fly every case; returns one result row per case, in the order given.

    workers: processes (1 runs in this process, no pool). niceness: added to each worker's
    nice value. progress: a tqdm bar on stderr. on_row(index, row) is called as rows arrive.
    batch: fly up to this many cases that share a vehicle and workspace together in one
    PyBullet world (:mod:`.batch`; the same rows, less PyBullet per step).
    on_idle(): called once, in this process, when the last cases fly and a worker's core is
    free (a sweep warms its plotting there).
    """

    cs = [c if isinstance(c, Case) else Case.from_dict(c) for c in cases]
    rows: list[dict[str, Any] | None] = [None] * len(cs)
    order = _order(cs)
    if batch > 1:
        order = grouped(cs, order)
    crashes = 0
    bar = None
    if progress:
        from tqdm import tqdm  # noqa: PLC0415 - tqdm loads only when this runs

        bar = tqdm(total=len(cs), desc=desc, unit="run", file=sys.stderr, dynamic_ncols=True, leave=True)

    def done(i: int, row: dict[str, Any]) -> None:
        nonlocal crashes
        rows[i] = row
        if not row["ok"] or (row["metrics"] or {}).get("crash"):
            crashes += 1
        if on_row is not None:
            on_row(i, row)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{cs[i].scenario_name}[{cs[i].controller}] crashes/errors={crashes}", refresh=False)

    try:
        if workers > 1 and len(cs) > 1:
            _fly_pool(cs, order, workers, batch, niceness, done, on_idle)
        else:  # in this process (its niceness is the caller's business)
            fly_stream(ListSource((i, cs[i]) for i in order), done, batch)
    finally:
        if bar is not None:
            bar.close()
    return [r for r in rows if r is not None]
