"""Log review of a PX4 log: TMAF's thrust estimate replayed over the logged acceleration and
thrust, beside the autopilot's own hover_thrust_estimate (the synthetic flight's grasp raises the
hover thrust by 20 %; its PX4 estimate follows with a 15 s time constant, as PX4's does)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tmdc_console.logio import load_log, replay_log
from tmdc_console.logio.report import write_replay

from . import writers as W
from .flights import Flight

FLIGHT = Flight()


def at(res, t):
    return int(np.searchsorted(res.t, t))


def test_a_px4_logs_hover_thrust_estimate_is_read_and_set_beside_the_replayed_gamma(tmp_path: Path) -> None:
    path, counts = W.write_ulog(tmp_path / "hte.ulg", FLIGHT, hte=True)
    log = load_log(path)
    assert {t.topic: t.role for t in log.topics}["hover_thrust_estimate"] == "hover_estimate"
    assert log.has("hover_estimate") and len(log["hover_estimate"]) == counts["hover_thrust_estimate"]
    res = replay_log(log, "tmdc")
    logged, replayed = res.estimates["logged"], res.estimates["replayed"]
    h0, h1 = FLIGHT.hover_pct, FLIGHT.hover_pct * FLIGHT.grasp_ratio
    assert log["hover_estimate"].t[0] < 0.1  # the log's clock starts with the flight's
    before, after = at(res, FLIGHT.t_grasp - 1.0), at(res, FLIGHT.t_grasp + 2.0)
    # before the grasp both estimates are the hover thrust; 2 s after, Gamma has the new one and
    # PX4's estimate has moved 1 - exp(-2 / 15) = 12 % of the way
    assert abs(logged[before] - h0) < 0.5 and abs(replayed[before] - h0) < 2.0
    assert abs(replayed[after] - h1) < 2.5
    assert logged[after] < h0 + 0.2 * (h1 - h0)
    assert res.estimate_stats["samples"] > 100 and res.estimate_stats["mean"] > 0  # Gamma ahead of h after the grasp
    assert np.isnan(logged[at(res, FLIGHT.t_liftoff + 1.0)])  # not yet valid: not shown
    files = write_replay(res, log, tmp_path / "replay")
    assert files["replay.png"].stat().st_size > 10_000
    assert "estimate_stats" in res.as_dict()


def test_a_log_without_one_replays_as_before(tmp_path: Path) -> None:
    path, _ = W.write_ulog(tmp_path / "plain.ulg", FLIGHT)
    res = replay_log(load_log(path), "tmdc")
    assert set(res.estimates) == {"replayed"} and res.estimate_stats == {}
