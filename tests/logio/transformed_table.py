"""The manual's third review table: the transformed cases, truth against what the review decides.

Each row is a flight recorded in the simulator (:mod:`.simlogs`) or the real SITL ULog,
written one of the ways logs in the wild differ; its truth is the simulator's contact (or the
fixture README's land detector times, moved with the transform). ``test_transformed_review.py``
asserts the same cases by property; this table shows them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tmdc_console.logio import LogError, fit_vehicle, load_log
from tmdc_console.logio.model import FlightLog
from tmdc_console.vehicle import load_vehicle

from . import simlogs as S
from .ulog_cut import cut_ulog

REAL = Path(__file__).resolve().parents[2] / "logs" / "fixtures" / "real-logs"
TRUE_HOVER = 100.0 * 2.5 * 9.81 / (4.0 * 16.0)  # % : paper_quad_bare, m g / (4 max thrust)


@dataclass
class Case:
    """One transformed log: how to write it into a folder, and its truth (s on the log's clock)."""

    name: str
    write: Callable[[Path], Path]
    liftoffs: Callable[[], list[float]]
    touchdowns: Callable[[], list[float]]
    hover: str = ""


def _sim(window: tuple[float, float] | None = None) -> tuple[Callable[[], list[float]], Callable[[], list[float]]]:
    def up() -> list[float]:
        f = S.fly("low")
        lo, hi = window if window is not None else (float(f.t[0]), float(f.t[-1]))
        return [f.liftoff - lo] if lo < f.liftoff < hi else []

    def down() -> list[float]:
        f = S.fly("low")
        lo, hi = window if window is not None else (float(f.t[0]), float(f.t[-1]))
        return [f.touchdown - lo] if lo < f.touchdown < hi else []

    return up, down


def _real(late: float = 0.0) -> tuple[Callable[[], list[float]], Callable[[], list[float]]]:
    return (lambda: [18.0 + late]), (lambda: [60.4 + late])


def cases() -> list[Case]:
    low = S.fly("low")
    norm, pwm9, _, _, raw01, _ = (S.PWM_CASES[k][0] for k in S.PWM_CASES)
    up_air = (low.liftoff + 6.0, float(low.t[-1]))
    down_air = (float(low.t[0]), low.touchdown - 6.0)
    y = REAL / "yuneec_parameterchange.ulg"
    held = (low.cmd_t > low.liftoff + 8.0) & (low.cmd_t < low.touchdown - 3.0)
    cmd = f"{float(np.median(low.thrust[held])):.1f} (command)"  # in ground effect, under free air's hover
    return [
        Case(
            "sim, 30 s at 15 cm in ground effect; ULog, motors normalised 0..1 read as raw, no land detector or thrust",
            lambda d: S.to_ulog(low, d / "a.ulg", motors=raw01, pwm_params=False, land_detector=None, thrust_topic=False),
            *_sim(),
            cmd,
        ),
        Case(
            "sim, the same; ULog, PWM 900-2000 us, no range, no land detector, no arming",
            lambda d: S.to_ulog(
                low, d / "b.ulg", motors=pwm9, pwm_params=False, land_detector=None, status=False, thrust_topic=False
            ),
            *_sim(),
            cmd,
        ),
        Case(
            "sim, the same; mavros ROS 1, mocap + RC out 1100-1900 us",
            lambda d: S.to_mavros_bag(low, d / "c.bag", motors=norm),
            *_sim(),
            cmd,
        ),
        Case("sim, the same; mocap pose only", lambda d: S.to_mavros_bag(low, d / "d.bag", motors=None, imu=False), *_sim(), cmd),
        Case(
            "sim, the same; ULog, land detector 2 s late, pose at 30 Hz, clock +5000 s",
            lambda d: S.to_ulog(low, d / "e.ulg", land_detector=2.0, pose_rate=30.0, clock_offset_s=5000.0),
            *(lambda: [u + 2.0 for u in _sim()[0]()], lambda: [v + 2.0 for v in _sim()[1]()]),
            cmd,
        ),
        Case(
            "sim, the same; mavros, starts airborne",
            lambda d: S.to_mavros_bag(low, d / "f.bag", window=up_air),
            *_sim(up_air),
            cmd,
        ),
        Case(
            "sim, the same; ULog, ends airborne, no land detector",
            lambda d: S.to_ulog(low, d / "g.ulg", land_detector=None, thrust_topic=False, window=down_air),
            *_sim(down_air),
            cmd,
        ),
        Case(
            "parked: mocap constant at 0.11 m, RC out held at 1190 us, 55 s",
            lambda d: S.to_mavros_bag(S.parked(low), d / "h.bag", motors=S.Motors(1190, 1190, 2000), constant=True),
            lambda: [],
            lambda: [],
        ),
        Case(
            "sim, climb to 1.2 m, hovers, move; ULog with hover_thrust_estimate, MPC_THR_HOVER 0.5",
            lambda d: S.to_ulog(S.fly("normal"), d / "i.ulg", hte=True, params={"MPC_THR_HOVER": 0.5}),
            lambda: [S.fly("normal").liftoff - float(S.fly("normal").t[0])],
            lambda: [S.fly("normal").touchdown - float(S.fly("normal").t[0])],
            f"{TRUE_HOVER:.1f}",
        ),
        Case("real SITL ULog, clock +1 h", lambda d: cut_ulog(y, d / "j.ulg", shift={"*": 3600.0}), *_real(), "56.3"),
        Case(
            "real SITL ULog, land detector 2 s late",
            lambda d: cut_ulog(y, d / "k.ulg", shift={"vehicle_land_detected": 2.0}),
            *_real(2.0),
            "56.3",
        ),
        Case(
            "real SITL ULog, no land detector or arming",
            lambda d: cut_ulog(y, d / "l.ulg", drop=("vehicle_land_detected", "vehicle_status", "actuator_armed")),
            *_real(),
            "56.3",
        ),
    ]


HEADER = [
    "case",
    "take-off (s): truth / detected",
    "landing (s): truth / detected",
    "decided by",
    "hover thrust (%): truth / fit / PX4",
]


def _times(ts: list[float]) -> str:
    return ", ".join(f"{t:.1f}" for t in ts) or "none"


def _decided(log: FlightLog) -> str:
    src = log.info.get("phase_source") or "-"
    if src.startswith("land detector"):
        n = len(log.info.get("disagreements", []))
        return "land detector" + (f" ({n} disagreement{'s' * (n != 1)} with the fallback shown)" if n else "")
    cue = (log.info.get("levels") or {}).get("cue", "none")
    what = {"motors": "the motors' own idle/hover levels", "thrust": "the thrust's own levels", "none": "position alone"}
    extra = " + pose jitter" if "pose jitter" in src else ""
    return ("arming + " if src.startswith("arming") else "") + what.get(cue, cue) + extra


def _hover(log: FlightLog, truth: str) -> str:
    try:
        fit = fit_vehicle(log, load_vehicle("paper_quad"))
    except LogError as exc:
        return f"{truth or 'none'} / refused: {exc.problem.split(' (')[0]}"
    got = "none" if fit.hover_thrust_pct is None else f"{fit.hover_thrust_pct:.1f}"
    ap = fit.autopilot
    px4 = f"{ap.estimate_pct:.1f} (estimate)" if ap is not None and ap.estimate_pct is not None else "-"
    return f"{truth or '-'} / {got} / {px4}"


def rows(folder: Path) -> list[list[str]]:
    out = []
    for c in cases():
        log = load_log(c.write(folder))
        to = [p.start for p in log.phases if p.kind == "takeoff"]
        td = [e.t for e in log.events if e.kind == "touchdown"]
        out.append(
            [
                c.name,
                f"{_times(c.liftoffs())} / {_times(to)}",
                f"{_times(c.touchdowns())} / {_times(td)}",
                _decided(log),
                _hover(log, c.hover),
            ]
        )
    return out


def markdown(table: list[list[str]]) -> str:
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(r) + " |" for r in table]
    return "\n".join(lines)
