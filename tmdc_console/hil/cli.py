"""``tmdc-console hil ...``: fly through a MAVLink link, watch a link, run the test vehicle.

Subcommands: ``fly`` (a scenario through the link; dry run unless ``--arm``), ``watch`` (dry-run
status of a link, nothing is ever sent but heartbeats, pings and stream requests), ``kill``
(force-disarm now), ``vehicle`` (the PX4-style test vehicle), ``keygen`` (a signing key),
``profiles`` (list ``hil/*.yaml``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import secrets
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..jsonio import json_default

if TYPE_CHECKING:
    from ..access.rules import GuardPolicy
    from ..foxglove.address import StreamAddress
    from ..foxglove.stream import FoxgloveStream

LOGS_DIR = Path(__file__).resolve().parent.parent.parent / "logs"


class HilCliError(ValueError):
    """A user error in ``tmdc-console hil``: printed as one line, exit status 2."""


def _profile(args: argparse.Namespace, **overrides: Any) -> Any:
    if not (args.profile or args.link):
        raise HilCliError("give --link URL or --profile FILE")
    base = args.profile or args.link
    if args.profile and args.link:
        overrides["url"] = args.link
    from .profile import resolve_profile

    return resolve_profile(base, **overrides)


def _add_link(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link", default=None, help="link URL: udpin:/udpout:/tcp:/tcpin:HOST:PORT or /dev/ttyX[,BAUD]")
    p.add_argument("--profile", default=None, help="link profile (a file, or a name in hil/: udp_loopback, serial, ...)")


def _provenance(profile: Any, scenario: Any, preset: str, gains: Any, arm: bool, hil_sim: bool) -> dict[str, Any]:
    from .. import __version__
    from ..loop.headless import git_commit

    prof = profile.model_dump(mode="json")
    if prof.get("signing"):
        prof["signing"] = {"link_id": prof["signing"]["link_id"], "key": "<set>"}  # never the key itself
    return {
        "project": "tmdc-console",
        "version": __version__,
        "git_commit": git_commit(),
        "kind": "hil-sim" if hil_sim else "offboard",
        "dry_run": not arm,
        "profile": prof,
        "scenario": {"name": scenario.name, "file": scenario.source},
        "controller": preset,
        "gains": gains.nested(),
        "gains_changed": {k: v[1] for k, v in gains.diff().items()},
        "started": datetime.now().isoformat(timespec="seconds"),
    }


def _foxglove_rules(args: argparse.Namespace) -> tuple[StreamAddress, GuardPolicy] | None:
    """Where ``hil fly --foxglove`` streams and who may watch (None without the option), checked
    before anything connects. The console's rules: loopback unless told, a token beyond it."""
    if args.foxglove is None:
        return None
    from ..access.rules import GuardPolicy, is_loopback, new_token
    from ..foxglove.address import parse_address

    address = parse_address(args.foxglove)
    token = None if is_loopback(address.host) else new_token()
    return address, GuardPolicy.build(token, address.host, allowed_origins=args.allowed_origin)


def _foxglove(rules: tuple[StreamAddress, GuardPolicy] | None, recorder: Any) -> FoxgloveStream | None:
    """The live stream of ``recorder``'s flight, started and announced (None: not asked for). With
    a token, a ticket for viewers that cannot send a header is printed too: it lasts this run."""
    if rules is None:
        return None
    from ..access.credentials import Credentials
    from ..foxglove.address import viewer_url
    from ..foxglove.stream import FoxgloveStream, StreamError

    address, policy = rules
    credentials = Credentials(ticket_idle_s=math.inf)
    stream = FoxgloveStream(address, lambda: recorder.recorder, policy, credentials, name="TMDC Console hil fly")
    try:
        port = stream.start()
    except StreamError as exc:
        raise HilCliError(str(exc)) from None
    url = viewer_url(address, port, credentials.new_ticket() if policy.token else None)
    print(f"hil fly: Foxglove: open a Foxglove WebSocket connection to {url} (read-only)", file=sys.stderr)
    if policy.token:
        print(f"hil fly: listening on {address.host}: scripts send Authorization: Bearer {policy.token}", file=sys.stderr)
    return stream


def _fly(args: argparse.Namespace) -> int:
    from ..core import Gains
    from ..profiles import load_profile as load_gains
    from ..recording import Recorder
    from ..scenarios import load_scenario
    from ..vehicle import load_vehicle
    from .async_recorder import AsyncRecorder
    from .plant import MavlinkPlant
    from .session import HilSession
    from .world import HilWorld

    overrides: dict[str, Any] = {}
    if args.test_hooks:
        overrides["test_hooks"] = True
    prof = _profile(args, **overrides)
    if args.hil_sim and prof.hil is None:
        prof = prof.with_updates(hil={})
    fox_rules = _foxglove_rules(args)
    scenario = load_scenario(args.scenario)
    gains = load_gains(args.gains)[0] if args.gains else Gains()
    vehicle = load_vehicle(args.vehicle or (prof.hil.vehicle if args.hil_sim else "paper_quad"))
    out = Path(args.out) if args.out else LOGS_DIR / "hil" / f"{datetime.now():%Y%m%d-%H%M%S}-{scenario.name}"
    if (out / "recording").exists():
        raise HilCliError(f"{out / 'recording'} already exists: choose another --out folder")
    out.mkdir(parents=True, exist_ok=True)
    world = HilWorld(prof.hil) if args.hil_sim else None
    try:
        plant = MavlinkPlant(
            prof,
            dry_run=not args.arm,
            tlog=out / "session.tlog",
            would_send_tlog=None if args.arm else out / "would_send.tlog",
            world=world,
        )
    except BaseException:
        if world is not None:
            world.stop()
        raise
    # /tf follows the HIL world's ground truth; a vehicle on a link has none: its estimate
    info = _provenance(prof, scenario, args.controller, gains, args.arm, args.hil_sim)
    recorder = AsyncRecorder(Recorder(out / "recording", info, tf_from="truth" if args.hil_sim else "estimate"))
    recorder.model(0.0, vehicle)
    try:
        stream = _foxglove(fox_rules, recorder)
    except BaseException:
        recorder.close()
        plant.close()
        raise
    mode = "ARMED FLIGHT" if args.arm else "dry run (nothing is armed or sent)"
    print(f"hil fly: {scenario.name} over {prof.url} -- {mode}; recording to {out}", file=sys.stderr)
    session = HilSession(
        plant,
        scenario,
        args.controller,
        gains,
        arm=args.arm,
        recorder=recorder,
        duration=args.duration,
        log=lambda s: print(s, file=sys.stderr),
    )
    try:
        result = session.run(max_time=args.max_time)
    except KeyboardInterrupt:
        if args.arm:
            plant.set_mode("AUTO.LAND")  # stop streaming and let the vehicle land itself
            print("interrupted: AUTO.LAND requested, streaming stopped (tmdc-console hil kill cuts the motors)", file=sys.stderr)
        raise
    finally:
        try:
            recorder.close()
            plant.close()
        finally:
            if stream is not None:
                stream.stop()
    summary = result.summary()
    summary["status"] = result.status.as_dict()
    if result.world is not None:
        summary["world"] = result.world
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=json_default), encoding="utf-8")
    st = result.status
    print(
        f"ended: {result.reason}; state {st.state.value}; vehicle {st.vehicle_mode} {'armed' if st.vehicle_armed else 'disarmed'}"
    )
    if st.last_failsafe is not None:
        print(f"failsafe: {st.last_failsafe.kind}: {st.last_failsafe.reason}")
    if st.last_error:
        print(f"error: {st.last_error}")
    print(f"set points sent {st.setpoints_sent}, would send {st.would_send}, held {st.held}; latency {st.latency_ms}")
    for h in summary.get("hover", []):
        print(f"hover z* {h['z_target']:.2f} m: mean {h['z_mean']:.3f} m, RMSE {100 * h['z_rmse']:.1f} cm ({summary['source']})")
    for files in ("recording", "session.tlog", "would_send.tlog", "summary.json"):
        if (out / files).exists():
            print(f"{files:>16}: {out / files}")
    ok = result.reason in ("plan_done", "duration") or (not args.arm and result.reason == "max_time")
    return 0 if ok else 1


def _watch(args: argparse.Namespace) -> int:
    from .plant import MavlinkPlant

    plant = MavlinkPlant(_profile(args), dry_run=True)
    try:
        t_end = time.monotonic() + args.seconds
        while time.monotonic() < t_end:
            time.sleep(1.0)
            st = plant.status()
            est = plant.estimate()
            rates = " ".join(f"{k}:{v:.0f}" for k, v in sorted(st.rates_in.items()))
            rtt = f"{st.rtt_ms:.1f} ms" if st.rtt_ms is not None else "-"
            print(
                f"{st.time:6.1f} s {st.state.value:<10} {st.vehicle_mode or '-':<12} {'ARMED' if st.vehicle_armed else 'disarmed':<8} "
                f"z {est.p[2]:+.2f} m  rtt {rtt}  drop {st.dropped}  rej {sum(st.rejected.values())}  [{rates}]"
            )
    finally:
        plant.close()
    return 0


def _kill(args: argparse.Namespace) -> int:
    from .plant import MavlinkPlant

    plant = MavlinkPlant(_profile(args), dry_run=True)
    try:
        plant.kill()
        ok = plant.wait_until(lambda s: s.vehicle_seen and not s.vehicle_armed, args.timeout)
    finally:
        plant.close()
    print("vehicle disarmed" if ok else f"kill sent; no disarmed HEARTBEAT within {args.timeout:g} s")
    return 0 if ok else 1


def _keygen(args: argparse.Namespace) -> int:
    path = Path(args.path).expanduser()
    if path.exists():
        raise HilCliError(f"{path} exists: a key is never overwritten")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(32) + "\n")
    print(f"wrote a 32-byte MAVLink signing key (hex) to {path}; give the same key to the flight controller")
    return 0


def _profiles(args: argparse.Namespace) -> int:
    from .profile import HIL_DIR, ProfileError, load_profile

    for f in sorted(HIL_DIR.glob("*.yaml")):
        try:
            p = load_profile(f)
            print(f"{f.stem:<18} {p.url:<28} {p.description}")
        except ProfileError as exc:
            print(f"{f.stem:<18} INVALID: {exc}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``hil`` and its subcommands to the main CLI."""
    from ..core.preset_names import PRESET_NAMES
    from ..foxglove.address import add_option as add_foxglove_option

    hil = subparsers.add_parser("hil", help="hardware in the loop over MAVLink: fly, watch, kill, test vehicle")
    sub = hil.add_subparsers(dest="hil_command", required=True)
    hil.commands = sub  # the test vehicle adds `hil vehicle` here (tmdc_console.testvehicle.command)

    p = sub.add_parser("fly", help="fly a scenario through a MAVLink link (dry run unless --arm)")
    _add_link(p)
    p.add_argument("--arm", action="store_true", help="really arm and fly (default: dry run, nothing is armed or sent)")
    p.add_argument("--scenario", default="thl_open", help="scenario file or name in sim/scenarios/ (default thl_open)")
    p.add_argument("--controller", "-c", default="tmdc", choices=PRESET_NAMES)
    p.add_argument("--gains", default=None, help="gain profile (YAML) over the paper's defaults")
    p.add_argument("--out", "-o", default=None, help="session folder (default logs/hil/<time>-<scenario>)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many s (dry runs)")
    p.add_argument("--max-time", type=float, default=600.0, help="hard stop (s)")
    p.add_argument("--hil-sim", action="store_true", help="HIL simulation: this console's PyBullet world feeds the FC's sensors")
    p.add_argument("--test-hooks", action="store_true", help="allow the test vehicle's push hook (scenario push events)")
    p.add_argument(
        "--vehicle",
        default=None,
        help="vehicle file or name in sim/vehicles/ drawn in the recording's model (default: the HIL world's, else paper_quad)",
    )
    add_foxglove_option(p, "the flight")
    p.add_argument(
        "--allowed-origin",
        action="append",
        default=[],
        metavar="URL",
        help="with --foxglove: also accept browser pages from this origin (scheme://host[:port]), e.g. https://app.foxglove.dev",
    )
    p.set_defaults(func=_fly)

    p = sub.add_parser("watch", help="connect in dry run and print the link status once a second")
    _add_link(p)
    p.add_argument("--seconds", type=float, default=10.0)
    p.set_defaults(func=_watch)

    p = sub.add_parser("kill", help="force-disarm the vehicle now (motors stop, in the air too)")
    _add_link(p)
    p.add_argument("--timeout", type=float, default=3.0)
    p.set_defaults(func=_kill)

    p = sub.add_parser("keygen", help="write a new MAVLink 2 signing key file (hex)")
    p.add_argument("path")
    p.set_defaults(func=_keygen)

    p = sub.add_parser("profiles", help="list the link profiles in hil/")
    p.set_defaults(func=_profiles)
