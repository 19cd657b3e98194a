"""pybullet without the "pybullet build time: ..." line its C code prints at import.

pybullet 3.2.7 writes it to stderr (older builds to stdout), where it lands in the middle of
progress bars and error messages. Import ``pb`` from here and connect with
:func:`connect_direct`; both keep the C library's stdout and stderr quiet meanwhile.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def _quiet_fds() -> Iterator[None]:
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                try:
                    ctypes.CDLL(None).fflush(None)  # push C's buffered output into /dev/null
                except (OSError, AttributeError):  # pragma: no cover - non-glibc platforms
                    pass
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


with _quiet_fds():
    import pybullet as pb


def connect_direct() -> int:
    """A new DIRECT physics server, silently."""
    with _quiet_fds():
        return pb.connect(pb.DIRECT)


__all__ = ["connect_direct", "pb"]
