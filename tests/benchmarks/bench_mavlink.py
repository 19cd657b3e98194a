"""MAVLink HIL benchmark (on demand, not collected by pytest): prints numbers for ``docs/hil.md``.

    python tests/benchmarks/bench_mavlink.py [--hover 20] [--links udp,pty]

For each link (UDP loopback; a socat pty pair as the serial line):

- offboard: the test vehicle flies its own PyBullet vehicle; TMDC takes off, hovers, lands
  through the link. Measured over the hover: SET_ATTITUDE_TARGET rate achieved (Hz, per 1-s
  window: mean and lowest), state-to-set-point latency through the console (arrival of the
  trigger IMU sample -> set point handed to the socket; median, p99, max), TIMESYNC round trip.
- HIL: the console's PyBullet world feeds the vehicle's attitude loop (HIL_SENSOR 250 Hz,
  HIL_STATE_QUATERNION 50 Hz, HIL_GPS 10 Hz) while TMDC flies it offboard; measured: HIL
  message rates sustained, HIL_SENSOR samples without an answer (loss in either direction),
  gaps the vehicle saw in HIL_SENSOR time stamps, lockstep timeouts.

Targets (issue 6): 100 Hz set points with p99 latency under 5 ms; HIL_SENSOR at 250 Hz without loss.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.hil.conftest import free_port  # noqa: E402
from tmdc_console.hil.plant import LinkState, MavlinkPlant  # noqa: E402
from tmdc_console.hil.profile import HilOptions, resolve_profile  # noqa: E402
from tmdc_console.hil.session import HilSession  # noqa: E402
from tmdc_console.hil.world import HilWorld  # noqa: E402
from tmdc_console.scenarios import scenario_from_mapping  # noqa: E402


class Group:
    """Child processes in their own groups, stopped on exit."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, argv: list[str], log: Path) -> subprocess.Popen:
        p = subprocess.Popen(argv, stdout=open(log, "wb"), stderr=subprocess.STDOUT, start_new_session=True)  # noqa: SIM115
        self.procs.append(p)
        return p

    def stop(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
                try:
                    p.wait(5)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
        self.procs.clear()


def links(kind: str, tmp: Path, g: Group) -> tuple[str, str]:
    """(vehicle URL, console URL)."""
    if kind == "udp":
        port = free_port()
        return f"udpin:127.0.0.1:{port}", f"udpout:127.0.0.1:{port}"
    a, b = tmp / "ttyA", tmp / "ttyB"
    g.start(["socat", f"pty,raw,echo=0,link={a}", f"pty,raw,echo=0,link={b}"], tmp / "socat.log")
    while not (a.exists() and b.exists()):
        time.sleep(0.05)
    return f"{a},921600", f"{b},921600"


def fly_and_measure(pl: MavlinkPlant, hover: float) -> dict:
    sc = scenario_from_mapping(
        {"name": "bench", "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"z": 0.5, "duration": hover}}, {"land": {"vz": -0.2}}]}
    )
    sess = HilSession(pl, sc, arm=True)
    out: dict = {}
    th = threading.Thread(target=lambda: out.setdefault("res", sess.run(max_time=hover + 90)), daemon=True)
    th.start()
    rates, world0 = [], None
    # wait for the hover set point to be reached, then measure the hover (minus 1 s at each end)
    while th.is_alive():
        cur = sess.plan.current
        if cur is not None and cur.kind == "hover" and cur.reached is not None:
            break
        time.sleep(0.05)
    time.sleep(1.0)
    pl.reset_latency()
    t0 = time.monotonic()
    if pl.world is not None:
        world0 = (pl.world.stats(), t0)
    while th.is_alive() and time.monotonic() - t0 < hover - 3.0:
        time.sleep(1.0)
        rates.append(pl.status().setpoint_rate)
    st = pl.status()
    result = {
        "rate_mean": float(np.mean(rates)),
        "rate_min": float(np.min(rates)),
        "latency": st.latency_ms,
        "rtt": st.rtt_ms,
        "dropped": st.dropped,
    }
    if world0 is not None:
        w1, t1 = pl.world.stats(), time.monotonic()
        w0, t0w = world0
        dt = t1 - t0w
        result["hil"] = {
            "sensor_hz": (w1["hil_sensor"] - w0["hil_sensor"]) / dt,
            "state_hz": (w1["hil_state_quaternion"] - w0["hil_state_quaternion"]) / dt,
            "gps_hz": (w1["hil_gps"] - w0["hil_gps"]) / dt,
            "actuator_hz": (w1["answered"] - w0["answered"]) / dt,
            "unanswered": max(0, w1["hil_sensor_answerable"] - w1["answered"] - 1),  # the last one may still be in flight
            "answerable": w1["hil_sensor_answerable"],
            "lockstep_timeouts": w1["lockstep_timeouts"],
        }
        result["hil"]["vehicle_gaps"] = pl.vehicle_stats().get("hil_gap")
    th.join(hover + 60)
    res = out.get("res")
    result["reason"] = res.reason if res else "?"
    return result


def run(kind: str, mode: str, hover: float) -> dict:
    g = Group()
    tmp = Path(tempfile.mkdtemp(prefix="bench-mav-"))
    try:
        v_url, c_url = links(kind, tmp, g)
        g.start([sys.executable, "-m", "tmdc_console.testvehicle", "--link", v_url, "--mode", mode], tmp / "vehicle.log")
        prof = resolve_profile(c_url, hil={} if mode == "hil" else None)
        pl = MavlinkPlant(prof, world=HilWorld(HilOptions()) if mode == "hil" else None)
        try:
            if not pl.wait_until(lambda s: s.state == LinkState.CONNECTED and s.state_age is not None and s.state_age < 0.2, 20):
                raise RuntimeError(f"no vehicle on {c_url}")
            return fly_and_measure(pl, hover)
        finally:
            pl.close()
    finally:
        g.stop()
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hover", type=float, default=20.0, help="hover length (s); measured over hover - 3 s")
    ap.add_argument("--links", default="udp,pty")
    args = ap.parse_args()
    print(
        f"# {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}"
    )
    print(
        "| link | mode | set points (Hz, mean / lowest 1-s) | latency median / p99 / max (ms) | RTT (ms) | HIL_SENSOR Hz | unanswered | vehicle gaps | STATE / GPS Hz |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for kind in args.links.split(","):
        if kind == "pty" and shutil.which("socat") is None:
            print("| pty | - | socat not installed | | | | | | |")
            continue
        for mode in ("sim", "hil"):
            r = run(kind, mode, args.hover)
            lat = r["latency"]
            h = r.get("hil")
            hil = (
                f"{h['sensor_hz']:.1f} | {h['unanswered']} of {h['answerable']} | {h['vehicle_gaps']} | {h['state_hz']:.1f} / {h['gps_hz']:.1f}"
                if h
                else "- | - | - | -"
            )
            rtt = f"{r['rtt']:.2f}" if r["rtt"] is not None else "-"
            print(
                f"| {kind} | {'offboard' if mode == 'sim' else 'HIL'} | {r['rate_mean']:.1f} / {r['rate_min']:.1f} | "
                f"{lat['median']:.2f} / {lat['p99']:.2f} / {lat['max']:.1f} | {rtt} | {hil} |"
                + ("" if r["reason"] == "plan_done" else f" (ended: {r['reason']})"),
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
