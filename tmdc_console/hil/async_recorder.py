"""A recorder behind its own writer thread, for loops that must never wait for a disk write."""

from __future__ import annotations

import queue
import threading
from typing import Any

from ..recording import Recorder


class AsyncRecorder:
    """Runs a :class:`Recorder` in its own thread so the control loop never waits for a write
    (an MCAP chunk's compression takes tens of ms). Calls are queued in order; the recorder
    itself is only ever touched by that one thread, as it requires."""

    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="hil-recorder", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            name, args = item
            if self.error is None:
                try:
                    getattr(self.recorder, name)(*args)
                except BaseException as exc:  # noqa: BLE001 - reported by close()
                    self.error = exc

    def __getattr__(self, name: str) -> Any:
        if name not in ("truth", "estimate", "setpoint", "command", "imu", "event", "gains", "model"):
            raise AttributeError(name)
        return lambda *args: self._q.put((name, args))

    def close(self) -> None:
        self._q.put(None)
        self._thread.join()
        self.recorder.close()
        if self.error is not None:
            raise self.error
