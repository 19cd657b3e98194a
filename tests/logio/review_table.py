"""The log-review table of ``docs/flight-logs.md``: truth against what ``tmdc-console logs`` finds, per fixture.

Real logs: the fixtures in ``logs/fixtures/real-logs`` with the truth their README measured.
Synthetic: the :mod:`.missions` written as mavros ROS 1 bags, mavros ROS 2 bags (sqlite3 and
MCAP) and PX4 uXRCE-DDS ROS 2 bags (px4_msgs) with rosbags; their truth is what the writer put
in (the land detector's times, the hover thrust, the grasp).

    python -m tests.logio.review_table      # print both tables (to paste into docs/flight-logs.md)
"""

from __future__ import annotations

import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from tmdc_console.logio import LogError, fit_vehicle, load_log, replay_log
from tmdc_console.logio.model import FlightLog
from tmdc_console.vehicle import load_vehicle

from . import missions as M
from . import transformed_table as TR
from . import writers as W

REAL = Path(__file__).resolve().parents[2] / "logs" / "fixtures" / "real-logs"

#: the real fixtures' truth, as their README states it (times from the first position sample)
REAL_TRUTH = {
    "pyulog_sample.ulg": {"takeoff": "none (bench, disarmed)", "landing": "none", "hover": "none (never flies)"},
    "pyulog_sample_log_small.ulg": {"takeoff": "2.4", "landing": "3.5", "hover": "none (no hover; MPC_THR_HOVER 45, ~25 logged)"},
    "pyulog_sample_logging_tagged_and_default_params.ulg": {
        "takeoff": "none (never armed)",
        "landing": "none",
        "hover": "none (never flies)",
    },
    "yuneec_parameterchange.ulg": {"takeoff": "18.0", "landing": "60.4", "hover": "56.3"},
}
EVENTS_TRUTH = "no grasp/push; a touchdown per landing"

#: synthetic cases: name -> (mission, writer kind, storage, options)
SYNTHETIC = {
    "mavros ROS 1: vision pose, airborne throughout": (
        "mavros-vision-airborne",
        "ros1",
        {"pose_topic": "/mavros/vision_pose/pose"},
    ),
    "mavros ROS 1: one flight, target_attitude, set points": (
        "mavros-one-flight",
        "ros1",
        {"attitude_topic": "/mavros/setpoint_raw/target_attitude", "setpoints": True},
    ),
    "mavros ROS 1: 92 s mission, never still": ("mavros-long-mission", "ros1", {}),
    "mavros ROS 2 sqlite3: one flight, set points": ("mavros-one-flight", "sqlite3", {"setpoints": True}),
    "mavros ROS 2 MCAP: one flight": ("mavros-one-flight", "mcap", {}),
    "px4_msgs ROS 2 MCAP: grasp in the hover": ("px4-grasp", "mcap", {}),
    "px4_msgs ROS 2 sqlite3: grasp in the hover": ("px4-grasp", "sqlite3", {}),
}


@dataclass
class Row:
    name: str
    truth_takeoff: str
    takeoff: str
    truth_landing: str
    landing: str
    truth_events: str
    events: str
    truth_hover: str
    hover: str
    replay: str

    def cells(self) -> list[str]:
        return [
            self.name,
            f"{self.truth_takeoff} / {self.takeoff}",
            f"{self.truth_landing} / {self.landing}",
            f"{self.truth_events} / {self.events}",
            f"{self.truth_hover} / {self.hover}",
            self.replay,
        ]


HEADER = [
    "log",
    "take-off (s): truth / detected",
    "landing (s): truth / detected",
    "events: truth / detected",
    "hover thrust (%): truth / fitted",
    "replay: TMDC thrust corr, rmse",
]


def markdown(rows: list[Row]) -> str:
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(r.cells()) + " |" for r in rows]
    return "\n".join(lines)


def _times(log: FlightLog, kind: str) -> str:
    if kind == "takeoff":
        ts = [p.start for p in log.phases if p.kind == "takeoff"]
        airborne = log.phases and log.phases[0].kind != "ground"
        return ", ".join(f"{t:.1f}" for t in ts) or ("none (airborne at the start)" if airborne else "none")
    ts = [p.end for p in log.phases if p.kind == "land"]
    airborne = log.phases and log.phases[-1].kind != "ground"
    return ", ".join(f"{t:.1f}" for t in ts) or ("none (airborne at the end)" if airborne else "none")


def _events(log: FlightLog) -> str:
    out = []
    for e in log.events:
        if e.source != "detected" or e.kind == "takeoff":  # the take-off column has them
            continue
        if e.kind == "touchdown":
            peak = e.params.get("peak_accel")
            out.append(f"touchdown {e.t:.1f}" + (f" hard ({peak:.0f} m/s^2)" if e.params.get("hard") else ""))
        else:
            out.append(f"{e.kind} {e.t:.1f} ({e.confidence:.1f})")
    return ", ".join(out) or "none"


def _hover(log: FlightLog) -> str:
    try:
        fit = fit_vehicle(log, load_vehicle("paper_quad"))
    except LogError as exc:
        return "refused: " + exc.problem.split(" (")[0]
    return "none" if fit.hover_thrust_pct is None else f"{fit.hover_thrust_pct:.1f}"


def _replay(log: FlightLog) -> str:
    try:
        res = replay_log(log, "tmdc")
    except LogError as exc:
        if "known set point" in exc.problem:
            return "refused: no known set point"
        return "refused: " + exc.problem.split(" (")[0]
    s = res.stats.get("thrust")
    if s is None:
        return "no thrust"
    corr = "n/a (constant)" if not math.isfinite(s["corr"]) else f"{s['corr']:.2f}"
    return f"{corr}, {s['rmse']:.1f} %"


def _row(name: str, log: FlightLog, truth: dict[str, str]) -> Row:
    return Row(
        name,
        truth["takeoff"],
        _times(log, "takeoff"),
        truth["landing"],
        _times(log, "landing"),
        truth["events"],
        _events(log),
        truth["hover"],
        _hover(log),
        _replay(log),
    )


def real_rows() -> list[Row]:
    rows = []
    for name, truth in REAL_TRUTH.items():
        rows.append(_row(f"`{name}` (real)", load_log(REAL / name), {**truth, "events": EVENTS_TRUTH}))
    return rows


def write_synthetic(name: str, folder: Path) -> tuple[Path, M.Mission]:
    """Write one synthetic case (see :data:`SYNTHETIC`) into ``folder``."""
    key, kind, opts = SYNTHETIC[name]
    m = M.missions()[key]
    stem = folder / "".join(c if c.isalnum() else "_" for c in name)
    if key.startswith("px4"):
        ts = W.typestore()
        return W.write_ros2(stem, M.px4_messages(m, ts), ts, kind), m
    ros1 = kind == "ros1"
    ts = W.typestore(ros1)
    msgs = M.mavros_messages(m, ts, ros1=ros1, **opts)
    return (W.write_ros1(stem.with_suffix(".bag"), msgs, ts) if ros1 else W.write_ros2(stem, msgs, ts, kind)), m


def _truth(m: M.Mission) -> dict[str, str]:
    fl = m.detector_flights()
    takeoff = ", ".join(f"{a:.1f}" for a, _ in fl if a is not None) or "none (airborne at the start)"
    landing = ", ".join(f"{b:.1f}" for _, b in fl if b is not None) or "none (airborne at the end)"
    events = ([f"grasp {m.t_grasp:.1f}"] if m.t_grasp is not None else []) + [
        f"touchdown {b:.1f}" for _, b in fl if b is not None
    ]
    return {"takeoff": takeoff, "landing": landing, "events": ", ".join(events) or "none", "hover": f"{m.hover_pct:.1f}"}


def write_all(folder: Path) -> dict[str, tuple[Path, M.Mission]]:
    """Every synthetic case written into ``folder``: name -> (path, mission)."""
    return {name: write_synthetic(name, folder) for name in SYNTHETIC}


def synthetic_rows(written: dict[str, tuple[Path, M.Mission]]) -> list[Row]:
    return [_row(name, load_log(path), _truth(m)) for name, (path, m) in written.items()]


def tables(written: dict[str, tuple[Path, M.Mission]], folder: Path) -> str:
    """The three tables as ``docs/flight-logs.md`` shows them (``folder``: where the transformed
    cases are written)."""
    return (
        "Real logs (recorded by others, `logs/fixtures/real-logs`):\n\n"
        + markdown(real_rows())
        + "\n\nSynthetic bags (written with rosbags in the real message shapes; they check the readers):\n\n"
        + markdown(synthetic_rows(written))
        + "\n\nTransformed cases (flights recorded in the simulator and the real SITL ULog, written the ways logs differ):\n\n"
        + TR.markdown(TR.rows(folder))
    )


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        sys.stdout.write(tables(write_all(Path(tmp)), Path(tmp)) + "\n")
