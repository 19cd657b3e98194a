"""The one exception type of log import and review."""

from __future__ import annotations

from pathlib import Path
from typing import Any


class LogError(ValueError):
    """A log file was refused: the message names the file and the problem, on one line."""

    def __init__(self, path: Path | str | None, problem: str) -> None:
        self.path = None if path is None else Path(path)
        self.problem = " ".join(str(problem).split())  # one line, whatever the library said
        super().__init__(f"{self.path}: {self.problem}" if self.path is not None else self.problem)

    def __reduce__(self) -> tuple[Any, ...]:  # it crosses from an import's child process
        return (type(self), (self.path, self.problem))
