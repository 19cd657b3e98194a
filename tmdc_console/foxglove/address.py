"""``--foxglove [HOST:]PORT``: where the live stream listens."""

from __future__ import annotations

import argparse
from typing import NamedTuple

from ..access.rules import split_host

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765  # the port Foxglove's "Foxglove WebSocket" connection offers first


class StreamAddress(NamedTuple):
    """A bind address and TCP port (0: any free port)."""

    host: str
    port: int

    def __str__(self) -> str:
        return f"[{self.host}]:{self.port}" if ":" in self.host else f"{self.host}:{self.port}"


def viewer_url(address: StreamAddress, port: int, ticket: str | None = None) -> str:
    """What a viewer connects to: ``ws://HOST:PORT`` (a wildcard bind shown as 127.0.0.1), with
    ``?ticket=`` when the stream needs a credential and the viewer cannot send a header."""
    host = "127.0.0.1" if address.host in ("0.0.0.0", "::") else address.host
    shown = f"[{host}]" if ":" in host else host
    return f"ws://{shown}:{port}" + (f"/?ticket={ticket}" if ticket else "")


def add_option(parser: argparse.ArgumentParser, what: str) -> None:
    """``--foxglove [HOST:]PORT`` on a command that streams ``what`` (for its help text)."""
    parser.add_argument(
        "--foxglove",
        nargs="?",
        const="",
        default=None,
        metavar="[HOST:]PORT",
        help=f"also stream {what} to Foxglove (Foxglove WebSocket protocol; the recording's topics and schemas; "
        f"read-only; default {DEFAULT_HOST}:{DEFAULT_PORT}; same Host/Origin/token rules as the console)",
    )


def parse_address(text: str) -> StreamAddress:
    """``"8765"``, ``"127.0.0.1:8765"``, ``"[::1]:8765"`` or ``""`` (the default) -> StreamAddress;
    ValueError naming what is wrong."""
    text = text.strip()
    if not text:
        return StreamAddress(DEFAULT_HOST, DEFAULT_PORT)
    if text.isdigit():
        host, port = DEFAULT_HOST, int(text)
    else:
        try:
            host, port_or_none = split_host(text)
        except ValueError:
            raise ValueError(f"--foxglove takes [HOST:]PORT, got {text!r}") from None
        if port_or_none is None or not host:
            raise ValueError(f"--foxglove takes [HOST:]PORT (a port is needed), got {text!r}")
        port = port_or_none
    if not 0 <= port <= 65535:
        raise ValueError(f"--foxglove: port {port} is not a TCP port (0-65535)")
    return StreamAddress(host, port)
