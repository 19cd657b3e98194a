"""``tmdc-console serve``: the web console."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .core.preset_names import PRESET_NAMES
from .foxglove.address import add_option as add_foxglove_option

DEFAULT_PORT = 8000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="the web tuning console (browser UI + REST API) on the simulated vehicle")
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on (default 127.0.0.1; anything else requires the printed access token)",
    )
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT})")
    p.add_argument("--vehicle", default="paper_quad", help="vehicle file or name in sim/vehicles/")
    p.add_argument("--controller", "-c", default="tmdc", choices=PRESET_NAMES)
    p.add_argument("--gains", default=None, help="a gain profile to start from")
    p.add_argument("--speed", type=float, default=1.0, choices=(0.25, 0.5, 1.0, 2.0, 4.0), help="wall-clock pacing (default x1)")
    p.add_argument("--workspace", default="open", choices=("open", "constrained"))
    p.add_argument("--no-record", action="store_true", help="do not record the session to logs/")
    p.add_argument(
        "--plant",
        default="sim",
        choices=("sim", "mavlink"),
        help="the simulated vehicle (default) or a vehicle on a MAVLink link",
    )
    p.add_argument(
        "--link",
        default=None,
        help="with --plant mavlink: a link URL (udpin:0.0.0.0:14540, tcp:HOST:PORT, /dev/ttyACM0,921600) or a profile in hil/; always starts in dry run",
    )
    p.add_argument(
        "--allowed-host",
        action="append",
        default=[],
        metavar="NAME",
        help="also answer requests for this Host name (without a token only loopback names are answered: DNS rebinding)",
    )
    p.add_argument(
        "--allowed-origin",
        action="append",
        default=[],
        metavar="URL",
        help="also accept browser requests and websockets from this origin (scheme://host[:port]); others are refused",
    )
    add_foxglove_option(p, "the live flight")
    p.add_argument("--logs-dir", default=None, help="where sessions are recorded (default: logs/)")
    p.add_argument(
        "--profiles-dir",
        default=None,
        help="where the console saves your gain profiles (default: ~/.local/share/tmdc-console/profiles; the shipped ones in sim/profiles/ stay read-only)",
    )
    p.set_defaults(func=serve)

    p = sub.add_parser("kill", help="motors off now, on the console running on this machine (its local socket: no HTTP)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"the console's HTTP port (default {DEFAULT_PORT})")
    p.set_defaults(func=kill)


def kill(args: argparse.Namespace) -> int:
    """``tmdc-console kill``: KILL over the console's Unix socket; exit 0 once the motors are off."""
    from .server.kill_socket import KillSocketError, send_kill

    answer = send_kill(args.port)
    if "error" in answer:
        raise KillSocketError(f"KILL failed: {answer['error']}")
    killed = answer.get("killed") or {}
    print(f"motors {answer.get('motors')}: {killed.get('reason', 'KILL')} at t = {killed.get('t', float('nan')):.2f} s")
    if killed.get("error"):  # a link whose forced disarm could not be sent
        print(f"  but: {killed['error']}", file=sys.stderr)
        return 1
    return 0


def serve(args: argparse.Namespace) -> int:
    print("TMDC Console: starting (the URL follows once it answers) ...", flush=True)
    import uvicorn

    from .access.rules import GuardPolicy, is_loopback, new_token
    from .assembly import ConsoleConfig, create_app
    from .foxglove.address import parse_address, viewer_url
    from .profiles import load_profile
    from .server.connection_gate import ConnectionGate, gated_http_protocol
    from .server.fd_limit import raise_fd_limit
    from .server.kill_socket import KillSocket, KillSocketError
    from .server.kill_switch import kill_now
    from .vehicle import load_vehicle

    nofile = raise_fd_limit()  # every connection is a file descriptor: the usual 1,024 is few

    load_vehicle(args.vehicle)  # fail fast, with the file's own message
    if args.plant == "mavlink" and not args.link:
        raise ValueError("--plant mavlink needs --link URL (or a profile name in hil/)")
    if args.link and args.plant != "mavlink":
        raise ValueError("--link is for --plant mavlink")
    gains = load_profile(args.gains)[0] if args.gains else None
    GuardPolicy.build(None, args.host, args.allowed_host, args.allowed_origin)  # fail fast on a bad entry
    foxglove = parse_address(args.foxglove) if args.foxglove is not None else None
    if foxglove is not None and args.no_record:
        raise ValueError("--foxglove streams what the recorder writes: it cannot go with --no-record")
    local = is_loopback(args.host) and (foxglove is None or is_loopback(foxglove.host))
    token = None if local else new_token()
    cfg = ConsoleConfig(
        vehicle=args.vehicle,
        preset=args.controller,
        gains=gains,
        speed=args.speed,
        workspace=args.workspace,
        record=not args.no_record,
        token=token,
        host=args.host,
        allowed_hosts=tuple(args.allowed_host),
        allowed_origins=tuple(args.allowed_origin),
        foxglove=foxglove,
    )
    cfg.link = args.link
    if args.logs_dir:
        cfg.logs_dir = Path(args.logs_dir)
    if args.profiles_dir:
        cfg.profiles_dir = Path(args.profiles_dir)
    app = create_app(cfg)
    shown = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    # the token rides in the fragment, which a browser sends nowhere (the page keeps it per origin)
    url = f"http://{shown}:{args.port}/" + (f"#token={token}" if token else "")

    def announce() -> None:
        print(f"TMDC Console: open {url}", flush=True)
        if token:
            print(f"  listening on {args.host}: every request needs the token above (Authorization: Bearer {token})", flush=True)
        fox = app.state.foxglove
        if fox is not None:
            print(
                f"  Foxglove: open a Foxglove WebSocket connection to {viewer_url(fox.address, fox.port)} (read-only)", flush=True
            )
        if args.link:
            print(
                f"  flying the vehicle on {args.link} in DRY RUN: nothing is sent or armed until you say so in the Link tab",
                flush=True,
            )
        print("  REST API and its schema: /docs    stop: Ctrl-C", flush=True)
        sys.stdout.flush()

    kill_switch = KillSocket(args.port, lambda: kill_now(app.state.session, "KILL from tmdc-console kill"))

    class Server(uvicorn.Server):
        """uvicorn, saying where the console is once it accepts connections -- not before --
        with the kill socket served from then until it has stopped."""

        async def startup(self, sockets=None) -> None:  # noqa: ANN001
            await super().startup(sockets)
            if self.started and not self.should_exit:
                try:
                    kill_switch.start()
                    note = f"  kill switch: tmdc-console kill --port {args.port} (no HTTP: socket {kill_switch.path})"
                except KillSocketError as exc:
                    note = f"  no kill switch besides the page and the API: {exc}"
                announce()
                print(note, flush=True)

        async def shutdown(self, sockets=None) -> None:  # noqa: ANN001
            try:
                await super().shutdown(sockets)
            finally:
                kill_switch.stop()

    config = uvicorn.Config(
        app,
        host=args.host,
        port=args.port,
        log_level="warning",
        ws_max_size=64 * 1024 * 1024,
        ws_per_message_deflate=False,
        http=gated_http_protocol(ConnectionGate.for_fd_limit(nofile)),  # slow clients never starve KILL
    )
    Server(config).run()
    return 0
