"""Flight phases and events found in a log (on its uniform grid, see :class:`.normalize.Grid`).

Phases (z is height in the world frame, v from the log or differentiated):
- ground level = the 1st percentile of z; *airborne* once z is 0.10 m above it (left below 0.05 m),
  airborne stretches shorter than 1 s are ignored;
- lift-off / touchdown: walking out of an airborne stretch until z is within 2 cm of the ground
  level and still (|v_z| < 0.05 m/s);
- *hover*: still for at least 1 s (|v_z| < 0.08 m/s, horizontal speed < 0.15 m/s, both smoothed
  over 0.5 s); consecutive hovers less than 5 cm apart merge (a disturbance inside a hover does
  not split it); *takeoff* = lift-off to the first hover, *land* = the last hover to touchdown,
  *move* = between hovers at different places, *ground* before and after.

Events (airborne, outside take-off and landing):
- *grasp* / *release*: a persistent step of the thrust command up / down: median over 1.5-4 s
  after minus median over 0.5-2.5 s before, at least 3 % and 6 robust sigmas of its own
  noise; placed at the onset of the vertical-acceleration dip (or of the thrust change) it caused;
- *push*: a spike of the world acceleration (10 Hz low-pass, minus its 2 s median) above
  1.0 m/s^2 and 6 robust sigmas, lasting 0.05-3 s, not within 1.5 s after a grasp or release;
  spikes within 1.5 s after a push are its rebound (the position loop), not new pushes.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter, uniform_filter1d

from .model import LogEvent, Phase
from .normalize import Grid

AIR_ENTER, AIR_LEAVE, AIR_MIN = 0.10, 0.05, 1.0  # m, m, s
GROUND_BAND, GROUND_VZ = 0.02, 0.05  # m, m/s
HOVER_VZ, HOVER_VXY, HOVER_MIN, HOVER_MERGE = 0.08, 0.15, 1.0, 0.05  # m/s, m/s, s, m
STEP_MIN, STEP_SIGMAS = 3.0, 6.0  # %, robust sigmas
PUSH_MIN, PUSH_SIGMAS, PUSH_MAX_S, PUSH_REBOUND = 1.0, 6.0, 3.0, 1.5  # m/s^2, sigmas, s, s


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs, end exclusive, of the True runs of ``mask``."""
    if not len(mask):
        return []
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    good = np.isfinite(x)
    if not good.any():
        return x
    filled = np.interp(np.arange(len(x)), np.flatnonzero(good), x[good])
    return uniform_filter1d(filled, max(n, 1), axis=0, mode="nearest")


def _mad_sigma(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(1.4826 * np.median(np.abs(x - np.median(x)))) if x.size else 0.0


def detect_phases(g: Grid) -> list[Phase]:
    """The flown phases of a grid (see the module docstring)."""
    n, r = len(g.t), g.rate
    if n < 3:
        return []
    z = _smooth(g.p[:, 2], int(0.2 * r))
    v = np.where(np.isfinite(g.v), g.v, 0.0)
    vz = _smooth(v[:, 2], int(0.5 * r))
    vxy = np.hypot(_smooth(v[:, 0], int(0.5 * r)), _smooth(v[:, 1], int(0.5 * r)))
    ground = float(np.percentile(z, 1))
    h = z - ground
    airborne = np.zeros(n, bool)
    state = False
    for i in range(n):  # hysteresis
        state = h[i] > (AIR_LEAVE if state else AIR_ENTER)
        airborne[i] = state
    flights = [(a, b) for a, b in _runs(airborne) if (b - a) / r >= AIR_MIN]
    phases: list[Phase] = []
    counts: dict[str, int] = {}

    def add(kind: str, i0: int, i1: int, reached: float | None = None) -> None:
        if i0 >= n:
            return  # the log ends before this phase begins (a recording cut in flight has no landing)
        i1 = min(max(i1, i0 + 1), n)
        seg = g.p[i0:i1]
        target = tuple(float(x) for x in np.nanmedian(seg, axis=0)) if np.isfinite(seg).any() else (0.0, 0.0, 0.0)
        k = counts.get(kind, 0)
        counts[kind] = k + 1
        phases.append(Phase(kind, k, float(g.t[i0]), float(g.t[i1 - 1]), target, reached))

    prev_end = 0
    still = (np.abs(vz) < HOVER_VZ) & (vxy < HOVER_VXY)
    for a, b in flights:
        lift = a
        while lift > 0 and (h[lift - 1] > GROUND_BAND or vz[lift - 1] > GROUND_VZ):
            lift -= 1
        touch = b - 1
        while touch < n - 1 and (h[touch + 1] > GROUND_BAND or abs(vz[touch + 1]) > GROUND_VZ):
            touch += 1
        if lift > prev_end:
            add("ground", prev_end, lift)
        hovers = [(s + a, e + a) for s, e in _runs(still[a:b]) if (e - s) / r >= HOVER_MIN]
        merged: list[list[int]] = []
        for s, e in hovers:
            if merged:
                ps, pe = merged[-1]
                if np.all(np.abs(np.nanmedian(g.p[s:e], axis=0) - np.nanmedian(g.p[ps:pe], axis=0)) < HOVER_MERGE):
                    merged[-1][1] = e
                    continue
            merged.append([s, e])
        if not merged:
            peak = a + int(np.argmax(z[a:b]))
            add("takeoff", lift, peak)
            add("land", peak, touch + 1)
        else:
            add("takeoff", lift, merged[0][0])
            for j, (s, e) in enumerate(merged):
                if j:
                    add("move", merged[j - 1][1], s)
                add("hover", s, e, reached=float(g.t[s]))
            add("land", merged[-1][1], touch + 1)
        prev_end = touch + 1
    if prev_end < n - 1:
        add("ground", prev_end, n)
    return phases


def _in_flight_mask(g: Grid, phases: list[Phase]) -> np.ndarray:
    mask = np.zeros(len(g.t), bool)
    for ph in phases:
        if ph.kind in ("hover", "move"):
            mask |= (g.t >= ph.start) & (g.t <= ph.end)
    return mask


def _onset(x: np.ndarray, i_peak: int, i_min: int, frac: float = 0.2) -> int:
    """Walk back from the extreme of a deviation ``x`` (baseline 0) to where it was ``frac`` of it."""
    level = frac * abs(x[i_peak])
    i = i_peak
    while i > i_min and abs(x[i - 1]) > level:
        i -= 1
    return i


def detect_events(g: Grid, phases: list[Phase]) -> list[LogEvent]:
    """Grasps/releases (thrust steps) and pushes (acceleration spikes); see the module docstring."""
    r = g.rate
    n = len(g.t)
    if n < int(8 * r):
        return []
    fly = _in_flight_mask(g, phases)
    events: list[LogEvent] = []
    az = None
    if "a" in g.have and np.isfinite(g.a).any():
        from scipy.signal import butter, sosfiltfilt  # here: ~40 MB to import, and reading a log needs none of it

        sos = butter(2, min(10.0, 0.4 * r), fs=r, output="sos")
        a_lp = sosfiltfilt(sos, np.nan_to_num(g.a), axis=0)
        a_dev = a_lp - median_filter(a_lp, size=(int(2 * r) | 1, 1), mode="nearest")
        az = a_dev[:, 2]
        az_sigma = _mad_sigma(az[fly]) if fly.any() else 0.0
    if "thrust" in g.have:
        th = _smooth(g.thrust, int(0.1 * r))
        w = lambda s: int(round(s * r))  # noqa: E731 - seconds -> samples
        before = median_filter(th, size=w(2.0) | 1, mode="nearest")  # centred; shifted below
        after = median_filter(th, size=w(2.5) | 1, mode="nearest")
        idx = np.arange(n)
        b_at = before[np.clip(idx - w(1.5), 0, n - 1)]  # median over [t-2.5, t-0.5]
        a_at = after[np.clip(idx + w(2.75), 0, n - 1)]  # median over [t+1.5, t+4.0]
        d = a_at - b_at
        ok = fly & (idx - w(2.5) >= 0) & (idx + w(4.0) < n)
        ok[ok] &= fly[idx[ok] - w(2.5)] & fly[idx[ok] + w(4.0)]  # both windows in flight
        resid = th - median_filter(th, size=w(1.0) | 1, mode="nearest")
        sigma = _mad_sigma(resid[fly]) if fly.any() else 0.0
        thr = max(STEP_MIN, STEP_SIGMAS * sigma)
        cand = ok & (np.abs(d) > thr)
        for s, e in _runs(cand):
            k = s + int(np.argmax(np.abs(d[s:e])))
            step = float(d[k])
            # d is over half the step for a step in [k - 1.5 s, k + 2.75 s]: find where the thrust
            # crosses its midpoint there, then walk back to where it left its local level
            sign = 1.0 if step > 0 else -1.0
            lo = max(0, k - w(1.5))
            mid = 0.5 * (b_at[k] + a_at[k])
            cross = np.flatnonzero(sign * (th[lo : k + w(2.75)] - mid) > 0)
            onset = lo + int(cross[0]) if cross.size else k
            base = float(np.median(th[max(0, onset - w(1.0)) : max(1, onset - w(0.2))]))
            while onset > max(0, lo - w(1.0)) and sign * (th[onset - 1] - base) > 0.2 * abs(step):
                onset -= 1
            if az is not None:  # the mass change shows first as a vertical-acceleration transient
                win = slice(max(lo, onset - w(0.3)), min(n, onset + w(0.3)))
                seg = az[win]
                if seg.size and np.abs(seg).max() > max(0.3, 4.0 * az_sigma):
                    i_pk = win.start + int(np.argmax(np.abs(seg)))
                    onset = min(onset, _onset(az, i_pk, win.start))
            kind = "grasp" if step > 0 else "release"
            events.append(
                LogEvent(
                    kind,
                    float(g.t[onset]),
                    {
                        "thrust_before": float(b_at[k]),
                        "thrust_after": float(a_at[k]),
                        "mass_ratio": float(a_at[k] / b_at[k]) if b_at[k] > 0 else None,
                    },
                )
            )
    if az is not None:
        mag = np.linalg.norm(a_dev, axis=1)
        sigma = _mad_sigma(mag[fly]) if fly.any() else 0.0
        thr = max(PUSH_MIN, PUSH_SIGMAS * sigma)
        quiet = np.ones(n, bool)
        for ev in events:
            quiet &= ~((g.t >= ev.t - 0.5) & (g.t <= ev.t + 1.5))
        last_push = -np.inf
        for s, e in _runs((mag > thr) & fly & quiet):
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
            accel = a_dev[s2 : e2 + 1].mean(axis=0)
            last_push = float(g.t[s2])
            events.append(
                LogEvent(
                    "push",
                    float(g.t[s2]),
                    {"accel": [float(x) for x in accel], "peak_accel": float(mag[k]), "duration": float(dur)},
                )
            )
    return sorted(events, key=lambda e: e.t)
