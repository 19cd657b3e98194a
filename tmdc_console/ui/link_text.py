"""The Link tab's text, from a link's status (:class:`~tmdc_console.hil.status.LinkStatus`):
pure, so it is tested on a real plant's status without a browser."""

from __future__ import annotations

import math

from ..hil.status import LinkStatus
from .markup import code, text


def _fmt(x: float | None, unit: str = "", digits: int = 2) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}{unit}"


def peer_line(st: LinkStatus) -> str:
    """Whom the link is locked to, and how many frames from anyone else were dropped."""
    peer = code(st.peer) if st.peer else "nobody yet (the first vehicle HEARTBEAT locks it)"
    n = st.strangers
    others = f"**{n}** frames from others dropped" + (f" (latest from {code(st.last_stranger)})" if st.last_stranger else "")
    return f"- peer: {peer}; {others if n else 'no frames from anyone else'}"


def signing_line(st: LinkStatus) -> str:
    """Signed, or the warning that the link is not, with the way to sign it."""
    if st.signing:
        return "- signing **on**: unsigned and wrongly signed frames are refused"
    return f"- **UNSIGNED LINK** — {text(st.signing_note or 'sign it (profile signing: {key: FILE})')}"


def link_lines(st: LinkStatus) -> list[str]:
    """The Link tab's status lines (Markdown), in the order shown."""
    lat = st.latency_ms
    fs = st.last_failsafe
    top_in = ", ".join(f"{text(k)} {v:.0f}" for k, v in sorted(st.rates_in.items(), key=lambda kv: -kv[1])[:5])
    armed = "ARMED" if st.vehicle_armed else "disarmed"
    return [
        f"- state **{text(st.state.value)}**, link {'ok' if st.link_ok else 'DOWN'}, signing {'on' if st.signing else 'OFF'}",
        signing_line(st),
        peer_line(st),
        f"- vehicle: {'seen' if st.vehicle_seen else 'not seen'}, mode **{text(st.vehicle_mode or '–')}**, {armed}, "
        f"landed state {text(st.landed_state)}",
        f"- in (Hz): {top_in or '–'}",
        f"- out: set points {st.setpoint_rate:.0f} Hz, sent {st.setpoints_sent}, would send "
        f"{st.would_send}, held {st.held}, clipped {st.clipped}",
        f"- round trip {_fmt(st.rtt_ms, ' ms', 2)}; state-to-set-point latency median "
        f"{_fmt(lat.get('median'), ' ms', 2)}, p99 {_fmt(lat.get('p99'), ' ms', 2)}",
        f"- dropped {st.dropped}, rejected {text(st.rejected)}, vehicle clock jumps {st.clock_jumps}",
        f"- last failsafe: {text(fs.kind if fs else 'none')} {text('— ' + fs.reason) if fs and fs.reason else ''}",
        f"- last error: {text(st.last_error or '–')}; vehicle says: {text(st.statustext or '–')}",
    ]
