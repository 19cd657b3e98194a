"""KILL with no HTTP at all: a Unix socket served by a thread of its own in the console process
(``tmdc-console kill`` is its client), so no flood of connections, stuck event loop or full
request queue on the web side stands between the user and the motors.

The socket is ``kill-<port>.sock`` in a folder only its user can enter (``$XDG_RUNTIME_DIR/
tmdc-console``, else ``<tmp>/tmdc-console-<uid>``, mode 0700), itself mode 0600. The client
sends ``KILL`` and a newline; the console answers one JSON line, what ``POST /api/flight/kill``
answers.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import stat
import struct
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..jsonio import json_default

log = logging.getLogger(__name__)

REQUEST = b"KILL\n"
#: seconds a client has to send its request, and the client waits for the answer
TIMEOUT_S = 2.0
#: seconds between two looks at the stop flag while no client connects
POLL_S = 0.5


class KillSocketError(ValueError):
    """The kill socket cannot be served or reached; the message says why, for the user (a
    ValueError: the command line prints those as one line)."""


def runtime_dir() -> Path:
    """The per-user folder for the console's sockets (not created here)."""
    xdg = os.environ.get("XDG_RUNTIME_DIR")
    if xdg and os.path.isdir(xdg):
        return Path(xdg) / "tmdc-console"
    return Path(tempfile.gettempdir()) / f"tmdc-console-{os.getuid()}"


def kill_socket_path(port: int) -> Path:
    """Where the console serving HTTP on ``port`` listens for KILL."""
    return runtime_dir() / f"kill-{port}.sock"


def _private_dir(path: Path) -> None:
    """Create ``path`` mode 0700, or check an existing one is ours and private (in a shared
    /tmp, somebody else may have made it first to catch the socket)."""
    try:
        path.mkdir(mode=0o700, parents=False)
    except FileExistsError:
        pass
    st = os.lstat(path)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid():
        raise KillSocketError(f"{path} is not a folder of this user's")
    if stat.S_IMODE(st.st_mode) & 0o077:
        os.chmod(path, 0o700)


def _peer_uid(conn: socket.socket) -> int | None:
    """The connecting process's user (Linux), None where the system cannot say."""
    if not hasattr(socket, "SO_PEERCRED"):
        return None
    _, uid, _ = struct.unpack("3i", conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i")))
    return uid


class KillSocket:
    """Serves ``kill()`` (which returns the answer) on the kill socket of ``port``, from a
    daemon thread, between :meth:`start` and :meth:`stop`."""

    def __init__(self, port: int, kill: Callable[[], dict[str, Any]]) -> None:
        self.path = kill_socket_path(port)
        self._kill = kill
        self._sock: socket.socket | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Listen (raises KillSocketError saying why it cannot)."""
        try:
            _private_dir(self.path.parent)
            if self.path.exists() or self.path.is_symlink():
                if _answers(self.path):
                    raise KillSocketError(f"another console already listens on {self.path}")
                self.path.unlink()  # left by a console that did not stop cleanly
        except OSError as exc:
            raise KillSocketError(f"cannot use {self.path}: {exc}") from exc
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.bind(str(self.path))
            os.chmod(self.path, 0o600)  # the folder is private already; the socket too, in case it is not
            sock.listen(8)
        except OSError as exc:
            sock.close()
            raise KillSocketError(f"cannot listen on {self.path}: {exc}") from exc
        sock.settimeout(POLL_S)
        self._sock = sock
        self._thread = threading.Thread(target=self._serve, name="kill-socket", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2 * POLL_S + TIMEOUT_S)
        if self._sock is not None:
            self._sock.close()
            self._sock = None
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass

    def _serve(self) -> None:
        assert self._sock is not None
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                log.exception("kill socket: accept failed")
                continue
            # a thread per client: a KILL never waits behind a client that sends nothing
            threading.Thread(target=self._answer, args=(conn,), name="kill-socket-client", daemon=True).start()

    def _answer(self, conn: socket.socket) -> None:
        with conn:
            try:
                self._answer_one(conn)
            except OSError as exc:  # a client that went away: nothing to tell it
                log.warning("kill socket: %s", exc)

    def _answer_one(self, conn: socket.socket) -> None:
        conn.settimeout(TIMEOUT_S)
        uid = _peer_uid(conn)
        if uid is not None and uid not in (os.getuid(), 0):
            conn.sendall(_line({"error": "not this console's user"}))
            return
        request = _read_line(conn)
        if request != REQUEST:
            conn.sendall(_line({"error": f"send {REQUEST!r}"}))
            return
        try:
            answer = self._kill()
        except Exception as exc:  # the user must hear that KILL failed, and why
            log.exception("KILL over the kill socket failed")
            answer = {"error": f"{type(exc).__name__}: {exc}"}
        conn.sendall(_line(answer))


def _line(obj: dict[str, Any]) -> bytes:
    return json.dumps(obj, default=json_default).encode() + b"\n"


def _read_line(conn: socket.socket, limit: int = 256) -> bytes:
    data = b""
    while not data.endswith(b"\n") and len(data) < limit:
        chunk = conn.recv(limit - len(data))
        if not chunk:
            break
        data += chunk
    return data


def _answers(path: Path) -> bool:
    """Something listens on ``path`` (connects without sending anything)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(TIMEOUT_S)
        try:
            s.connect(str(path))
        except OSError:
            return False
    return True


def send_kill(port: int) -> dict[str, Any]:
    """The client: KILL the console serving ``port``; returns its answer."""
    path = kill_socket_path(port)
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(TIMEOUT_S)
        try:
            s.connect(str(path))
        except (FileNotFoundError, ConnectionRefusedError):
            raise KillSocketError(f"no console is running on port {port} (nothing listens on {path})") from None
        except PermissionError:
            raise KillSocketError(f"{path} belongs to another user") from None
        except OSError as exc:
            raise KillSocketError(f"cannot reach {path}: {exc}") from None
        try:
            s.sendall(REQUEST)
            reply = _read_line(s, limit=1 << 20)
        except TimeoutError:
            raise KillSocketError(f"the console on port {port} did not answer within {TIMEOUT_S:.0f} s") from None
    try:
        return json.loads(reply)
    except ValueError:
        raise KillSocketError(f"the console on port {port} answered {reply[:80]!r}") from None
