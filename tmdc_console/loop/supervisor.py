"""A supervised loop thread: restarted when it dies, reported when it stops beating.

The console's control loop runs in one thread. Whatever a user, a scenario file or a bug does,
the console must keep answering and keep a way to stop the motors, so the loop runs under a
watchdog thread that

- restarts it when it ends by an exception (after calling ``on_death(exc)``, which puts the
  flight in a safe state), at most once per ``min_restart_interval`` s;
- calls ``on_stuck(seconds, stage)`` every ``period`` while the loop has not called
  :meth:`Supervisor.beat` for ``stuck_after`` s (a step that hangs), and ``on_recovered(seconds)``
  when it beats again.

The watchdog never touches the loop's objects itself: the callbacks decide what is safe to do
from another thread (the console's KILL path has its own lock for that).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

log = logging.getLogger(__name__)


class Supervisor:
    """Run ``target()`` in a thread named ``name`` until ``stopping`` is set, and watch it."""

    def __init__(
        self,
        target: Callable[[], None],
        stopping: threading.Event,
        *,
        name: str,
        on_death: Callable[[BaseException], None],
        on_stuck: Callable[[float, str], None],
        on_recovered: Callable[[float], None],
        stage: Callable[[], str] = lambda: "",
        stuck_after: float = 0.5,
        period: float = 0.05,
        min_restart_interval: float = 1.0,
    ) -> None:
        self._target = target
        self._stopping = stopping
        self.name = name
        self._on_death, self._on_stuck, self._on_recovered = on_death, on_stuck, on_recovered
        self._stage = stage
        self.stuck_after = stuck_after
        self.period = period
        self.min_restart_interval = min_restart_interval
        self.restarts = 0
        self.stuck_since: float | None = None  #: monotonic time of the last beat while stuck
        self._beat = time.monotonic()
        self._death: BaseException | None = None
        self._last_start = 0.0
        self._thread: threading.Thread | None = None
        self._watchdog: threading.Thread | None = None

    # ---- the loop's side ----------------------------------------------------------------------
    def beat(self) -> None:
        """The loop is alive and between two pieces of work (call at least every ``stuck_after``)."""
        self._beat = time.monotonic()

    @property
    def loop_thread(self) -> threading.Thread | None:
        return self._thread

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # ---- lifecycle ----------------------------------------------------------------------------
    def start(self) -> None:
        self._spawn()
        self._watchdog = threading.Thread(target=self._watch, name=f"{self.name}-supervisor", daemon=True)
        self._watchdog.start()

    def join(self, timeout: float) -> None:
        """Wait for both threads after ``stopping`` was set (a stuck loop may outlive it)."""
        end = time.monotonic() + timeout
        for th in (self._watchdog, self._thread):
            if th is not None:
                th.join(max(0.0, end - time.monotonic()))

    def _spawn(self) -> None:
        self._beat = self._last_start = time.monotonic()
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self._target()
        except BaseException as exc:  # the watchdog reports it and restarts the loop
            log.error("%s thread died", self.name, exc_info=exc)
            self._death = exc

    # ---- the watchdog -------------------------------------------------------------------------
    def _watch(self) -> None:
        while not self._stopping.wait(self.period):
            th = self._thread
            if th is not None and not th.is_alive():
                self._restart()
                continue
            age = time.monotonic() - self._beat
            if age >= self.stuck_after:
                self.stuck_since = self._beat
                self._call(self._on_stuck, age, self._stage())
            elif self.stuck_since is not None:
                stuck_for = self._beat - self.stuck_since
                self.stuck_since = None
                self._call(self._on_recovered, stuck_for)

    def _restart(self) -> None:
        exc = self._death or RuntimeError(f"the {self.name} thread ended on its own")
        self._death = None
        wait = self._last_start + self.min_restart_interval - time.monotonic()
        if wait > 0 and self._stopping.wait(wait):
            return
        if self._stopping.is_set():
            return
        self.restarts += 1
        self.stuck_since = None
        self._call(self._on_death, exc)
        self._spawn()

    def _call(self, fn: Callable[..., None], *args: object) -> None:
        try:
            fn(*args)
        except Exception:  # a broken callback must not take the watchdog down too
            log.exception("%s supervisor callback failed", self.name)
