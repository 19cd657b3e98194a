"""Levels learned from the log itself, for the phase detector's fallback (:mod:`.phases`).

A log is read against itself, not against a range assumed for every vehicle:

- **Motor output** (the mean of the motors' outputs *as logged*: PWM us or normalised, no range
  applied) and the **thrust set point** (% of full thrust): the log's *idle* is its output while
  disarmed, or else its lowest steady level (a 1 s window whose spread is under a tenth of the
  output's own); its *hover* the median of the output above halfway from idle to its 98th
  percentile. The two are told apart only when hover stands above idle by
  :data:`SEPARATION` of the hover's output above the output's *zero* (stopped: 0 for a
  normalised output or a thrust, the low end of the range the mapping or the log gives, else
  the output while disarmed, else 1000 us, assumed and said) and by 5 robust sigmas of the
  output's own short-term noise. Then the vehicle is flying by its output where the output is
  above halfway from idle to hover. A motor output that holds one level (a disarmed vehicle's
  1190 us) says nothing of flight; a thrust set point that holds one level is judged on its own
  0-100 % scale (flying above :data:`CUE_MIN`, an assumption the levels name).
- **Pose noise floor** (m): the RMS of the position less its 2 s running mean, over 2 s; the
  floor is its 5th percentile over the log (a vehicle on the ground under motion capture moves
  less than a millimetre, in the air centimetres). Without a usable output, a still stretch
  whose jitter is over :data:`QUIET` x the floor is not taken as the ground.
- **Vibration** (m/s^2): the IMU's specific force less its 0.25 s running mean, RMS over 1 s, at
  the IMU's own rate: at rest (the 5th percentile) and in flight (the median while airborne).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .model import Series
from .normalize import Grid
from .smoothing import mad_sigma, moving_average

SEPARATION = 0.25  # hover above idle by this share of hover above zero: two levels, not one
NOISE_SIGMAS = 5.0  # ... and by this many robust sigmas of the output's own noise
STEADY_SPREAD = 0.1  # a 1 s window spreading less than this share of the output's range is steady
CUE_MIN = 15.0  # %: a one-level thrust set point above this is flying (assumed: no idle in the log)
QUIET = 3.0  # pose jitter within this many floors is the ground's stillness
FLOOR_MIN = 1e-4  # m: the pose floor is never taken below a tenth of a millimetre (quantisation)
JITTER_S = 2.0  # s: the pose jitter's window
DEFAULT_ZERO_US = 1000.0  # us: a PWM output's zero when nothing in the log gives one


@dataclass
class OutputLevels:
    """One output's learned levels, in its own ``unit`` ("us", "normalised" or "%"): ``zero``
    (stopped), ``idle``, ``hover`` (None: no level above idle), whether they are told apart
    (``separated``) and the flying ``threshold`` between them, each with where it came from."""

    signal: str  # "motors" or "thrust"
    source: str
    unit: str
    zero: float
    zero_from: str
    idle: float
    idle_from: str
    hover: float | None
    noise: float
    separated: bool
    threshold: float | None
    note: str

    def flying(self, x: np.ndarray) -> np.ndarray:
        """Where ``x`` (this output on the grid) says flying."""
        if self.threshold is None:
            return np.zeros(len(x), bool)
        return np.isfinite(x) & (np.nan_to_num(x, nan=-np.inf) > self.threshold)


@dataclass
class LogLevels:
    """What the log taught the detector (see the module docstring). ``cue``: what decides
    "flying" from the output ("motors", "thrust", "thrust scale (assumed)" or "none");
    ``notes``: what was learned, and where nothing was, what was assumed."""

    motors: OutputLevels | None = None
    thrust: OutputLevels | None = None
    cue: str = "none"
    pose_floor_m: float | None = None
    pose_air_m: float | None = None
    vibration_rest: float | None = None
    vibration_flight: float | None = None
    hover_output: float | None = None  # the cue signal's median where the vehicle holds height (after the phases)
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return _plain(asdict(self))


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return None if not np.isfinite(obj) else round(float(obj), 6)
    return obj


def _steady_idle(x: np.ndarray, n_win: int) -> float | None:
    """The lowest median of a steady 1 s window (spread under a tenth of the output's range)."""
    ok = np.isfinite(x)
    spread_all = float(np.percentile(x[ok], 99) - np.percentile(x[ok], 1))
    meds = []
    for i in range(0, len(x) - n_win + 1, max(n_win // 2, 1)):
        w = x[i : i + n_win]
        w = w[np.isfinite(w)]
        if len(w) < 0.8 * n_win:
            continue
        if float(np.percentile(w, 95) - np.percentile(w, 5)) <= STEADY_SPREAD * spread_all:
            meds.append(float(np.median(w)))
    return min(meds) if meds else None


def learn_output(
    x: np.ndarray, rate: float, disarmed: np.ndarray, signal: str, source: str, unit: str, given_zero: float | None = None
) -> OutputLevels | None:
    """The levels of one output on the grid (see the module docstring); None if it is logged
    for under a second."""
    known = np.isfinite(x)
    if known.sum() < rate:
        return None
    n_win = max(int(rate), 3)
    xs = moving_average(x, int(0.3 * rate))
    xs[~known] = np.nan
    off = known & disarmed
    if off.sum() >= rate:
        idle, idle_from = float(np.median(xs[off])), "while disarmed"
    else:
        steady = _steady_idle(xs, n_win)
        if steady is not None:
            idle, idle_from = steady, "its lowest steady level"
        else:
            idle, idle_from = float(np.percentile(xs[known], 5)), "its 5th percentile (no steady level)"
    if unit == "%":
        zero, zero_from = 0.0, "0 % (a thrust)"
    elif unit == "normalised":
        neg = float(np.nanmin(xs)) < -0.05
        zero, zero_from = (-1.0, "-1 (a -1..1 output)") if neg else (0.0, "0 (a 0..1 output)")
    elif given_zero is not None:
        zero, zero_from = float(given_zero), "the range's low end"
    elif off.sum() >= rate:
        zero, zero_from = idle, "the output while disarmed"
    else:
        zero, zero_from = DEFAULT_ZERO_US, f"{DEFAULT_ZERO_US:g} us (assumed: nothing in the log gives it)"
    zero = min(zero, idle)
    top = float(np.percentile(xs[known], 98))
    upper = known & (xs > idle + 0.5 * (top - idle))
    hover = float(np.median(xs[upper])) if upper.sum() >= rate and top > idle else None
    noise = mad_sigma((x - moving_average(x, int(0.5 * rate)))[known])
    gap = (hover - idle) if hover is not None else 0.0
    separated = hover is not None and gap >= SEPARATION * (hover - zero) and gap > NOISE_SIGMAS * noise and gap > 0
    fmt = _formatter(unit)
    if separated:
        threshold = idle + 0.5 * gap
        note = f"{signal} ({source}): idle {fmt(idle)} ({idle_from}), hover {fmt(hover)}; flying above {fmt(threshold)}"
    else:
        threshold = None
        level = fmt(hover) if hover is not None else fmt(idle)
        note = f"{signal} ({source}): one level (idle {fmt(idle)} {idle_from}, top {level}): no idle-to-hover step to learn from"
    return OutputLevels(signal, source, unit, zero, zero_from, idle, idle_from, hover, noise, separated, threshold, note)


def _formatter(unit: str) -> Any:
    """A value of an output in ``unit``, as text."""
    return {"us": lambda v: f"{v:.0f} us", "%": lambda v: f"{v:.1f} %"}.get(unit, lambda v: f"{v:.3f}")


def motor_unit(raw: np.ndarray) -> str:
    """ "normalised" for outputs within -1..1, 5 % over allowed (PX4's actuator_motors, a mixer's output), else "us"."""
    ok = np.isfinite(raw)
    return "normalised" if ok.any() and float(np.nanmax(np.abs(raw))) <= 1.05 else "us"


def pose_jitter(g: Grid) -> np.ndarray:
    """Per grid sample: the RMS (m) over 2 s of the position less its 2 s running mean (a hover's
    wander of millimetres to centimetres; on the ground, the pose source's noise alone)."""
    r = g.rate
    hp = g.p - moving_average(g.p, int(JITTER_S * r))
    e2 = np.sum(np.nan_to_num(hp) ** 2, axis=1)
    out = np.sqrt(moving_average(e2, int(JITTER_S * r)))
    out[~np.isfinite(g.p).all(axis=1)] = np.nan
    return out


def learn_levels(g: Grid) -> tuple[LogLevels, np.ndarray, np.ndarray]:
    """The log's levels and the output cue on the grid: (levels, flying, known)."""
    lv = LogLevels()
    n, r = len(g.t), g.rate
    disarmed = np.isfinite(g.armed) & (g.armed < 0.5)
    if g.motor_raw is not None and np.isfinite(g.motor_raw).any():
        unit = motor_unit(g.motor_raw)
        zero = g.motor_range[0] if g.motor_range is not None and unit == "us" else None
        lv.motors = learn_output(g.motor_raw, r, disarmed, "motors", g.topics.get("motors", "?"), unit, zero)
    thrust_is_motors = "mean motor output" in g.thrust_source
    if np.isfinite(g.thrust).any() and not thrust_is_motors:
        lv.thrust = learn_output(g.thrust, r, disarmed, "thrust", g.thrust_source, "%")
    on, known = np.zeros(n, bool), np.zeros(n, bool)
    if lv.motors is not None and lv.motors.separated:
        lv.cue = "motors"
        known = np.isfinite(g.motor_raw)
        on = lv.motors.flying(g.motor_raw)
    elif lv.thrust is not None and lv.thrust.separated:
        lv.cue = "thrust"
        known = np.isfinite(g.thrust)
        on = lv.thrust.flying(g.thrust)
    elif lv.thrust is not None:
        lv.cue = "thrust scale (assumed)"
        known = np.isfinite(g.thrust)
        thr = max(CUE_MIN, 0.5 * float(np.percentile(g.thrust[known], 90)))
        on = known & (np.nan_to_num(g.thrust) > thr)
        lv.notes.append(f"thrust holds one level: judged on its 0-100 % scale, flying above {thr:.0f} % (assumed)")
    for out in (lv.motors, lv.thrust):
        if out is not None:
            lv.notes.insert(0, out.note)
    if lv.cue == "none":
        lv.notes.append("no output tells flying from idle: position (and arming) decide")
    jit = pose_jitter(g) if n > 2 else np.full(n, np.nan)  # (the detector computes it again: cheap)
    if np.isfinite(jit).sum() >= r:
        lv.pose_floor_m = max(float(np.nanpercentile(jit, 5)), FLOOR_MIN)
    return lv, on, known


def finish_levels(lv: LogLevels, g: Grid, air: np.ndarray, hold: np.ndarray, jit: np.ndarray, imu: Series | None) -> None:
    """Fill what needs the phases: the pose jitter in the air, the cue output where the vehicle
    holds height (``hold``: hover samples), the vibration at rest and in flight."""
    if air.any() and np.isfinite(jit[air]).any():
        lv.pose_air_m = float(np.nanmedian(jit[air]))
    src = g.motor_raw if lv.cue == "motors" else g.thrust if lv.cue.startswith("thrust") else None
    if src is not None and (hold & np.isfinite(src)).sum() >= g.rate:
        lv.hover_output = float(np.median(src[hold & np.isfinite(src)]))
    if imu is None or len(imu) < 20 or "accel" not in imu:
        return
    t = np.asarray(imu.t, float)
    acc = np.asarray(imu["accel"], float)
    dt = np.diff(t)
    dt = dt[dt > 0]
    if not len(dt):
        return
    fs = 1.0 / float(np.median(dt))
    hp = acc - moving_average(acc, int(0.25 * fs))
    rms = np.sqrt(moving_average(np.sum(np.nan_to_num(hp) ** 2, axis=1), int(fs)))
    lv.vibration_rest = float(np.percentile(rms, 5))
    air_at = np.interp(t, g.t, air.astype(float), left=np.nan, right=np.nan) > 0.5
    if air_at.sum() > fs:
        lv.vibration_flight = float(np.median(rms[air_at]))
