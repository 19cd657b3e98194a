"""Events found in a log, from its phases (:mod:`.phases`) and grid.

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

from typing import Any

import numpy as np

from .frames import GRAVITY, rotate_body_to_world
from .model import LogEvent, Phase, Series
from .normalize import Grid
from .phases import phase_indices
from .smoothing import mad_sigma, moving_average, rolling_median, runs

STEP_MIN, STEP_SIGMAS = 3.0, 6.0  # %, robust sigmas
PUSH_MIN, PUSH_SIGMAS, PUSH_MAX_S, PUSH_REBOUND = 1.0, 6.0, 3.0, 1.5  # m/s^2, sigmas, s, s
SP_QUIET = 1.5  # s: no push or grasp this close after a set-point change
HARD_LANDING = 30.0  # m/s^2 (about 3 g) of |specific force - g| at touchdown
MIN_CONFIDENCE = 0.5  # events below this are candidates only


def _phase_mask(g: Grid, phases: list[Phase], kinds: tuple[str, ...]) -> np.ndarray:
    mask = np.zeros(len(g.t), bool)
    for i0, i1, ph in phase_indices(g, phases):
        if ph.kind in kinds:
            mask[i0:i1] = True
    return mask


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
