"""``tmdc-console logs info`` beside the reader libraries' own full parse, on the same files
(on demand, not collected by pytest).

- The real PX4 ULogs in ``logs/fixtures/real-logs`` (1-4 MB): pyulog ``ULog(file)`` against our
  ``info`` (read every topic's times, the roles, frames, phases and events, the topic table),
  in-process (warm imports, best of 3) and as fresh processes (CPU time: what ``time`` shows).
- Synthetic mavros ROS 2 MCAP bags of ``--sizes`` MB (default 4 100 1024; the mix of
  ``bench_log_import.py``): rosbags ``AnyReader`` deserialising every message against
  ``tmdc-console logs info`` (every topic, phases and events), fresh processes, CPU, wall time
  and peak RSS.

Target: info within 2x of the library's full parse.

    python tests/benchmarks/bench_log_review.py [--sizes 4 100 1024] [--repeat 2]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
REAL = ROOT / "logs" / "fixtures" / "real-logs"
sys.path.insert(0, str(ROOT))

PYULOG = "import sys\nfrom pyulog import ULog\nULog(sys.argv[1])\n"
ROSBAGS = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
with AnyReader([Path(sys.argv[1])]) as r:
    des = r.deserialize
    for c, ts, raw in r.messages():
        des(raw, c.msgtype)
"""
INFO = ["-m", "tmdc_console.cli", "logs", "info"]


def child(args: list[str]) -> tuple[float, float, float]:
    """(CPU s, wall s, peak RSS MB) of one fresh process (its own rusage, from wait4)."""
    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, *args], cwd=ROOT, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, args)
    return usage.ru_utime + usage.ru_stime, wall, usage.ru_maxrss / 1024.0  # KiB on Linux


def best(fn, repeat: int):
    return min((fn() for _ in range(repeat)), key=lambda r: r[0])


def in_process(path: Path, repeat: int = 3) -> tuple[float, float]:
    """(pyulog ULog(file) CPU s, our info CPU s), warm, best of ``repeat``."""
    from pyulog import ULog

    from tmdc_console.logio.cli import info_main

    def lib() -> tuple[float]:
        t = time.process_time()
        ULog(str(path))
        return (time.process_time() - t,)

    def ours() -> tuple[float]:
        t = time.process_time()
        with contextlib.redirect_stdout(io.StringIO()):
            info_main([str(path)])
        return (time.process_time() - t,)

    return best(lib, repeat)[0], best(ours, repeat)[0]


def ulogs(repeat: int) -> list[dict]:
    rows = []
    print(f"{'ULog':<56}{'MB':>6}{'pyulog':>9}{'info':>9}{'ratio':>7}   {'pyulog proc':>11}{'info proc':>10}{'ratio':>7}")
    for path in sorted(REAL.glob("*.ulg")):
        lib, ours = in_process(path)
        plib = best(lambda p=path: child(["-c", PYULOG, str(p)]), repeat)[0]
        pours = best(lambda p=path: child([*INFO, str(p)]), repeat)[0]
        mb = path.stat().st_size / 1e6
        print(
            f"{path.name:<56}{mb:>6.1f}{lib:>8.3f}s{ours:>8.3f}s{ours / lib:>6.2f}x   {plib:>10.2f}s{pours:>9.2f}s{pours / plib:>6.2f}x"
        )
        rows.append({"file": path.name, "mb": mb, "pyulog_s": lib, "info_s": ours, "pyulog_proc_s": plib, "info_proc_s": pours})
    return rows


def bags(sizes: list[float], repeat: int) -> list[dict]:
    from tests.benchmarks.bench_log_import import write_bag

    rows = []
    print(
        f"\n{'mavros MCAP bag':<20}{'msgs':>10}{'rosbags CPU':>12}{'info CPU':>10}{'ratio':>7}{'rosbags wall':>13}{'info wall':>10}{'info RSS':>10}"
    )
    for size in sizes:
        where = Path(tempfile.gettempdir())
        if shutil.disk_usage(where).free / 1e6 < 1.2 * size + 200:
            print(f"{size:.0f} MB: not enough free disk in {where}, skipped")
            continue
        tmp = Path(tempfile.mkdtemp(dir=where))
        try:
            path = tmp / "bench"
            n = write_bag(path, size)
            mb = sum(f.stat().st_size for f in path.iterdir()) / 1e6
            lib = best(lambda p=path: child(["-c", ROSBAGS, str(p)]), repeat)
            ours = best(lambda p=path: child([*INFO, str(p)]), repeat)
            print(
                f"{mb:>8.0f} MB{'':<9}{n:>10}{lib[0]:>11.2f}s{ours[0]:>9.2f}s{ours[0] / lib[0]:>6.2f}x{lib[1]:>12.2f}s{ours[1]:>9.2f}s{ours[2]:>8.0f}MB"
            )
            rows.append(
                {
                    "mb": mb,
                    "messages": n,
                    "rosbags_cpu_s": lib[0],
                    "info_cpu_s": ours[0],
                    "rosbags_wall_s": lib[1],
                    "info_wall_s": ours[1],
                }
            )
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="*", default=[4.0, 100.0, 1024.0], help="bag sizes (MB); none: ULogs only")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    doc = {"ulog": ulogs(max(args.repeat, 2)), "bags": bags(args.sizes, args.repeat)}
    print(json.dumps(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
