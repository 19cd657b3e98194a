"""Link URLs: parsing and the serial-device rule (no sockets, no pymavlink).

URLs: ``udpin:HOST:PORT`` (bind), ``udpout:HOST:PORT`` (send to), ``udp:`` = udpin,
``tcp:HOST:PORT`` (client), ``tcpin:HOST:PORT`` (server, one client), serial: a device path
(``/dev/ttyX``, a ``/dev/serial/by-id/`` or pty link), ``/dev/ttyX,BAUD`` or
``serial:/dev/ttyX[:BAUD]``. A serial path must resolve (``os.path.realpath``) to a serial
port's character device under ``/dev`` (a tty, a pty, RFCOMM): nothing else is ever opened
(:func:`serial_device`).
"""

from __future__ import annotations

import ipaddress
import os
import re
import stat
from dataclasses import dataclass

#: the one answer for a serial path that is not a character device under /dev: it names no
#: path and does not say whether anything exists there
NOT_SERIAL = (
    "a serial link must name a character device under /dev (a tty such as /dev/ttyACM0, a /dev/serial/by-id/ link, or a pty)"
)
_HOST_LABEL = re.compile(r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)")


class LinkError(ValueError):
    """A link URL is malformed or the link cannot be opened."""


@dataclass(frozen=True)
class LinkUrl:
    """A parsed link URL. kind: udpin, udpout, tcp, tcpin or serial."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int | None = None

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.device},{self.baud}" if self.baud else self.device
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str) -> LinkUrl:
    """Parse a link URL (see the module docstring); raises :class:`LinkError`."""
    text = str(url).strip()
    if text.startswith("serial:"):
        dev, _, baud = text[len("serial:") :].partition(",")
        if not baud and dev.count(":") == 1 and not dev.upper().startswith("COM"):
            dev, _, baud = dev.partition(":")  # serial:/dev/ttyACM0:921600
        return _serial(dev, baud, url)
    if text.startswith("/") or text.upper().startswith("COM"):  # /dev/ttyACM0, a pty link, COM3
        dev, _, baud = text.partition(",")
        return _serial(dev, baud, url)
    kind, sep, rest = text.partition(":")
    kind = kind.lower()
    if not sep or kind not in ("udpin", "udpout", "udp", "tcp", "tcpin"):
        raise LinkError(f"link URL {short(url)}: expected udpin:/udpout:/tcp:/tcpin:HOST:PORT or a serial device path (/dev/...)")
    host, sep, port = rest.rpartition(":")
    if not sep or not host:
        raise LinkError(f"link URL {short(url)}: expected {kind}:HOST:PORT")
    if not valid_host(host):
        raise LinkError(f"link URL {short(url)}: {short(host)} is not an IPv4 address or a host name")
    if not (port.isascii() and port.isdigit() and len(port) <= 5 and int(port) <= 65535):
        raise LinkError(f"link URL {short(url)}: port {short(port)} is not a number 0..65535")
    return LinkUrl("udpin" if kind == "udp" else kind, host, int(port))


def short(text: str, n: int = 40) -> str:
    """``text`` quoted, cut to ``n`` characters (an error message never repeats 256 of them)."""
    t = str(text)
    return repr(t if len(t) <= n else t[:n] + "...")


def valid_host(host: str) -> bool:
    """An IPv4 address or a host name (RFC 1123: labels of letters, digits and '-', <= 253 chars)."""
    try:
        ipaddress.IPv4Address(host)
        return True
    except ValueError:
        pass
    if not host.isascii() or len(host) > 253 or host.replace(".", "").isdigit():
        return False
    return all(_HOST_LABEL.fullmatch(label) for label in host.removesuffix(".").split("."))


#: what a serial port is called once its links are resolved: a tty (ttyS, ttyUSB, ttyACM, ttyAMA,
#: ttyTHS, ...), a pseudo-terminal (socat, a simulator's pty) or a Bluetooth RFCOMM port. Other
#: character devices are not ports, and opening some does something (a watchdog arms a reset).
SERIAL_NAMES = re.compile(r"/dev/(tty[A-Za-z0-9_.-]*|pts/[0-9]+|rfcomm[0-9]+)")


def serial_device(dev: str) -> str:
    """The device a serial link ``dev`` may open: its ``os.path.realpath``, which must be a
    serial port's character device under /dev (:data:`SERIAL_NAMES`). Raises
    :class:`LinkError` (:data:`NOT_SERIAL`) otherwise."""
    if os.name == "nt":  # COM3: no /dev to check against
        return dev
    try:
        real = os.path.realpath(dev)
        ok = SERIAL_NAMES.fullmatch(real) is not None and stat.S_ISCHR(os.stat(real).st_mode)
    except (OSError, ValueError):  # a name too long, a NUL byte, a loop of links, nothing there
        ok = False
    if not ok:
        raise LinkError(NOT_SERIAL)
    return real


def _serial(dev: str, baud: str, url: str) -> LinkUrl:
    if not dev:
        raise LinkError(f"link URL {short(url)}: no serial device")
    if baud:
        if not (baud.isascii() and baud.isdigit() and len(baud) <= 8 and int(baud) > 0):
            raise LinkError(f"link URL {short(url)}: baud {short(baud)} is not a number")
        return LinkUrl("serial", device=dev, baud=int(baud))
    return LinkUrl("serial", device=dev)
