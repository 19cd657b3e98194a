"""The Link tab's text, from a link status (``GET /api/link``, :class:`~..hil.plant.LinkStatus`
as a dict): pure, so it is tested on a real plant's status without a browser."""

from __future__ import annotations

import math
from typing import Any

from .markup import code, text


def _fmt(x: float | None, unit: str = "", digits: int = 2) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}{unit}"


def peer_line(st: dict[str, Any]) -> str:
    """Whom the link is locked to, and how many frames from anyone else were dropped."""
    peer = code(st["peer"]) if st.get("peer") else "nobody yet (the first vehicle HEARTBEAT locks it)"
    n = int(st.get("strangers") or 0)
    others = f"**{n}** frames from others dropped" + (
        f" (latest from {code(st['last_stranger'])})" if st.get("last_stranger") else ""
    )
    return f"- peer: {peer}; {others if n else 'no frames from anyone else'}"


def signing_line(st: dict[str, Any]) -> str:
    """Signed, or the warning that the link is not, with the way to sign it."""
    if st.get("signing"):
        return "- signing **on**: unsigned and wrongly signed frames are refused"
    return f"- **UNSIGNED LINK** — {text(st.get('signing_note') or 'sign it (profile signing: {key: FILE})')}"


def link_lines(st: dict[str, Any]) -> list[str]:
    """The Link tab's status lines (Markdown), in the order shown."""
    lat = st.get("latency_ms") or {}
    fs = st.get("last_failsafe") or {}
    top_in = ", ".join(f"{text(k)} {v:.0f}" for k, v in sorted((st.get("rates_in") or {}).items(), key=lambda kv: -kv[1])[:5])
    armed = "ARMED" if st.get("vehicle_armed") else "disarmed"
    return [
        f"- state **{text(st['state'])}**, link {'ok' if st.get('link_ok') else 'DOWN'}, signing {'on' if st.get('signing') else 'OFF'}",
        signing_line(st),
        peer_line(st),
        f"- vehicle: {'seen' if st.get('vehicle_seen') else 'not seen'}, mode **{text(st.get('vehicle_mode') or '–')}**, {armed}, "
        f"landed state {text(st.get('landed_state'))}",
        f"- in (Hz): {top_in or '–'}",
        f"- out: set points {st.get('setpoint_rate', 0):.0f} Hz, sent {st.get('setpoints_sent', 0)}, would send "
        f"{st.get('would_send', 0)}, held {st.get('held', 0)}, clipped {st.get('clipped', 0)}",
        f"- round trip {_fmt(st.get('rtt_ms'), ' ms', 2)}; state-to-set-point latency median "
        f"{_fmt(lat.get('median'), ' ms', 2)}, p99 {_fmt(lat.get('p99'), ' ms', 2)}",
        f"- dropped {st.get('dropped', 0)}, rejected {text(st.get('rejected') or {})}, vehicle clock jumps {st.get('clock_jumps', 0)}",
        f"- last failsafe: {text(fs.get('kind', 'none'))} {text('— ' + fs['reason']) if fs.get('reason') else ''}",
        f"- last error: {text(st.get('last_error') or '–')}; vehicle says: {text(st.get('statustext') or '–')}",
    ]
