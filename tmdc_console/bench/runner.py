"""Run many cases in parallel: one process per core, a progress bar, rows back in case order.

    rows = run_cases(cases, workers=2)

``cases`` are :class:`~tmdc_console.bench.cases.Case` objects (or their dicts); each row is
the plain-data result of :func:`~tmdc_console.bench.cases.run_case`. Runs are independent
and deterministic in their seed, so the rows do not depend on ``workers`` or on the order in
which the pool finishes them. The longest scenarios are started first so the last minutes
are not spent waiting on one long run. Any other runner (a cluster, Ray) only has to honour
the same signature: ``runner(cases, workers) -> rows``.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

from ..loop.runner import expected_duration
from .cases import Case, resolve_scenario, run_case

Runner = Callable[[Sequence[Case], int], list[dict[str, Any]]]


def _init_worker(niceness: int) -> None:
    if niceness:
        try:
            os.nice(niceness)
        except OSError:
            pass


def _work(item: tuple[list[int], list[dict[str, Any]]]) -> tuple[list[int], list[dict[str, Any]]]:
    idx, cases = item
    return idx, _fly(cases)


def _fly(cases: Sequence[Case | dict[str, Any]]) -> list[dict[str, Any]]:
    """One case alone, or several together in one PyBullet world (a batch)."""
    if len(cases) == 1:
        return [run_case(cases[0])]
    from ..sweep.batch import run_batch

    return run_batch(cases)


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
) -> list[dict[str, Any]]:
    """Fly every case; returns one result row per case, in the order given.

    workers: processes (1 runs in this process, no pool). niceness: added to each worker's
    nice value. progress: a tqdm bar on stderr. on_row(index, row) is called as rows arrive.
    batch: fly up to this many cases that share a vehicle and workspace together in one
    PyBullet world (:mod:`tmdc_console.sweep.batch`; the same rows, less PyBullet per step).
    """
    cs = [c if isinstance(c, Case) else Case.from_dict(c) for c in cases]
    rows: list[dict[str, Any] | None] = [None] * len(cs)
    order = _order(cs)
    if batch > 1:
        from ..sweep.batch import make_batches

        groups = make_batches(cs, order, batch)
    else:
        groups = [[i] for i in order]
    crashes = 0
    bar = None
    pool = None
    if workers > 1 and len(groups) > 1:
        # fork: workers inherit the imported project, and a caller's script needs no
        # `if __name__ == "__main__"` guard; each worker opens its own PyBullet client
        ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        pool = ctx.Pool(min(workers, len(groups)), initializer=_init_worker, initargs=(niceness,))
    if progress:
        from tqdm import tqdm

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
        if pool is None:  # in this process (its niceness is the caller's business)
            for g in groups:
                for i, row in zip(g, _fly([cs[i] for i in g]), strict=True):
                    done(i, row)
        else:
            items = [(g, [cs[i].to_dict() for i in g]) for g in groups]
            for g, got in pool.imap_unordered(_work, items, chunksize=1):
                for i, row in zip(g, got, strict=True):
                    done(i, row)
            pool.close()
            pool.join()
    finally:
        if pool is not None:
            pool.terminate()
        if bar is not None:
            bar.close()
    return [r for r in rows if r is not None]
