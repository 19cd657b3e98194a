"""``tmdc-console logs info|report|compare|fit|replay``: review real flight logs."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..jsonio import json_default
from .errors import LogError


def _load(args: argparse.Namespace, detect: bool = True, all_topics: bool = False):  # noqa: ANN202 - FlightLog
    from .loader import load_log

    return load_log(
        args.file,
        args.mapping,
        detect=detect,
        allow_truncated=args.allow_truncated,
        progress=True,
        all_topics=all_topics,
        min_confidence=args.min_confidence,
    )


def _fmt_t(t: float | None, none: str) -> str:
    return none if t is None else f"{t:.2f} s"


def phase_lines(log) -> list[str]:  # noqa: ANN001 - FlightLog
    """The phases, what decided them, and where the log's state and the fallback disagree."""
    out = ["phases: " + (", ".join(f"{p.kind}[{p.index}] {p.start:.2f}-{p.end:.2f} s" for p in log.phases) or "none")]
    if log.info.get("phase_source"):
        out.append(f"  decided by: {log.info['phase_source']}")
    flights = log.info.get("flights", {})
    for name in ("state", "fallback"):
        if name in flights:
            what = "the log's own state" if name == "state" else "fallback detector"
            fl = ", ".join(
                f"take-off {_fmt_t(a, 'before the log')} / landing {_fmt_t(b, 'after the log')}" for a, b in flights[name]
            )
            out.append(f"  {what}: {fl or 'no flight'}")
    for d in log.info.get("disagreements", []):
        out.append(
            f"  disagree: {d['what']} at {_fmt_t(d['state_s'], 'none')} (log's state) vs {_fmt_t(d['fallback_s'], 'none')} (fallback)"
        )
    levels = log.info.get("levels") or {}
    for note in levels.get("notes", []):
        out.append(f"  learned: {note}")
    if levels.get("pose_floor_m") is not None:
        air = levels.get("pose_air_m")
        out.append(
            f"  learned: pose jitter floor {levels['pose_floor_m'] * 1000:.2f} mm"
            + (f", {air * 1000:.2f} mm in the air" if air is not None else "")
        )
    if levels.get("vibration_rest") is not None:
        fl = levels.get("vibration_flight")
        out.append(
            f"  learned: vibration {levels['vibration_rest']:.2f} m/s^2 at rest"
            + (f", {fl:.2f} m/s^2 in flight" if fl is not None else "")
        )
    return out


def event_text(e) -> str:  # noqa: ANN001 - LogEvent
    extra = ""
    if e.kind == "touchdown" and e.params.get("peak_accel") is not None:
        extra = f" peak {e.params['peak_accel']:.1f} m/s^2" + (" HARD" if e.params.get("hard") else "")
    if e.kind == "param":
        was = e.params.get("was")
        extra = f" {e.params.get('name')} {'?' if was is None else f'{was:.6g}'} -> {e.params.get('value'):.6g}"
    conf = f" ({e.confidence:.2f})" if e.source == "detected" and e.kind not in ("touchdown", "takeoff") else ""
    return f"{e.kind} {e.t:.2f} s{extra}{conf}"


def _info(args: argparse.Namespace) -> int:
    log = _load(args, all_topics=True)
    rows = [t.as_dict() for t in log.topics]
    if args.json:
        print(json.dumps({"topics": rows, **log.summary()}, indent=2, default=json_default))
        return 0
    print(f"{log.path}: {log.format}, {log.duration:.2f} s, {log.message_count} messages, {len(rows)} topics")
    print(f"clock: {log.clock}")
    w = max((len(r["topic"]) for r in rows), default=5)
    wt = max((len(r["type"]) for r in rows), default=4)
    print(f"  {'topic':<{w}}  {'type':<{wt}}  {'count':>8}  {'rate Hz':>8}  role")
    for r in rows:
        rate = f"{r['rate_hz']:.2f}" + ("*" if r["stamps"] == "unusable" else "")
        print(f"  {r['topic']:<{w}}  {r['type']:<{wt}}  {r['count']:>8}  {rate:>8}  {r['role'] or '-'}")
    if any(r["stamps"] == "unusable" for r in rows):
        print("  * logged with constant timestamps: rate = count over the log's span")
    for line in phase_lines(log):
        print(line)
    if log.info.get("thrust_source"):
        print(f"thrust: {log.info['thrust_source']}")
    print("events: " + (", ".join(event_text(e) for e in log.events) or "none"))
    if log.candidates:
        print(f"below confidence {args.min_confidence:g} (not reported): " + ", ".join(event_text(e) for e in log.candidates))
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
    print(f"  compared: {100 * result.coverage:.0f} % of the log's airborne time; clock: {log.clock}")
    for n in result.notes:
        print(f"note: {n}")
    if args.out:
        for name, path in write_compare(result, log, args.out).items():
            print(f"{name:>12}: {path}")
    for problem in result.problems:
        print(f"tmdc-console logs compare: {problem}", file=sys.stderr)
    return 0 if result.ok else 1


def _fit(args: argparse.Namespace) -> int:
    from .fit import fit_vehicle, write_vehicle

    log = _load(args)
    result = fit_vehicle(log, _vehicle(args.vehicle), args.mass, args.name)
    for k, v in result.as_dict().items():
        if k not in ("notes", "samples", "autopilot"):
            print(f"{k:>24}: {v}")
    ap = result.autopilot
    if ap is not None and (ap.estimate_pct is not None or ap.param_pct is not None):
        fit = "none" if result.hover_thrust_pct is None else f"{result.hover_thrust_pct:.1f} %"
        est = f"{ap.estimate_pct:.1f} % ({ap.estimate_where})" if ap.estimate_pct is not None else "not logged"
        par = f"{ap.param_pct:.1f} %" if ap.param_pct is not None else "not logged"
        par += "".join(f", {c['value_pct']:.1f} % from {c['t_s']:.1f} s" for c in ap.param_changes)
        print(f"{'hover thrust':>24}: fit {fit} | PX4 hover_thrust_estimate {est} | MPC_THR_HOVER {par}")
        if ap.verdict:
            print(f"{'trust':>24}: {ap.verdict}")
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
    e = result.estimate_stats
    if e:
        print(
            f"estimate: replayed - the log's hover thrust estimate mean {e['mean']:+.2f} %, rmse {e['rmse']:.2f} % ({e['samples']} samples)"
        )
    print(f"clock: {log.clock}")
    for n in result.notes:
        print(f"note: {n}")
    if args.out:
        for name, path in write_replay(result, log, args.out).items():
            print(f"{name:>12}: {path}")
    return 0


def _common(q: argparse.ArgumentParser) -> None:
    from .events import MIN_CONFIDENCE

    q.add_argument("file", help="a .bag, .mcap, .db3, .ulg or a ROS 2 bag folder")
    q.add_argument("--mapping", "-m", default=None, help="a mapping file (YAML): which topic fills which role")
    q.add_argument("--allow-truncated", action="store_true", help="read a ULog cut in the middle of a message")
    q.add_argument(
        "--min-confidence",
        type=float,
        default=MIN_CONFIDENCE,
        help=f"report detected events at or above this confidence (0-1, default {MIN_CONFIDENCE})",
    )


def _later_common(q: argparse.ArgumentParser) -> None:
    """The common arguments, added when ``q`` is used: their default comes from the phases
    module (numpy), which ``tmdc-console --help`` must not pay for."""
    if hasattr(q, "defer"):
        q.defer(_common)
    else:
        _common(q)


def _info_parser(q: argparse.ArgumentParser) -> None:
    _later_common(q)
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_info, command="logs")


INFO_HELP = "topics, types, counts, rates, duration, clock, phases, events"


def info_main(argv: list[str]) -> int:
    """``tmdc-console logs info`` on its own: the same command, parsed without the other
    subcommands (and their imports). Exit 2 with one line for a refused file."""
    q = argparse.ArgumentParser(prog="tmdc-console logs info", description=INFO_HELP)
    _info_parser(q)
    args = q.parse_args(argv)
    try:
        return _info(args)
    except ValueError as exc:
        print(f"tmdc-console logs: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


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
    from ..core.preset_names import PRESET_NAMES

    p = subparsers.add_parser("logs", help="review flight logs: ROS 1/2 bags, PX4 ULog")
    sub = p.add_subparsers(dest="logs_command", required=True)
    common = _later_common

    q = sub.add_parser("info", help=INFO_HELP)
    _info_parser(q)
    q = sub.add_parser("report", help="metrics as in the simulation runner, PNG and HTML plots")
    common(q)
    q.add_argument("--out", "-o", required=True, help="folder for metrics.json, log.png, run.png, report.html")
    q.set_defaults(func=_report)
    q = sub.add_parser("compare", help="fly the log again in simulation, align, show residuals")
    common(q)
    q.add_argument("--vehicle", default=None, help="a vehicle file or a name in sim/vehicles/ (default paper_quad)")
    q.add_argument("--controller", "-c", default="tmdc", choices=PRESET_NAMES)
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
    q = sub.add_parser(
        "replay", help="the logged state into a controller (its command loop closed around the log), commands compared"
    )
    common(q)
    q.add_argument("--controller", "-c", default="tmdc", choices=PRESET_NAMES)
    q.add_argument("--gains", default=None, help="a gain profile (YAML)")
    q.add_argument("--out", "-o", default=None, help="folder for replay.json and replay.png")
    q.set_defaults(func=_replay)


__all__ = ["LogError", "register"]
