"""A flight that never ends keeps its memory bounded; a NaN in the physics ends a flight as a
crash with a reason, never as NaN numbers (the real PyBullet plant and controller)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from tmdc_console.live.session import TRACE_WINDOW, Session
from tmdc_console.loop.runner import SimRun
from tmdc_console.loop.trace_window import BLOCK, TraceWindow
from tmdc_console.scenarios import scenario_from_mapping
from tmdc_console.vehicle import load_vehicle

HOVER = {"name": "hover", "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"duration": 600}}]}


def _rows_bytes(rows) -> int:
    """What a list of run rows holds (the tuples, their arrays and floats)."""
    seen = 0
    for row in rows:
        seen += sys.getsizeof(row) + sum(x.nbytes + 112 if isinstance(x, np.ndarray) else sys.getsizeof(x) for x in row)
    return seen


@pytest.mark.slow
def test_a_console_run_keeps_a_bounded_trace_of_its_last_seconds():
    """Before: every controller call added about 1 kB to an unbounded list (4.4 MB per flight
    minute at 80 Hz), so a console left flying grew without end."""
    run = SimRun(scenario_from_mapping(HOVER), load_vehicle("paper_quad"), trace_window=10.0)
    lengths = []
    while run.plant.time < 40.0:
        run.step()
        if run._call_k % 400 == 0:  # noqa: SLF001 - the run's trace buffer is what is measured
            lengths.append(len(run._rows))  # noqa: SLF001 - the run's trace buffer is what is measured
    cap = int(10.0 * 80) + 2 * BLOCK  # the window, the block it straddles, the rows being filled
    assert max(lengths) <= cap, (max(lengths), cap)
    assert lengths[-1] >= 10.0 * 80  # it keeps what it promises
    tr = run.trace()
    assert 9.9 <= tr.t[-1] - tr.t[0] <= 10.0 + 1e-9 and abs(tr.t[-1] - run.plant.time) < 1e-9
    assert abs(tr.p[-1, 2] - 0.5) < 0.05  # the newest rows are the flight's own
    blocks = run._rows._blocks  # noqa: SLF001 - the run's trace buffer is what is measured
    packed = sum(a.nbytes for blk in blocks for a in blk.__dict__.values()) / sum(blk.t.size for blk in blocks)
    full = SimRun(scenario_from_mapping(HOVER), load_vehicle("paper_quad"))
    while full.plant.time < 10.0:
        full.step()
    as_rows = _rows_bytes(full._rows) / len(full._rows)  # noqa: SLF001 - the run's trace buffer is what is measured
    print(f"\nper controller call: {as_rows:.0f} B as rows, {packed:.0f} B packed")
    assert packed < as_rows / 3
    run.close()
    full.close()


def test_the_console_flies_with_a_bounded_trace():
    s = Session(record=False)
    try:
        assert isinstance(s.run._rows, TraceWindow) and s.run._rows.seconds == TRACE_WINDOW  # noqa: SLF001 - the run's trace buffer is what is measured
    finally:
        s.stop()


def test_a_trace_window_drops_whole_blocks_and_trims_to_its_length():
    w = TraceWindow(seconds=5.0)
    z3 = np.zeros(3)
    for k in range(10 * BLOCK):
        t = k / 80.0
        w.append((t, z3, z3, (0.0, 0.0, 0.0), z3, 0.0, (True, True, True), 50.0, 0.0, 0.0, 0.0, z3, 0, True))
    assert len(w) <= 5.0 * 80 + 2 * BLOCK
    tr = w.trace()
    assert tr.t[0] >= tr.t[-1] - 5.0 and tr.t[-1] == (10 * BLOCK - 1) / 80.0
    assert tr.pos_mode.dtype == bool and tr.phase.dtype.kind == "i"


@pytest.mark.slow
def test_a_nan_in_the_physics_is_a_crash_with_a_reason_and_no_nan_reaches_the_trace():
    """Before: a NaN push reached PyBullet; the state, the EKF and every metric went NaN and
    the run reported "max tilt nan deg"."""
    run = SimRun(scenario_from_mapping(HOVER), load_vehicle("paper_quad"))
    while run.plant.time < 8.0:
        run.step()
    before = run.plant.truth().p.copy()
    run.plant.push((math.nan, 0.0, 0.0), 0.3)  # below every validation: the plant's own method
    result = run.run(max_time=20.0)
    crash = result.metrics.crash
    assert crash is not None and "physics diverged" in crash["reason"] and "nan" in crash["reason"]
    assert abs(crash["t"] - 8.0) < 0.01
    tr = result.trace
    for name in ("p", "v", "rpy", "thrust", "p_est"):
        assert np.isfinite(getattr(tr, name)).all(), name
    assert math.isfinite(result.metrics.max_tilt_deg)
    assert np.allclose(run.plant.truth().p, before, atol=0.01)  # left where it was, at rest
    run.close()
