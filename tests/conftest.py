"""How ``tests/run`` shares two cores among three test workers.

Most of the suite's time is spent waiting on the wall clock -- MAVLink and HIL flights beside
their real-time peers, browsers at the console's pace -- and two workers leave about half of the
CPU idle. Three fill it, but three without rules starved those peers in one run of three (a
link lost, a landing raced), and the likeliest culprit is a file that starts its own pool of
worker processes: it fills both cores by itself. So those files share one group (``--dist
loadgroup`` runs a group in one worker, one file after another) and run niced; every other file
is a group of its own: a file's tests and fixtures stay in one worker, as with ``--dist
loadfile``.

The longest groups start first (``tests/run`` passes ``--no-loadscope-reorder`` so the workers
take them in this order): by default the one- and two-test files came last, and the suite ended
with one worker finishing a two-minute browser session while the others idled.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

import pytest

#: files that run a pool of worker processes (a bench, sweeps, a pytest of the Python sources)
PROCESS_POOLS = frozenset(
    {
        "tests/bench/test_bench.py",
        "tests/flights/test_batch.py",
        "tests/sim/test_compiled.py",
        "tests/sweep/test_autotune.py",
        "tests/sweep/test_results_in_console.py",
        "tests/sweep/test_sweep.py",
    }
)
POOL_GROUP = "process-pools"
ROOT = Path(__file__).resolve().parents[1]

#: the longest groups, s of one worker in a full run of ``tests/run`` on 2 cores (summed per file
#: from ``--durations=0``; the pool files together). Roughly right is enough: they only decide
#: what starts first.
LONGEST: dict[str, float] = {
    "tests/server/test_browser.py": 141,
    POOL_GROUP: 107,
    "tests/hil/test_px4_user.py": 93,
    "tests/server/test_slow_browser.py": 89,
    "tests/server/test_kill_bar.py": 67,
    "tests/hil/test_vehicle_px4.py": 59,
    "tests/hil/test_offboard_udp.py": 50,
    "tests/logio/test_synthetic_review.py": 43,
    "tests/hil/test_peer_lock.py": 40,
    "tests/logio/test_transformed_review.py": 38,
    "tests/server/test_ab_like_with_like.py": 29,
    "tests/logio/test_bombs.py": 27,
    "tests/hil/test_hil_sim.py": 27,
    "tests/server/test_console_link.py": 26,
    "tests/hil/test_fuzz.py": 25,
    "tests/server/test_page_injection.py": 25,
    "tests/server/test_link_kill_path.py": 25,
    "tests/server/test_api.py": 25,
}


def group_of(nodeid: str) -> str:
    """The xdist group of a test or module node: its file, or the pool group."""
    path = nodeid.split("::", 1)[0]
    return POOL_GROUP if path in PROCESS_POOLS else path


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    gone = sorted(f for f in {*PROCESS_POOLS, *LONGEST} - {POOL_GROUP} if not (ROOT / f).is_file())
    if gone:
        raise pytest.UsageError(f"tests/conftest.py names test files that are gone: {', '.join(gone)}")
    for item in items:
        item.add_marker(pytest.mark.xdist_group(group_of(item.nodeid)))
    # a stable sort: each file's tests stay together and in their order, the rest in theirs
    items.sort(key=lambda item: -LONGEST.get(group_of(item.nodeid), 0.0))


@pytest.fixture(autouse=True, scope="module")
def _process_pools_yield_the_cores(request: pytest.FixtureRequest) -> Iterator[None]:
    """A pool file runs niced, as ``tmdc-console bench --nice`` on a shared machine: its worker
    processes take what the real-time peers of the other test workers leave."""
    if group_of(request.node.nodeid) != POOL_GROUP:
        yield
        return
    before = os.getpriority(os.PRIO_PROCESS, 0)
    os.setpriority(os.PRIO_PROCESS, 0, min(before + 10, 19))  # this thread and what it starts
    try:
        yield
    finally:
        with contextlib.suppress(PermissionError):  # raising it back needs root: else it stays nice
            os.setpriority(os.PRIO_PROCESS, 0, before)
