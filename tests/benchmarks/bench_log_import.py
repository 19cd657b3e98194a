"""Log import benchmark (on demand, not collected by pytest).

Writes a mavros-style ROS 2 MCAP bag of ``--size-mb`` MB (default 1024; free disk checked first):
IMU 200 Hz, pose, velocity and attitude set point 100 Hz, position set point 50 Hz, RC 20 Hz,
all topics the importer reads, then measures in separate processes:

- rosbags' own read-and-deserialise throughput (AnyReader.messages + deserialize, every message);
- ours: ``load_log`` (read, decode, extract, clock, frames; phase detection off), messages/s;
- the peak RSS of each process.

    python tests/benchmarks/bench_log_import.py [--size-mb N] [--keep PATH]
"""

from __future__ import annotations

import argparse
import json
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RATES = {"imu": 200, "pose": 100, "vel": 100, "att": 100, "sp": 50, "rc": 20}


def write_bag(path: Path, size_mb: float) -> int:
    """A bag of about ``size_mb`` MB; each message is serialised once and its stamp patched."""
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer

    sys.path.insert(0, str(ROOT))
    from tests.logio import writers as W
    from tests.logio.flights import Flight

    ts = W.typestore()
    samples = {
        topic: (ty, bytes(ts.serialize_cdr(items[0][1], ty))) for topic, ty, items in W.mavros_messages(Flight(duration=2.0), ts)
    }
    per_topic = {
        "/mavros/imu/data": RATES["imu"],
        "/mavros/local_position/pose": RATES["pose"],
        "/mavros/local_position/velocity_local": RATES["vel"],
        "/mavros/setpoint_raw/attitude": RATES["att"],
        "/mavros/setpoint_raw/local": RATES["sp"],
        "/mavros/rc/in": RATES["rc"],
    }
    bytes_per_s = sum(rate * (len(samples[t][1]) + 60) for t, rate in per_topic.items())  # + MCAP record/index overhead
    duration = size_mb * 1e6 / bytes_per_s
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    n = 0
    try:
        conns = {t: w.add_connection(t, samples[t][0], typestore=ts) for t in per_topic}
        base = 1_700_000_000
        step = 0.005  # s: the IMU's period; other topics on every k-th tick
        ticks = int(duration / step)
        every = {t: max(1, round(RATES["imu"] / r)) for t, r in per_topic.items()}
        bufs = {t: bytearray(samples[t][1]) for t in per_topic}
        rng = np.random.default_rng(0)
        for k in range(ticks):
            t = k * step
            sec, nsec = base + int(t), int((t % 1) * 1e9)
            for topic, e in every.items():
                if k % e:
                    continue
                b = bufs[topic]
                struct.pack_into("<iI", b, 4, sec, nsec)  # CDR: 4-byte encapsulation, then header.stamp
                if topic == "/mavros/local_position/pose":
                    struct.pack_into("<d", b, 24 + 8 * ((len(b) - 24) // 8 // 8), float(rng.normal()))
                w.write(conns[topic], (sec * 10**9 + nsec) + 3_000_000, bytes(b))
                n += 1
    finally:
        w.close()
    return n


CHILD_ROSBAGS = """
import sys, time, resource
from pathlib import Path
from rosbags.highlevel import AnyReader
t = time.perf_counter(); n = 0
with AnyReader([Path(sys.argv[1])]) as r:
    des = r.deserialize
    for c, ts, raw in r.messages():
        des(raw, c.msgtype); n += 1
dt = time.perf_counter() - t
print(n, dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""
CHILD_OURS = """
import sys, time, resource
from tmdc_console.logio import load_log
t = time.perf_counter()
log = load_log(sys.argv[1], detect=False)
dt = time.perf_counter() - t
print(sum(len(s) for s in log.series.values()), dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def run(code: str, path: Path) -> tuple[int, float, float]:
    out = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.split()
    return int(out[0]), float(out[1]), float(out[2]) / 1024.0  # ru_maxrss is KiB on Linux


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size-mb", type=float, default=1024.0)
    ap.add_argument("--keep", type=Path, default=None, help="write the bag here and keep it")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    where = args.keep.parent if args.keep else Path(tempfile.gettempdir())
    free_mb = shutil.disk_usage(where).free / 1e6
    if free_mb < 2.2 * args.size_mb:
        print(
            f"not enough free disk in {where}: {free_mb:.0f} MB free, need {2.2 * args.size_mb:.0f} MB; use --size-mb",
            file=sys.stderr,
        )
        return 2
    tmp = Path(tempfile.mkdtemp(dir=where))
    path = args.keep or tmp / "bench"
    try:
        t = time.perf_counter()
        n = write_bag(path, args.size_mb)
        size = sum(f.stat().st_size for f in path.iterdir()) / 1e6
        print(f"wrote {n} messages, {size:.0f} MB in {time.perf_counter() - t:.1f} s")
        best: dict[str, tuple[int, float, float]] = {}
        for _ in range(args.repeat):
            for name, code in (("rosbags", CHILD_ROSBAGS), ("ours", CHILD_OURS)):
                r = run(code, path)
                if name not in best or r[1] < best[name][1]:
                    best[name] = r
        (nr, tr, mr), (no, to, mo) = best["rosbags"], best["ours"]
        print(f"{'':>26}{'rosbags':>14}{'ours':>14}")
        print(f"{'messages':>26}{nr:>14}{no:>14}")
        print(f"{'messages/s':>26}{nr / tr:>14,.0f}{no / to:>14,.0f}")
        print(f"{'peak RSS (MB)':>26}{mr:>14.0f}{mo:>14.0f}")
        print(
            f"ratio (rosbags msg/s / ours msg/s): {(nr / tr) / (no / to):.2f}x (target <= 1.5x); ours peak RSS {mo:.0f} MB (target < 500 MB)"
        )
        print(
            json.dumps(
                {
                    "size_mb": size,
                    "messages": n,
                    "rosbags_msgs_per_s": nr / tr,
                    "ours_msgs_per_s": no / to,
                    "ratio": (nr / tr) / (no / to),
                    "ours_peak_rss_mb": mo,
                    "rosbags_peak_rss_mb": mr,
                }
            )
        )
    finally:
        if args.keep is None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
