"""``tmdc-console logs info|report|compare|fit|replay``: review real flight logs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .errors import LogError


def _load(args: argparse.Namespace, detect: bool = True):  # noqa: ANN202 - FlightLog
    from .loader import load_log

    return load_log(args.file, args.mapping, detect=detect, allow_truncated=args.allow_truncated, progress=True)


def _info(args: argparse.Namespace) -> int:
    from .rosbag import topic_times

    log = _load(args)
    times = {} if log.format == "ulog" else topic_times(Path(args.file), progress=True)
    rows = []
    for t in log.topics:
        n, first, last = times.get(t.topic, (t.count, t.first_s, t.last_s))
        rate = (n - 1) / (last - first) if n > 1 and first is not None and last is not None and last > first else 0.0
        rows.append(
            {
                "topic": t.topic,
                "type": t.msgtype,
                "count": t.count,
                "rate_hz": round(rate, 2),
                "role": t.role,
                "first_s": first,
                "last_s": last,
            }
        )
    if args.json:
        print(json.dumps({"topics": rows, **log.summary()}, indent=2, default=str))
        return 0
    print(f"{log.path}: {log.format}, {log.duration:.2f} s, {log.message_count} messages, {len(rows)} topics")
    w = max((len(r["topic"]) for r in rows), default=5)
    wt = max((len(r["type"]) for r in rows), default=4)
    print(f"  {'topic':<{w}}  {'type':<{wt}}  {'count':>8}  {'rate Hz':>8}  role")
    for r in rows:
        print(f"  {r['topic']:<{w}}  {r['type']:<{wt}}  {r['count']:>8}  {r['rate_hz']:>8.2f}  {r['role'] or '-'}")
    print("phases: " + (", ".join(f"{p.kind}[{p.index}] {p.start:.2f}-{p.end:.2f} s" for p in log.phases) or "none"))
    print("events: " + (", ".join(f"{e.kind} {e.t:.2f} s" for e in log.events) or "none"))
    for n in log.notes:
        print(f"note: {n}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from .report import write_report

    log = _load(args)
    files = write_report(log, args.out)
    for name, path in files.items():
        print(f"{name:>12}: {path}")
    return 0


def _vehicle(name: str | None):  # noqa: ANN202 - VehicleSpec
    from ..vehicle import DEFAULT_VEHICLE, load_vehicle

    return load_vehicle(name or DEFAULT_VEHICLE)


def _compare(args: argparse.Namespace) -> int:
    from .compare import compare_log
    from .report import write_compare

    log = _load(args)
    result = compare_log(log, _vehicle(args.vehicle), args.controller, args.seed, align=args.align, progress=True)
    print(
        f"aligned: log time = sim time + {result.offset_s:.3f} s ({result.method}; "
        + ", ".join(f"{k} {v:.3f} s" for k, v in result.offsets.items())
        + ")"
    )
    print(f"  {'signal':<7} {'rmse':>9} {'mean':>9} {'max':>9}   (log - sim, in flight)")
    for name, r in result.residuals.items():
        print(f"  {name:<7} {r['rmse']:>9.4f} {r['mean']:>9.4f} {r['max_abs']:>9.4f}")
    for side in ("log", "sim"):
        m = result.metrics[side]
        ph = ", ".join(
            f"{p['phase']}[{p['index']}] z {p['rmse_z'] * 100:.1f} cm" for p in m["phases"] if p.get("rmse_z") is not None
        )
        ev = ", ".join(f"{e['kind']} peak {e['peak_z'] * 100:.1f} cm" for e in m["events"] if e.get("peak_z") is not None)
        print(f"  {side}: {ph or '-'}; {ev or 'no events'}; max tilt {m['max_tilt_deg']:.1f} deg")
    for n in result.notes:
        print(f"note: {n}")
    if args.out:
        for name, path in write_compare(result, log, args.out).items():
            print(f"{name:>12}: {path}")
    return 0


def _fit(args: argparse.Namespace) -> int:
    from .fit import fit_vehicle, write_vehicle

    log = _load(args)
    result = fit_vehicle(log, _vehicle(args.vehicle), args.mass, args.name)
    for k, v in result.as_dict().items():
        if k not in ("notes", "samples"):
            print(f"{k:>24}: {v}")
    for n in result.notes:
        print(f"note: {n}")
    out = Path(args.out or f"{Path(args.file).stem}_fit.yaml")
    print(f"vehicle file: {write_vehicle(result, out, str(args.file))}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from ..profiles import load_profile
    from .replay import replay_log
    from .report import write_replay

    log = _load(args)
    gains = load_profile(args.gains)[0] if args.gains else None
    result = replay_log(log, args.controller, gains)
    for name, s in result.stats.items():
        print(
            f"{name:>8}: replay - logged mean {s['mean']:+.4f}, rmse {s['rmse']:.4f}, corr {s['corr']:.3f} ({s['samples']} samples)"
        )
    for n in result.notes:
        print(f"note: {n}")
    if args.out:
        for name, path in write_replay(result, log, args.out).items():
            print(f"{name:>12}: {path}")
    return 0


def _recover(args: argparse.Namespace) -> int:
    from ..recording.recovery import RecoveryError, recover, recover_unfinished

    if args.all:
        done = recover_unfinished(Path(args.file))
        for r in done:
            print(r.summary())
        print(f"{len(done)} recording(s) recovered under {args.file}")
        return 0
    try:
        print(recover(Path(args.file)).summary())
    except RecoveryError as exc:
        print(f"error: {exc}")
        return 2
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``logs`` with its sub-subcommands to the main CLI."""
    from ..core import PRESETS

    p = subparsers.add_parser("logs", help="review flight logs: ROS 1/2 bags, PX4 ULog")
    sub = p.add_subparsers(dest="logs_command", required=True)

    def common(q: argparse.ArgumentParser) -> None:
        q.add_argument("file", help="a .bag, .mcap, .db3, .ulg or a ROS 2 bag folder")
        q.add_argument("--mapping", "-m", default=None, help="a mapping file (YAML): which topic fills which role")
        q.add_argument("--allow-truncated", action="store_true", help="read a ULog cut in the middle of a message")

    q = sub.add_parser("info", help="topics, types, counts, rates, duration, phases, events")
    common(q)
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_info)
    q = sub.add_parser("report", help="metrics as in the simulation runner, PNG and HTML plots")
    common(q)
    q.add_argument("--out", "-o", required=True, help="folder for metrics.json, log.png, run.png, report.html")
    q.set_defaults(func=_report)
    q = sub.add_parser("compare", help="fly the log again in simulation, align, show residuals")
    common(q)
    q.add_argument("--vehicle", default=None, help="a vehicle file or a name in sim/vehicles/ (default paper_quad)")
    q.add_argument("--controller", "-c", default="tmdc", choices=list(PRESETS))
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--align", default="auto", choices=("auto", "event", "xcorr"))
    q.add_argument("--out", "-o", default=None, help="folder for compare.json, compare.png, compare.html")
    q.set_defaults(func=_compare)
    q = sub.add_parser("fit", help="estimate hover thrust, thrust lag and drag; write a vehicle file")
    common(q)
    q.add_argument("--vehicle", default=None, help="base vehicle file (default paper_quad)")
    q.add_argument("--mass", type=float, default=None, help="the vehicle's weighed mass (kg), if known")
    q.add_argument("--name", default=None, help="name of the fitted vehicle")
    q.add_argument("--out", "-o", default=None, help="vehicle file to write (default FILE_fit.yaml)")
    q.set_defaults(func=_fit)
    q = sub.add_parser("recover", help="close a recording whose process was killed (a valid bag again, listed as recovered)")
    q.add_argument("file", help="a recording's bag folder or .mcap (with --all: a logs folder)")
    q.add_argument("--all", action="store_true", help="every unfinished RUN/recording under the folder")
    q.set_defaults(func=_recover)
    q = sub.add_parser("replay", help="open loop: the logged state into a controller, commands compared")
    common(q)
    q.add_argument("--controller", "-c", default="tmdc", choices=list(PRESETS))
    q.add_argument("--gains", default=None, help="a gain profile (YAML)")
    q.add_argument("--out", "-o", default=None, help="folder for replay.json and replay.png")
    q.set_defaults(func=_replay)


__all__ = ["LogError", "register"]
