"""Flight phases and events found in a log (on its uniform grid, see :class:`.normalize.Grid`).

**Phases partition the log**: ordered, contiguous (each ends where the next starts), each index
once per kind: ground, takeoff, hover, move, land.

Ground or airborne is decided, in order, by
1. the log's own land detector (PX4 ``vehicle_land_detected.landed``, mavros
   ``/mavros/extended_state`` landed_state), never airborne while disarmed; a state is held for
   5 s (or 5 of its periods) after its last message, the fallback decides beyond;
2. its arming state (PX4 ``vehicle_status``, mavros ``/mavros/state``) with the position: a
   disarmed vehicle is on the ground, an armed one is airborne where the fallback says so;
3. the fallback detector: *rest* = still (|v_z| < 0.05, |v_xy| < 0.10 m/s over 1 s) and not
   flying by the output levels learned from the log itself (:mod:`.levels`: the motors against
   their own idle and hover, else the thrust's, else a one-level thrust on its 0-100 % scale),
   or disarmed; rest stretches of 1 s or more are ground, each at its own level (an estimate
   drifting on the ground moves it), and so is any disarmed stretch. Without an output to tell,
   a rest stretch whose pose jitter is over 3 x the log's floor is a hover (when the log has
   both kinds), and only rest within 0.15 m of the lowest, or within 2 s of the log's start or
   end, is ground (a hover is still too: a log with neither state nor output that starts still
   is taken to start on the ground). Airborne = 0.10 m above the level of the ground around it (left below
   0.05 m), for 1 s or more; lift-off and touchdown walk out to within 2 cm of that level and
   still (or below it). A log that starts or ends airborne has no take-off or landing in it; a
   log with no rest at all is airborne throughout.
The source that decided is named on every phase (``Phase.source``); where the log's state and
the fallback disagree (a take-off or landing more than 1 s apart, or found by one only),
:func:`detect_phases` lists both: the state wins, the fallback is shown, never emitted.

Velocities here are the smoothed position's derivative (an estimator's velocity can be biased).
Inside a flight: *hover* = still for 1 s or more (|v_z| < 0.08, |v_xy| < 0.15 m/s, 0.5 s
smoothing) once the vehicle has climbed 0.1 m above its lift-off level and until it is back within
0.1 m of its touchdown level (stillness below that is the ground a late state calls airborne),
consecutive hovers less than 5 cm apart merge; *takeoff* = lift-off until the climb
stops (0.1 m up, |v_z| < 0.08 m/s) or the first hover; *land* = from where the final descent
starts (or the last hover) to touchdown; *move* = the rest of the flight between.

Events carry the evidence their kind leaves and a confidence (0..1); those below
:data:`MIN_CONFIDENCE` are kept as candidates, not reported:
- *grasp* / *release*: a thrust step (median over 1.5-4 s after minus median over 0.5-2.5 s
  before) of at least 3 % and 6 robust sigmas, inside one hover (both windows), with no
  set-point change across it, the new hover thrust still held afterwards, and the sag (grasp)
  or jump (release) of the vertical acceleration at its onset;
- *push*: a spike of the external acceleration -- the measured world acceleration minus what the
  commanded thrust along the measured attitude explains (the acceleration alone without a thrust
  command, at lower confidence) -- above 1 m/s^2 and 6 robust sigmas, 0.05-3 s long, in a hover
  or move, not within 1.5 s of a set-point change or a grasp/release; spikes within 1.5 s after
  a push are its rebound;
- *takeoff* / *touchdown*: on every transition out of / into ``ground`` -- from the same
  decision as the phases, so a touchdown is never inside a flight phase (where the fallback
  detector lands elsewhere, that is a disagreement, listed, not an event); the touchdown carries
  the IMU's peak |specific force - g| over the flight's last 2 s and 0.5 s after (and when it
  was); above :data:`HARD_LANDING` it is flagged hard. A touchdown is a landing, never a push:
  no push within 1.5 s before or 1 s after one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .frames import GRAVITY, rotate_body_to_world
from .levels import QUIET, LogLevels, finish_levels, learn_levels, pose_jitter
from .model import LogEvent, Phase, Series
from .normalize import Grid
from .smoothing import mad_sigma, moving_average, rolling_median, runs

AIR_ENTER, AIR_LEAVE, AIR_MIN = 0.10, 0.05, 1.0  # m, m, s
GROUND_BAND, GROUND_VZ = 0.02, 0.05  # m, m/s
REST_VZ, REST_VXY, REST_MIN, REST_TOL, REST_ENDS = 0.05, 0.10, 1.0, 0.15, 2.0  # m/s, m/s, s, m, s
STATE_MIN = 0.3  # s: shorter flickers of the log's own state are ignored
HOVER_VZ, HOVER_VXY, HOVER_MIN, HOVER_MERGE = 0.08, 0.15, 1.0, 0.05  # m/s, m/s, s, m
CLIMB = 0.10  # m: a take-off has climbed this much before it can end
GROUND_LOOK = 30.0  # s: the ground's level before or after a flight is the median of this much of it
DISAGREE_S = 1.0  # s: state and fallback boundaries further apart than this are shown both
STEP_MIN, STEP_SIGMAS = 3.0, 6.0  # %, robust sigmas
PUSH_MIN, PUSH_SIGMAS, PUSH_MAX_S, PUSH_REBOUND = 1.0, 6.0, 3.0, 1.5  # m/s^2, sigmas, s, s
SP_QUIET = 1.5  # s: no push or grasp this close after a set-point change
HARD_LANDING = 30.0  # m/s^2 (about 3 g) of |specific force - g| at touchdown
MIN_CONFIDENCE = 0.5  # events below this are candidates only


@dataclass
class Detection:
    """Phases (a partition), the source that decided ground/airborne, each detector's take-offs
    and landings (s; None = the log starts or ends airborne), and where they disagree."""

    phases: list[Phase]
    source: str
    flights: dict[str, list[tuple[float | None, float | None]]] = field(default_factory=dict)
    disagreements: list[dict[str, Any]] = field(default_factory=list)
    levels: LogLevels | None = None


# ---- ground or airborne ---------------------------------------------------------------------
def _hysteresis(h: np.ndarray, enter: float, leave: float) -> np.ndarray:
    """True from where ``h`` rises above ``enter`` until it falls to ``leave`` or below."""
    n = len(h)
    decided = (h > enter) | (h <= leave)  # elsewhere the previous state holds
    last = np.maximum.accumulate(np.where(decided, np.arange(n), -1))
    return np.where(last >= 0, h[np.maximum(last, 0)] > enter, False)


def _drop_short(mask: np.ndarray, value: bool, n_min: int, keep_ends: bool = False) -> np.ndarray:
    """Runs of ``value`` shorter than ``n_min`` samples flipped to the other value (with
    ``keep_ends``, not a run at the log's start or end: the log was cut there, no flicker)."""
    out = mask.copy()
    for a, b in runs(mask == value):
        if keep_ends and (a == 0 or b == len(mask)):
            continue
        if b - a < n_min:
            out[a:b] = not value
    return out


def fallback_airborne(
    g: Grid, z: np.ndarray, vz: np.ndarray, vxy: np.ndarray, cue: tuple[np.ndarray, np.ndarray, str] | None = None,
    jitter: tuple[np.ndarray, float | None] | None = None,
) -> tuple[np.ndarray, str]:  # fmt: skip
    """The fallback detector's airborne mask (see the module docstring) and what it used.
    ``cue``: (flying, known, name) from the log's learned output levels (:mod:`.levels`);
    ``jitter``: the pose jitter (m) on the grid and its floor."""
    n, r = len(g.t), g.rate
    cue_on, cue_known, cue_name = cue if cue is not None else (np.zeros(n, bool), np.zeros(n, bool), "")
    disarmed = np.isfinite(g.armed) & (g.armed < 0.5)
    still = (np.abs(moving_average(vz, r)) < REST_VZ) & (moving_average(vxy, r) < REST_VXY)
    rest = (still & ~cue_on) | disarmed
    rest_runs = [(a, b) for a, b in runs(rest) if (b - a) >= REST_MIN * r or disarmed[a:b].all()]
    used = ["position"] + ([cue_name] if cue_known.any() else []) + (["arming"] if np.isfinite(g.armed).any() else [])
    if rest_runs and not cue_known.any() and jitter is not None and jitter[1] is not None:
        # no output to tell: a still stretch shaking over QUIET x the pose's floor is a hover
        jit, floor = jitter
        quiet = [bool(np.nanmedian(jit[a:b]) <= QUIET * floor) if np.isfinite(jit[a:b]).any() else True for a, b in rest_runs]
        if any(quiet) and not all(quiet):
            rest_runs = [ab for ab, q in zip(rest_runs, quiet, strict=True) if q or disarmed[ab[0] : ab[1]].all()]
            used.append(f"pose jitter (floor {floor * 1000:.1f} mm)")
    if rest_runs and not cue_known.any() and not disarmed.any():
        levels = [float(np.median(z[a:b])) for a, b in rest_runs]
        low = min(levels)
        ends = [a <= REST_ENDS * r or b >= n - REST_ENDS * r for a, b in rest_runs]  # a log starts and ends on the ground
        rest_runs = [ab for ab, lv, end in zip(rest_runs, levels, ends, strict=True) if end or lv - low <= REST_TOL]
    if not rest_runs:
        return np.ones(n, bool), " + ".join(used) + " (no rest on the ground in the log)"
    ground = np.zeros(n, bool)
    centres, levels = [], []
    for a, b in rest_runs:
        ground[a:b] = True
        centres += [a, b - 1]
        levels += [float(np.median(z[a:b]))] * 2
    level = np.interp(np.arange(n), centres, levels)  # each stretch's own level, linear between
    h = z - level
    air = _hysteresis(h, AIR_ENTER, AIR_LEAVE) & ~ground
    air = _drop_short(air, True, int(AIR_MIN * r))
    # walk out to lift-off and touchdown: within 2 cm of the level and still, not into a rest
    for a, b in runs(air):
        i = a
        # (not through an estimate drifting below the level: it is on the ground there)
        while i > 0 and not ground[i - 1] and (h[i - 1] > GROUND_BAND or (vz[i - 1] > GROUND_VZ and h[i - 1] > -GROUND_BAND)):
            i -= 1
        j = b
        while j < n and not ground[j] and (h[j] > GROUND_BAND or (abs(vz[j]) > GROUND_VZ and h[j] > -GROUND_BAND)):
            j += 1
        air[i:j] = True
    return air, " + ".join(used)


def _state_airborne(g: Grid, fallback: np.ndarray) -> tuple[np.ndarray | None, str]:
    """The log's own ground/airborne state on the grid, or None, and its name. Where the state
    is unknown (after its topic went quiet for longer than it is held) the fallback decides."""
    r = g.rate
    armed_known = np.isfinite(g.armed)
    if np.isfinite(g.landed).any():
        landed = g.landed.copy()
        first = int(np.flatnonzero(np.isfinite(landed))[0])
        landed[:first] = landed[first]  # a log starts in the first state it reports
        air = np.where(np.isfinite(landed), landed < 0.5, fallback)
        air &= ~(armed_known & (g.armed < 0.5))
        name = f"land detector ({g.topics.get('landed', '?')})"
        if armed_known.any():
            name += f" and arming ({g.topics.get('state', '?')})"
        n_min = int(STATE_MIN * r)
        return _drop_short(_drop_short(air, True, n_min, True), False, n_min, True), name
    return None, ""


def _flights(air: np.ndarray, t: np.ndarray) -> list[tuple[float | None, float | None]]:
    n = len(air)
    return [(None if a == 0 else float(t[a]), None if b == n else float(t[b - 1])) for a, b in runs(air)]


def _disagreements(state: list, fallback: list, what: tuple[str, str] = ("take-off", "landing")) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    for k, name in enumerate(what):
        s_times = [f[k] for f in state if f[k] is not None]
        f_times = [f[k] for f in fallback if f[k] is not None]
        used: set[int] = set()
        for ts in s_times:
            j = min(range(len(f_times)), key=lambda i: abs(f_times[i] - ts), default=None)
            if j is not None and j not in used and abs(f_times[j] - ts) <= 10.0:
                used.add(j)
                if abs(f_times[j] - ts) > DISAGREE_S:
                    out.append({"what": name, "state_s": ts, "fallback_s": f_times[j]})
            else:
                out.append({"what": name, "state_s": ts, "fallback_s": None})
        out += [{"what": name, "state_s": None, "fallback_s": f_times[j]} for j in range(len(f_times)) if j not in used]
    return sorted(out, key=lambda d: d["state_s"] if d["state_s"] is not None else d["fallback_s"])


# ---- the partition ----------------------------------------------------------------------------
def detect_phases(g: Grid, imu: Series | None = None) -> Detection:
    """The phases of a grid (a partition of its time span; see the module docstring), with the
    levels learned from the log (``imu``: the log's IMU series, for its vibration levels)."""
    n, r = len(g.t), g.rate
    if n == 0:
        return Detection([], "")
    levels, cue_on, cue_known = learn_levels(g)
    z = moving_average(g.p[:, 2], int(0.2 * r))
    # velocities from the position, not the log's own: an estimator's velocity can carry a bias
    # (0.1 m/s of "descent" in a steady hover) that its position does not
    p_s = moving_average(g.p, int(0.5 * r))
    v = np.gradient(p_s, g.t, axis=0) if n > 2 else np.zeros_like(p_s)
    vz = v[:, 2]
    vxy = np.hypot(v[:, 0], v[:, 1])
    jit = pose_jitter(g) if n > 2 else np.full(n, np.nan)
    cue = (cue_on, cue_known, f"{levels.cue} levels" if levels.cue != "none" else "")
    fb_air, fb_used = (
        fallback_airborne(g, z, vz, vxy, cue, (jit, levels.pose_floor_m)) if n >= 3 else (np.zeros(n, bool), "position")
    )
    state_air, state_name = _state_airborne(g, fb_air)
    flights = {"fallback": _flights(fb_air, g.t)}
    disagreements: list[dict[str, Any]] = []
    if state_air is not None:
        air, source = state_air, state_name
        flights["state"] = _flights(state_air, g.t)
        disagreements = _disagreements(flights["state"], flights["fallback"])
    elif np.isfinite(g.armed).any():
        air, source = fb_air, f"arming ({g.topics.get('state', '?')}) + fallback detector ({fb_used})"
    else:
        air, source = fb_air, f"fallback detector ({fb_used})"
    phases: list[Phase] = []
    counts: dict[str, int] = {}

    def add(kind: str, i0: int, i1: int, reached: float | None = None) -> None:
        if i1 <= i0:
            return
        seg = g.p[i0:i1]
        good = np.isfinite(seg).all(axis=1)
        target = tuple(float(x) for x in np.median(seg[good], axis=0)) if good.any() else (0.0, 0.0, 0.0)
        if phases and phases[-1].kind == kind and kind in ("ground", "move"):
            last = phases[-1]  # two ground (or move) stretches side by side are one
            last.end = float(g.t[min(i1, n - 1)])
            return
        k = counts.get(kind, 0)
        counts[kind] = k + 1
        end = float(g.t[i1]) if i1 < n else float(g.t[-1])
        phases.append(Phase(kind, k, float(g.t[i0]), end, target, reached, source))

    still = (np.abs(vz) < HOVER_VZ) & (vxy < HOVER_VXY)
    prev = 0
    air_runs = runs(air)
    for k, (a, b) in enumerate(air_runs):
        add("ground", prev, a)
        nxt = air_runs[k + 1][0] if k + 1 < len(air_runs) else n
        levels_at = (
            _ground_level(z, prev, a, int(GROUND_LOOK * r), before=True),
            _ground_level(z, b, nxt, int(GROUND_LOOK * r), before=False),
        )
        _flight(g, z, vz, still, a, b, a == 0, b == n, add, levels_at)
        prev = b
    add("ground", prev, n)
    hold = np.zeros(n, bool)
    for i0, i1, ph in phase_indices(g, phases):
        hold[i0:i1] |= ph.kind == "hover"
    finish_levels(levels, g, air, hold, jit, imu)
    return Detection(phases, source, flights, disagreements, levels)


def _ground_level(z: np.ndarray, i0: int, i1: int, look: int, before: bool) -> float | None:
    """The median height of the ground stretch [i0, i1) (its last / first ``look`` samples), or None."""
    if i1 <= i0:
        return None
    seg = z[max(i0, i1 - look) : i1] if before else z[i0 : min(i1, i0 + look)]
    seg = seg[np.isfinite(seg)]
    return float(np.median(seg)) if seg.size else None


def _flight(
    g: Grid, z: np.ndarray, vz: np.ndarray, still: np.ndarray, a: int, b: int, start_air: bool, end_air: bool, add: Any,
    levels: tuple[float | None, float | None] = (None, None),
) -> None:  # fmt: skip
    """Take-off, hovers, moves and landing of one flight [a, b) (see the module docstring).
    ``levels``: the height of the ground before and after it (m; None: none in the log)."""
    r = g.rate
    hovers: list[list[int]] = []
    for s, e in runs(still[a:b]):
        if (e - s) < HOVER_MIN * r:
            continue
        s, e = s + a, e + a
        if hovers:
            ps, pe = hovers[-1]
            here = np.nanmedian(g.p[s:e], axis=0)
            if np.all(np.abs(here - np.nanmedian(g.p[ps:pe], axis=0)) < HOVER_MERGE):
                hovers[-1][1] = e
                continue
        hovers.append([s, e])
    # a still stretch before the vehicle has climbed CLIMB above its lift-off level, or after it
    # came down within CLIMB of its touchdown level, holds no height: the ground a late or early
    # state calls airborne, part of the take-off or the landing, not a hover
    # (the ground's level: the lower of where the flight starts and the ground before it -- a
    # state late to say airborne starts the flight in the air)
    lift = min(z[a], levels[0]) if levels[0] is not None else z[a]
    down = min(z[b - 1], levels[1]) if levels[1] is not None else z[b - 1]
    if not start_air:
        up = np.flatnonzero(z[a:b] - lift > CLIMB)
        first_up = a + int(up[0]) if up.size else b
        hovers = [[max(s, first_up), e] for s, e in hovers if e - max(s, first_up) >= HOVER_MIN * r]
    if not end_air:
        high_at = np.flatnonzero(z[a:b] - down > CLIMB)
        last_up = a + int(high_at[-1]) + 1 if high_at.size else a
        hovers = [[s, min(e, last_up)] for s, e in hovers if min(e, last_up) - s >= HOVER_MIN * r]
    climbed = np.flatnonzero((z[a:b] - lift > CLIMB) & (vz[a:b] < HOVER_VZ))
    to_end = a if start_air else max(a + int(climbed[0]), a + 1) if climbed.size else b
    if hovers and not start_air:
        # a climb straight (up only, less than 0.3 m sideways) into the first hover is all take-off
        to_end = hovers[0][0] if _monotone(g, z, a, hovers[0][0], +1) else min(to_end, hovers[0][0])
    if not start_air:
        to_end = max(to_end, a + 1)  # a take-off there is, if only a sample (a state late to say airborne)
    high = np.flatnonzero((z[a:b] - down > CLIMB) & (vz[a:b] > -HOVER_VZ))
    ld_start = b if end_air else min(a + int(high[-1]) + 1, b - 1) if high.size else a
    if hovers and not end_air:
        last = hovers[-1][1]
        ld_start = last if _monotone(g, z, last, b, -1) else max(ld_start, last)
    if ld_start <= to_end:  # no middle: up then down
        if start_air or end_air:
            add("land" if start_air and not end_air else "takeoff" if end_air and not start_air else "move", a, b)
            return
        peak = a + int(np.argmax(z[a:b]))
        peak = min(max(peak, a + 1), b - 1)
        add("takeoff", a, peak)
        add("land", peak, b)
        return
    add("takeoff", a, to_end)
    i = to_end
    for s, e in hovers:
        s, e = max(s, to_end), min(e, ld_start)
        if e <= s:
            continue
        add("move", i, s)
        add("hover", s, e, reached=float(g.t[s]))
        i = e
    add("move", i, ld_start)
    add("land", ld_start, b)


def _monotone(g: Grid, z: np.ndarray, i0: int, i1: int, sign: int) -> bool:
    """Between i0 and i1 z only goes one way (``sign``; back by less than 0.1 m) and x, y stay
    within 0.3 m: a plain climb or descent, no manoeuvre."""
    if i1 - i0 < 2:
        return True
    zz = sign * z[i0:i1]
    back = float(np.max(np.maximum.accumulate(zz) - zz))
    xy = g.p[i0:i1, :2]
    ok = np.isfinite(xy).all(axis=1)
    spread = float(np.max(np.abs(xy[ok] - xy[ok][0]))) if ok.any() else 0.0
    return back < CLIMB and spread < 0.3


# ---- events -----------------------------------------------------------------------------------
def _phase_mask(g: Grid, phases: list[Phase], kinds: tuple[str, ...]) -> np.ndarray:
    mask = np.zeros(len(g.t), bool)
    for i0, i1, ph in phase_indices(g, phases):
        if ph.kind in kinds:
            mask[i0:i1] = True
    return mask


def phase_indices(g: Grid, phases: list[Phase]) -> list[tuple[int, int, Phase]]:
    """Each phase's grid samples [i0, i1): start <= t < end, the last phase to the end."""
    out = []
    for k, ph in enumerate(phases):
        i0 = int(np.searchsorted(g.t, ph.start - 1e-9))
        i1 = len(g.t) if k == len(phases) - 1 else int(np.searchsorted(g.t, ph.end - 1e-9))
        out.append((i0, i1, ph))
    return out


def _setpoint_changes(g: Grid) -> np.ndarray:
    """Times (s) where the logged set point changes (position by 1 cm, velocity by 5 cm/s, or a mode)."""
    if "setpoint" not in g.have:
        return np.zeros(0)
    p = np.nan_to_num(g.p_sp, nan=1e6)
    dv = np.abs(np.diff(np.nan_to_num(g.v_sp), axis=0)).max(axis=1) > 0.05
    dp = np.abs(np.diff(p, axis=0)).max(axis=1) > 0.01
    dm = (np.diff(g.pos_mode.astype(np.int8), axis=0) != 0).any(axis=1)
    return g.t[1:][dp | dv | dm]


def _near(t: float, times: np.ndarray, before: float, after: float) -> bool:
    return bool(times.size) and bool(np.any((times >= t - before) & (times <= t + after)))


def _external_accel(g: Grid, phases: list[Phase]) -> tuple[np.ndarray | None, bool]:
    """World acceleration (m/s^2, 10 Hz-ish low-pass, 2 s baseline removed) the commanded thrust
    does not explain, and whether the thrust was used (False: the measured acceleration alone)."""
    if "a" not in g.have or not np.isfinite(g.a).any():
        return None, False
    r = g.rate
    a = moving_average(np.nan_to_num(g.a), int(0.06 * r))
    used = False
    hover = _phase_mask(g, phases, ("hover",)) & np.isfinite(g.thrust)
    if "thrust" in g.have and "quat" in g.have and hover.sum() > r:
        th_hover = float(np.median(g.thrust[hover]))
        if th_hover > 1.0:
            f = np.zeros((len(g.t), 3))
            f[:, 2] = GRAVITY * np.nan_to_num(g.thrust) / th_hover
            a_cmd = rotate_body_to_world(g.quat, f) - (0.0, 0.0, GRAVITY)
            a_cmd = moving_average(np.nan_to_num(a_cmd), int(0.06 * r))
            a = a - a_cmd
            used = True
    return a - rolling_median(a, int(2 * r), step=max(int(r // 20), 1)), used


def detect_events(g: Grid, phases: list[Phase], imu: Series | None = None, landings: list[float] | None = None) -> list[LogEvent]:
    """Take-offs and touchdowns (at the phases' transitions), grasps/releases and pushes, each with
    its confidence (see the module docstring). ``imu``: the log's IMU series, for the touchdown
    peak at its own rate. ``landings``: where the fallback detector lands (s): not events (the
    phases decide), but no push is found around them either (an impact the log's state had not
    yet called a landing when the log ended is no push)."""
    events = _transitions(g, phases, imu)
    r = g.rate
    n = len(g.t)
    if n < int(8 * r):
        return events
    hover = _phase_mask(g, phases, ("hover",))
    fly = _phase_mask(g, phases, ("hover", "move"))
    hover_id = np.full(n, -1)
    for k, (i0, i1, ph) in enumerate(phase_indices(g, phases)):
        if ph.kind == "hover":
            hover_id[i0:i1] = k
    sp_changes = _setpoint_changes(g)
    ext, ext_from_thrust = _external_accel(g, phases)
    az = az_sigma = None
    if "a" in g.have and np.isfinite(g.a).any():
        a_lp = moving_average(np.nan_to_num(g.a), int(0.06 * r))
        az = a_lp[:, 2] - rolling_median(a_lp[:, 2], int(2 * r), step=max(int(r // 20), 1))
        az_sigma = mad_sigma(az[fly]) if fly.any() else 0.0
    w = lambda s: int(round(s * r))  # noqa: E731 - seconds -> samples
    if "thrust" in g.have and hover.any():
        th = moving_average(g.thrust, w(0.1))
        th[~np.isfinite(g.thrust)] = np.nan
        step = max(w(0.05), 1)
        before = rolling_median(th, w(2.0), step)  # centred; shifted below
        after = rolling_median(th, w(2.5), step)
        idx = np.arange(n)
        b_at = before[np.clip(idx - w(1.5), 0, n - 1)]  # median over [t-2.5, t-0.5]
        a_at = after[np.clip(idx + w(2.75), 0, n - 1)]  # median over [t+1.5, t+4.0]
        d = a_at - b_at
        lo, hi = idx - w(2.5), idx + w(4.0)
        ok = hover & (lo >= 0) & (hi < n)
        ok[ok] &= (hover_id[lo[ok]] == hover_id[ok]) & (hover_id[hi[ok]] == hover_id[ok])  # both windows in this hover
        resid = th - rolling_median(th, w(1.0), step)
        sigma = mad_sigma(resid[hover])
        thr = max(STEP_MIN, STEP_SIGMAS * sigma)
        cand = ok & np.isfinite(d) & (np.abs(d) > thr)
        for s, e in runs(cand):
            k = s + int(np.argmax(np.abs(d[s:e])))
            events.append(_load_step(g, th, az, az_sigma, b_at, a_at, k, thr, hover_id, sp_changes, w))
    if ext is not None:
        mag = np.linalg.norm(ext, axis=1)
        sigma = mad_sigma(mag[fly]) if fly.any() else 0.0
        thr = max(PUSH_MIN, PUSH_SIGMAS * sigma)
        quiet = np.ones(n, bool)
        for ev in events:
            if ev.kind in ("grasp", "release") and ev.confidence >= MIN_CONFIDENCE:
                quiet &= ~((g.t >= ev.t - 0.5) & (g.t <= ev.t + 1.5))
        for t_td in [ev.t for ev in events if ev.kind == "touchdown"] + list(landings or []):
            quiet &= ~((g.t >= t_td - 1.5) & (g.t <= t_td + 1.0))  # a touchdown's impact is a landing
        last_push = -np.inf
        for s, e in runs((mag > thr) & fly & quiet):
            if g.t[s] < last_push + PUSH_REBOUND:
                continue  # the position loop's rebound after the push, not a new one
            k = s + int(np.argmax(mag[s:e]))
            half = mag > 0.5 * mag[k]
            s2, e2 = k, k
            while s2 > 0 and half[s2 - 1]:
                s2 -= 1
            while e2 < n - 1 and half[e2 + 1]:
                e2 += 1
            dur = (e2 - s2 + 1) / r
            if dur > PUSH_MAX_S or dur < 0.05:
                continue
            last_push = float(g.t[s2])
            accel = ext[s2 : e2 + 1].mean(axis=0)
            base = 0.5 + 0.5 * min(max(float(mag[k]) / thr - 1.0, 0.0), 1.0)
            explained = 1.0 if ext_from_thrust else 0.7  # without a thrust command a manoeuvre cannot be ruled out
            place = 1.0 if hover[k] else 0.8
            sp = 0.0 if _near(float(g.t[s2]), sp_changes, 0.2, SP_QUIET) else 1.0
            conf = base * explained * place * sp
            events.append(
                LogEvent(
                    "push",
                    float(g.t[s2]),
                    {
                        "accel": [float(x) for x in accel],
                        "peak_accel": float(mag[k]),
                        "duration": float(dur),
                        "threshold": float(thr),
                        "thrust_explained": ext_from_thrust,
                        "in": "hover" if hover[k] else "move",
                        "setpoint_change_near": not sp,
                    },
                    confidence=round(conf, 3),
                )
            )
    return sorted(events, key=lambda e: e.t)


def _load_step(
    g: Grid, th: np.ndarray, az: Any, az_sigma: Any, b_at: np.ndarray, a_at: np.ndarray, k: int, thr: float,
    hover_id: np.ndarray, sp_changes: np.ndarray, w: Any,
) -> LogEvent:  # fmt: skip
    """One grasp or release candidate at grid index ``k`` (the largest step), with its evidence."""
    n = len(g.t)
    step = float(a_at[k] - b_at[k])
    sign = 1.0 if step > 0 else -1.0
    # d is over half the step for a step in [k - 1.5 s, k + 2.75 s]: find where the thrust
    # crosses its midpoint there, then walk back to where it left its local level
    lo = max(0, k - w(1.5))
    mid = 0.5 * (b_at[k] + a_at[k])
    cross = np.flatnonzero(sign * (th[lo : k + w(2.75)] - mid) > 0)
    onset = lo + int(cross[0]) if cross.size else k
    base = float(np.nanmedian(th[max(0, onset - w(1.0)) : max(1, onset - w(0.2))]))
    while onset > max(0, lo - w(1.0)) and sign * (th[onset - 1] - base) > 0.2 * abs(step):
        onset -= 1
    sag = None
    if az is not None:  # the mass change shows first as a vertical-acceleration transient
        win = slice(max(lo, onset - w(0.3)), min(n, onset + w(0.3)))
        seg = az[win]
        if seg.size and np.abs(seg).max() > max(0.3, 4.0 * az_sigma):
            i_pk = win.start + int(np.argmax(np.abs(seg)))
            sag = float(az[i_pk])
            onset = min(onset, _onset(az, i_pk, win.start))
    # evidence: the step's size, the new thrust still held, no set-point change, the sag
    base_c = 0.5 + 0.5 * min(max(abs(step) / thr - 1.0, 0.0), 1.0)
    later = slice(min(n - 1, k + w(4.0)), min(n, k + w(6.0)))
    same = hover_id[later] == hover_id[k]
    held_val = float(np.nanmedian(th[later][same])) if same.sum() > w(0.5) else None
    held = held_val is None or abs(held_val - a_at[k]) < 0.3 * abs(step)
    sp_known = "setpoint" in g.have
    sp_changed = _near(float(g.t[onset]), sp_changes, SP_QUIET, 4.0)
    if sag is None:
        sag_c = 0.7 if az is None else 0.5
    else:
        sag_c = 1.0 if (sag < 0) == (step > 0) else 0.2  # a grasp sags (a_z < 0), a release jumps
    conf = base_c * (1.0 if held else 0.3) * (0.0 if sp_changed else 1.0 if sp_known else 0.7) * sag_c
    return LogEvent(
        "grasp" if step > 0 else "release",
        float(g.t[onset]),
        {
            "thrust_before": float(b_at[k]),
            "thrust_after": float(a_at[k]),
            "mass_ratio": float(a_at[k] / b_at[k]) if b_at[k] > 0 else None,
            "threshold": float(thr),
            "held": bool(held),
            "accel_z_transient": sag,
            "setpoint_change_near": bool(sp_changed),
        },
        confidence=round(conf, 3),
    )


def _onset(x: np.ndarray, i_peak: int, i_min: int, frac: float = 0.2) -> int:
    """Walk back from the extreme of a deviation ``x`` (baseline 0) to where it was ``frac`` of it."""
    level = frac * abs(x[i_peak])
    i = i_peak
    while i > i_min and abs(x[i - 1]) > level:
        i -= 1
    return i


def _transitions(g: Grid, phases: list[Phase], imu: Series | None) -> list[LogEvent]:
    """A take-off event on every transition out of ``ground`` and a touchdown on every transition
    into it (the same decision as the phases, never a second one), the touchdown with the IMU's
    peak |specific force - g| over the last 2 s of the flight and 0.5 s after (``impact_s``: when)."""
    out = []
    for prev, ph in zip(phases, phases[1:], strict=False):
        if prev.kind == "ground" and ph.kind != "ground":
            out.append(LogEvent("takeoff", ph.start, {"by": ph.source, "into": ph.kind}))
        elif ph.kind == "ground" and prev.kind != "ground":
            peak, t_peak = _impact(imu, max(prev.start, ph.start - 2.0), ph.start + 0.5)
            params = {
                "peak_accel": peak,
                "impact_s": t_peak,
                "hard": bool(peak is not None and peak > HARD_LANDING),
                "land_index": prev.index if prev.kind == "land" else None,
                "from": prev.kind,
                "by": ph.source,
            }
            out.append(LogEvent("touchdown", ph.start, params))
    return out


def _impact(imu: Series | None, t0: float, t1: float) -> tuple[float | None, float | None]:
    """The IMU's peak |specific force - g| (m/s^2) in [t0, t1] and when (s); None without an IMU."""
    if imu is None or not len(imu) or "accel" not in imu:
        return None, None
    sel = (imu.t >= t0) & (imu.t <= t1)
    if not sel.any():
        return None, None
    dev = np.abs(np.linalg.norm(np.asarray(imu["accel"], dtype=float)[sel], axis=1) - GRAVITY)
    if not np.isfinite(dev).any():
        return None, None
    j = int(np.nanargmax(dev))
    return float(dev[j]), float(imu.t[sel][j])
