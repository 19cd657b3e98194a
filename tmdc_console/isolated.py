"""Run one function in a child process under memory and time limits: what a file holds costs
the child, never the console.

The child comes from a fork server (a clean process started once, which preloads the function's
module), not from the console's own threads. It caps its address space (``RLIMIT_AS``) before
calling the function; the parent waits for the answer without holding the GIL and kills the
child at the wall-clock deadline. A child that fails, dies or overruns gives a
:class:`ChildFailed` that names the file and the limit; the function's own exceptions come back
as they were raised.
"""

from __future__ import annotations

import multiprocessing as mp
import resource
import signal
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any, TypeVar

T = TypeVar("T")
MIB = 1024 * 1024


@dataclass(frozen=True)
class ChildLimits:
    """What a child may use: address space (bytes, ``RLIMIT_AS``: numpy and the readers' own
    mappings count too) and wall-clock time (s, from the start of the child to its answer)."""

    memory_bytes: int = 3072 * MIB
    wall_s: float = 300.0

    def memory_text(self) -> str:
        return f"{self.memory_bytes / MIB:,.0f} MiB"


class ChildFailed(ValueError):
    """The child gave no answer: it ran out of memory, died, or overran its time. ``what`` names
    the file it was reading; ``problem`` says what happened, with the limit."""

    def __init__(self, what: str, problem: str) -> None:
        self.what, self.problem = what, problem
        super().__init__(f"{what}: {problem}")

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self), (self.what, self.problem))


_contexts: dict[str, Any] = {}


def _context(module: str) -> Any:
    """The fork-server context (spawn where there is none); the first caller's module is preloaded."""
    method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
    ctx = _contexts.get(method)
    if ctx is None:
        ctx = _contexts[method] = mp.get_context(method)
        if method == "forkserver":
            ctx.set_forkserver_preload([module])
    return ctx


def run_isolated(fn: Callable[..., T], *args: Any, what: str, limits: ChildLimits | None = None) -> T:
    """``fn(*args)`` in a child process under ``limits`` (see the module doc). ``fn`` and its
    arguments and result must pickle (``fn`` a module-level function); ``what``: the file it
    reads, for the messages."""
    limits = limits or ChildLimits()
    ctx = _context(fn.__module__)
    receiver, sender = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_child, args=(sender, fn, args, what, limits), name=f"isolated: {what}", daemon=True)
    child.start()
    sender.close()
    try:
        if not receiver.poll(limits.wall_s):
            raise ChildFailed(what, f"not read within the {limits.wall_s:g} s time limit; its reader was stopped")
        try:
            status, value = receiver.recv()
        except EOFError:
            child.join(5.0)
            raise ChildFailed(
                what, f"its reader died ({_exit_text(child.exitcode)}) under the {limits.memory_text()} memory limit"
            ) from None
    finally:
        if child.is_alive():
            child.kill()
        child.join()
        receiver.close()
    if status == "ok":
        return value
    raise value


def _exit_text(code: int | None) -> str:
    if code is None:
        return "no exit status"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def _child(out: Connection, fn: Callable[..., Any], args: tuple[Any, ...], what: str, limits: ChildLimits) -> None:
    """In the child: cap the address space, call ``fn``, send ("ok", result) or ("error", exc)."""
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = limits.memory_bytes if hard == resource.RLIM_INFINITY else min(limits.memory_bytes, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        answer: tuple[str, Any] = ("ok", fn(*args))
    except MemoryError:
        answer = ("error", ChildFailed(what, f"needs more than the {limits.memory_text()} memory limit to read"))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent
        answer = ("error", exc)
    try:
        out.send(answer)
    except MemoryError:
        out.send(("error", ChildFailed(what, f"its result is larger than the {limits.memory_text()} memory limit allows")))
    except Exception as exc:  # noqa: BLE001 - an exception or result that does not pickle: the parent must hear of it
        out.send(("error", ChildFailed(what, f"{type(exc).__name__}: {exc}")))
    finally:
        out.close()
