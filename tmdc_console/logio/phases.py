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

Events (take-off and touchdown at these phases' transitions, grasps, pushes) are found
by :mod:`.events`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .levels import QUIET, LogLevels, finish_levels, learn_levels, pose_jitter
from .model import Phase, Series
from .normalize import Grid
from .smoothing import moving_average, runs

AIR_ENTER, AIR_LEAVE, AIR_MIN = 0.10, 0.05, 1.0  # m, m, s
GROUND_BAND, GROUND_VZ = 0.02, 0.05  # m, m/s
REST_VZ, REST_VXY, REST_MIN, REST_TOL, REST_ENDS = 0.05, 0.10, 1.0, 0.15, 2.0  # m/s, m/s, s, m, s
STATE_MIN = 0.3  # s: shorter flickers of the log's own state are ignored
HOVER_VZ, HOVER_VXY, HOVER_MIN, HOVER_MERGE = 0.08, 0.15, 1.0, 0.05  # m/s, m/s, s, m
CLIMB = 0.10  # m: a take-off has climbed this much before it can end
GROUND_LOOK = 30.0  # s: the ground's level before or after a flight is the median of this much of it
DISAGREE_S = 1.0  # s: state and fallback boundaries further apart than this are shown both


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
    cue_names = {
        "motors": "the motors' own levels",
        "thrust": "the thrust's own levels",
        "thrust scale (assumed)": "thrust on its 0-100 % scale (assumed)",
    }
    cue = (cue_on, cue_known, cue_names.get(levels.cue, ""))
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


def phase_indices(g: Grid, phases: list[Phase]) -> list[tuple[int, int, Phase]]:
    """Each phase's grid samples [i0, i1): start <= t < end, the last phase to the end."""
    out = []
    for k, ph in enumerate(phases):
        i0 = int(np.searchsorted(g.t, ph.start - 1e-9))
        i1 = len(g.t) if k == len(phases) - 1 else int(np.searchsorted(g.t, ph.end - 1e-9))
        out.append((i0, i1, ph))
    return out
