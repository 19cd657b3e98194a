"""Which local user is on the other end of a loopback TCP connection (Linux).

On a shared machine another user's process is a neighbour, not the console's user: on loopback
without a token the console answers only connections of its own user (and root). TCP has no
``SO_PEERCRED``, but on Linux the kernel lists every socket with its owner in
``/proc/net/tcp`` and ``/proc/net/tcp6``: a loopback connection appears twice, and the entry
whose local end is the client's address and whose remote end is the server's belongs to the
client's process. That is the kernel's word, which no client can forge; it is read per request
(about a hundred bytes a socket).
"""

from __future__ import annotations

import ipaddress
import os
import struct
from pathlib import Path

TABLES = (Path("/proc/net/tcp"), Path("/proc/net/tcp6"))


def available() -> bool:
    """Whether this system lists socket owners (Linux with /proc mounted)."""
    return TABLES[0].exists()


def _encode(host: str, port: int) -> tuple[str, str]:
    """``host:port`` as /proc/net/tcp (IPv4; "" for an IPv6 address) and /proc/net/tcp6 spell
    it: the address's 32-bit words as the kernel stores them (host byte order), then the port,
    in upper-case hex."""
    ip = ipaddress.ip_address(host.strip("[]"))
    v6 = ip if ip.version == 6 else ipaddress.IPv6Address(f"::ffff:{ip}")  # IPv4 on a dual-stack socket
    six = "".join(f"{w:08X}" for w in struct.unpack("=4I", v6.packed))
    four = f"{struct.unpack('=I', ip.packed)[0]:08X}:{port:04X}" if ip.version == 4 else ""
    return four, f"{six}:{port:04X}"


def peer_uid(client: tuple[str, int], server: tuple[str, int]) -> int | None:
    """The uid owning the client's end of the TCP connection ``client`` -> ``server``, or None
    when the kernel does not list it (not Linux, or the connection is gone)."""
    try:
        c4, c6 = _encode(*client)
        s4, s6 = _encode(*server)
    except ValueError:
        return None
    for table, (c, s) in zip(TABLES, ((c4, s4), (c6, s6)), strict=True):
        if not c:
            continue
        try:
            lines = table.read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if len(f) > 7 and f[1] == c and f[2] == s:
                return int(f[7])
    return None


def own_or_root(uid: int | None) -> bool:
    return uid is not None and uid in (os.getuid(), 0)
