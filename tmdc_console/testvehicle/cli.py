"""The test vehicle's command line: ``python -m tmdc_console.testvehicle`` and ``tmdc-console hil vehicle``."""

from __future__ import annotations

import argparse
import signal
from typing import Any

from ..hil import px4
from ..hil.profile import parse_peer
from .vehicle import TestVehicle


def _gcs_address(text: str) -> tuple[str, int]:
    try:
        return parse_peer(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser(prog: str = "python -m tmdc_console.testvehicle") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="A PX4-style MAVLink test vehicle (no hardware needed).")
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--link", required=True, help="link URL: udpin:/udpout:/tcp:/tcpin:HOST:PORT or /dev/ttyX")
    p.add_argument(
        "--mode", choices=("sim", "hil"), default="sim", help="sim: fly its own PyBullet vehicle; hil: run on HIL_SENSOR"
    )
    p.add_argument("--baud", type=int, default=921600)
    p.add_argument("--sysid", type=int, default=1)
    p.add_argument(
        "--vehicle", default="paper_quad", help="vehicle file (sim: what flies; hil: what the attitude loop is tuned for)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--signing-key", default=None, help="MAVLink 2 signing key file (unsigned frames are then refused)")
    p.add_argument("--offboard-timeout", type=float, default=px4.COM_OF_LOSS_T, help="COM_OF_LOSS_T (s)")
    p.add_argument("--loss-action", choices=("AUTO.LAND", "AUTO.LOITER", "DISARM"), default="AUTO.LAND")
    p.add_argument(
        "--gcs",
        type=_gcs_address,
        default=None,
        help="udpin: the one GCS address (IPv4:PORT) obeyed (default: the first that heartbeats)",
    )
    p.add_argument("--gcs-system", type=int, default=None, help="obey this GCS system id only (default: any at the GCS address)")
    p.add_argument(
        "--gcs-timeout", type=float, default=3.0, help="s of silence of a learnt GCS after which another may take over (disarmed)"
    )
    p.add_argument("--garbage-hz", type=float, default=0.0, help="test hook: random byte bursts per second on the link")


def run(args: argparse.Namespace) -> int:
    veh = TestVehicle(args)

    def _stop(*_: Any) -> None:
        veh.running = False

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    veh.run()
    return 0


def main(argv: list[str] | None = None) -> int:
    return run(build_parser().parse_args(argv))
