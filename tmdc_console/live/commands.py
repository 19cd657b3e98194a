"""Work handed to the loop thread: every command runs there, between two controller ticks, so
nothing races the controller. A KILL cancels the commands sent before it."""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

T = TypeVar("T")


class CancelledByKill(ValueError):
    """A command sent before a KILL that had not run when the KILL came (answered 409)."""


@dataclass
class _Command(Generic[T]):
    fn: Callable[[T], Any]
    future: Future
    #: the KILL generation it was sent in: a KILL since cancels it
    generation: int


class CommandQueue(Generic[T]):
    """Commands ``fn(target)`` for the loop thread; ``wake`` is set on each, so a waiting loop
    drains at once (a slider applies on the very next tick)."""

    def __init__(self, wake: threading.Event) -> None:
        self._queue: queue.Queue[_Command[T]] = queue.Queue()
        self._wake = wake

    def put(self, fn: Callable[[T], Any], generation: int) -> Future:
        fut: Future = Future()
        self._queue.put(_Command(fn, fut, generation))
        self._wake.set()
        return fut

    def drain(self, target: T, generation: int, on_start: Callable[[], None], on_end: Callable[[], None]) -> None:
        """Loop thread: run every queued command on ``target``; one sent in an older KILL
        generation than ``generation`` is cancelled. A command's exception goes to its caller
        and the flight goes on -- except a BaseException (not an Exception), which is re-raised
        after it is reported: the loop dies and its supervisor restarts it."""
        while True:
            try:
                cmd = self._queue.get_nowait()
            except queue.Empty:
                return
            if cmd.generation != generation:
                cmd.future.set_exception(CancelledByKill("not applied: KILL was pressed after this command was sent"))
                continue
            on_start()
            try:
                result = cmd.fn(target)
            except BaseException as exc:
                cmd.future.set_exception(exc)
                if not isinstance(exc, Exception):
                    raise
            else:
                cmd.future.set_result(result)
            finally:
                on_end()
