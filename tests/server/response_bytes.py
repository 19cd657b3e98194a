"""Every JSON route called in a fixed order on a deterministic console (no recording, paused,
fixed seed, stepped by hand): what the bodies must stay, byte for byte.

``python -m tests.server.response_bytes`` writes the bodies to ``data/response_bytes.json``;
``test_response_bytes`` calls the same sequence and compares. Values that cannot repeat (wall
clocks, loop cycle counts, the temporary folder, tickets) are masked in both, in place, so the
rest of each body -- keys, their order, numbers as written, nulls -- is compared as bytes.

:class:`Capture` also checks each response against the serialisation of the handler's own
return value as an untyped ``dict``/``list`` (Pydantic's ``dump_json`` of ``Any``, which is
what FastAPI did with the ``dict[str, Any]`` annotations): a typed response model must not
coerce, reorder, add or drop anything.
"""

from __future__ import annotations

import copy
import json
import re
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import fastapi.routing
from fastapi.testclient import TestClient
from pydantic import BaseModel, TypeAdapter

DATA = Path(__file__).parent / "data" / "response_bytes.json"

#: keys whose values differ from run to run (wall clocks, counters of loop passes, random tickets)
VOLATILE = (
    "wall",
    "requested_wall",
    "received_wall",
    "applied_tick_wall",
    "cycles",
    "pacing_error_ms_median",
    "pacing_error_ms_p95",
    "ticket",
    "viser",
    "recordings",
    "kept",
    "flight_started",
    "elapsed_s",
    "mtime",
    "size_mb",
)
_VALUE = r'(?:null|true|false|-?[0-9][0-9.eE+-]*|"(?:[^"\\]|\\.)*")'
_MASK = re.compile(rf'"({"|".join(VOLATILE)})":{_VALUE}')


_CLOCK = re.compile(r"[0-9]{4}-[0-9]{2}-[0-9]{2}[ T][0-9]{2}:[0-9]{2}:[0-9]{2}")
#: what the loop's supervisor says after a stall of the machine (a busy CI host), not of the code
_LOOP_NOTE = re.compile(r'"note":"control loop (?:[^"\\]|\\.)*"')
REPO = str(Path(__file__).resolve().parents[2])


def mask(body: str, root: str) -> str:
    """``body`` with the volatile values and wall-clock times replaced, the temporary folder
    named ``<root>`` and the checkout ``<repo>``."""
    body = body.replace(root, "<root>").replace(REPO, "<repo>")
    body = _LOOP_NOTE.sub('"note":""', body)
    return _CLOCK.sub("<clock>", _MASK.sub(r'"\1":"<masked>"', body))


@dataclass
class Call:
    method: str
    path: str
    body: Any = None
    #: seconds of plant time to advance (paused) before the call
    step: float = 0.0
    #: the body races the loop (a status read while a single step runs): its status code and
    #: its typed serialisation are checked, not its bytes against the recording
    racy: bool = False
    #: a raw request body (a file's bytes: a path under the checkout), sent instead of JSON
    content: str | None = None


def calls() -> list[Call]:
    """The sequence: every JSON route, in an order where each one has something to show."""
    return [
        Call("POST", "/api/session/pause"),
        Call("POST", "/api/session/reset", {"seed": 1}),
        Call("GET", "/api/session"),
        Call("GET", "/api/vehicles"),
        Call("GET", "/api/scenarios"),
        Call("GET", "/api/link/profiles"),
        Call("GET", "/api/gains"),
        Call("GET", "/api/gains/schema"),
        Call("PATCH", "/api/gains", {"tmaf": {"alpha_z": 0.7}, "pid_v.kp_z": 1.6}),
        Call("PUT", "/api/gains/tmaf.beta_z", {"value": 0.03}),
        Call("POST", "/api/gains/undo"),
        Call("POST", "/api/gains/profiles/save", {"name": "mine"}),
        Call("GET", "/api/gains/profiles"),
        Call("POST", "/api/gains/reset", ["tmaf.alpha_z"]),
        Call("GET", "/api/gains/profiles/mine/diff"),
        Call("POST", "/api/gains/profiles/load", {"name": "mine"}),
        Call("POST", "/api/gains/reset"),
        Call("PUT", "/api/flight/preset", {"preset": "tmaf-gt"}),
        Call("PUT", "/api/flight/preset", {"preset": "tmdc"}),
        Call("POST", "/api/flight/arm", {}),
        Call("POST", "/api/flight/takeoff", {"z": 0.5}),
        Call("GET", "/api/session", step=4.0),
        Call("PUT", "/api/flight/setpoint", {"axis": "x", "mode": "position", "value": 0.2}),
        Call("PUT", "/api/flight/setpoint", {"axis": "y", "mode": "velocity", "value": 0}),
        Call("PUT", "/api/flight/yaw", {"yaw": 0.3}),
        Call("POST", "/api/flight/hover", step=1.0),
        Call("POST", "/api/scenario/events", {"kind": "push", "params": {"force": [0, 0, -10], "duration": 0.2}}, step=2.0),
        Call("POST", "/api/scenario/events", {"kind": "grasp", "params": {"mass": 0.3, "where": "centre"}}, step=2.0),
        Call("GET", "/api/scenario/events", step=3.0),
        Call("GET", "/api/metrics"),
        Call("POST", "/api/tuning/step", {"axis": "z", "size": 0.2}),
        Call("GET", "/api/metrics", step=7.0),
        Call("GET", "/api/telemetry?since=0&limit=3"),
        Call("GET", "/api/references"),
        Call("POST", "/api/references", {"name": "first"}),
        Call("PUT", "/api/references/align", {"align": "last event", "offset": 0.5}),
        Call("GET", "/api/references/ab"),
        Call("PUT", "/api/references/active", {"name": None}),
        Call("PUT", "/api/references/active", {"name": "first"}),
        Call("DELETE", "/api/references/first"),
        Call("GET", "/api/recordings"),
        Call("GET", "/api/sweeps"),
        Call("GET", "/api/sweeps/specs"),
        Call("GET", "/api/sweeps/jobs"),
        Call("POST", "/api/logs/upload?name=small.ulg", content="logs/fixtures/real-logs/pyulog_sample_log_small.ulg"),
        Call("POST", "/api/logs/overlay", {"path": "flight", "offset": 2.5}),
        Call("GET", "/api/logs/overlay"),
        Call("PUT", "/api/logs/overlay/offset", {"offset": -1}),
        Call("GET", "/api/references/ab"),
        Call("POST", "/api/flight/land", step=1.0),
        Call("POST", "/api/flight/kill", step=0.5),
        Call("POST", "/api/flight/disarm"),
        Call("GET", "/api/session"),
        Call("PUT", "/api/link", {"link": None}),
        Call("PUT", "/api/session/speed", {"speed": 2}),
        Call("PUT", "/api/session/speed", {"speed": 0.5}),
        Call("PUT", "/api/session/vehicle", {"name": "paper_quad_bare"}),
        Call("POST", "/api/session/reset", {"scenario": "hover_gripper", "seed": 2}),
        Call("POST", "/api/session/step", {"seconds": 0.5}, racy=True),
        Call("GET", "/api/session", step=1.0),
        Call("POST", "/api/session/ticket"),
    ]


def advance(client: TestClient, seconds: float) -> None:
    """Plant time ``seconds`` on while paused, then wait until it stands still again."""
    if seconds <= 0:
        return
    t0 = settled(client)
    assert client.post("/api/session/step", json={"seconds": seconds}).status_code == 200
    end = time.monotonic() + 60
    while time.monotonic() < end:
        if client.get("/api/session").json()["t"] >= t0 + seconds - 1e-6:
            settled(client)  # the status is refreshed at 10 Hz while stepping: wait for the last tick's
            return
        time.sleep(0.02)
    raise AssertionError(f"the paused session did not advance {seconds} s")


def settled(client: TestClient) -> float:
    """The plant time once it has stood still for 0.2 s (a single step asked for earlier is over)."""
    t = client.get("/api/session").json()["t"]
    end = time.monotonic() + 60
    while time.monotonic() < end:
        time.sleep(0.2)
        now = client.get("/api/session").json()["t"]
        if now == t:
            return t
        t = now
    raise AssertionError("the paused session did not stand still")


def prepare(logs: Path) -> None:
    """A flight log to overlay: a headless flight in the logs folder."""
    from tmdc_console.loop.headless import run_headless

    if not (logs / "flight").exists():
        run_headless("hover_gripper", out=logs / "flight", plots=False)


def run(client: TestClient, root: Path) -> list[dict[str, Any]]:
    """Call the sequence; the status code and masked body of each call."""
    out = []
    for c in calls():
        advance(client, c.step)
        kwargs = {} if c.body is None else {"json": c.body}
        if c.content is not None:
            kwargs = {"content": (Path(REPO) / c.content).read_bytes()}
        r = client.request(c.method, c.path, **kwargs)
        body = "<racy>" if c.racy else mask(r.text, str(root))
        out.append({"call": f"{c.method} {c.path}", "status": r.status_code, "body": body})
    return out


@dataclass
class Capture:
    """Each response FastAPI serialised, beside the untyped serialisation of the same value."""

    seen: list[tuple[str, bytes, bytes]] = field(default_factory=list)
    #: keys a response carried that its model does not declare (where, key)
    undeclared: list[tuple[str, str]] = field(default_factory=list)

    def mismatches(self) -> list[tuple[str, bytes, bytes]]:
        return [(what, got, want) for what, got, want in self.seen if got != want]


_ANY = TypeAdapter(Any)


def undeclared(value: Any, at: str = "") -> Iterator[str]:
    """The dotted paths of the keys in ``value`` that no model declares."""
    if isinstance(value, BaseModel):
        for key in value.model_extra or {}:
            yield f"{at}{key}"
        for name in type(value).model_fields:
            yield from undeclared(getattr(value, name), f"{at}{name}.")
    elif isinstance(value, list | tuple):
        for item in value:
            yield from undeclared(item, f"{at}[].")
    elif isinstance(value, dict):
        for item in value.values():
            yield from undeclared(item, f"{at}*.")


@contextmanager
def capture() -> Iterator[Capture]:
    """Wrap FastAPI's response serialisation for the duration: the handler's value is copied
    first (the loop thread may touch a dict meanwhile), then serialised both ways."""
    cap = Capture()
    original: Callable[..., Any] = fastapi.routing.serialize_response

    async def wrapped(*, field: Any = None, response_content: Any, **kwargs: Any) -> Any:
        if field is None or isinstance(response_content, BaseModel):  # untyped, or a model already
            return await original(field=field, response_content=response_content, **kwargs)
        value = copy.deepcopy(response_content)
        content = await original(field=field, response_content=value, **kwargs)
        got = content if isinstance(content, bytes) else json.dumps(content).encode()
        where = str(kwargs.get("endpoint_ctx") or field)
        cap.seen.append((where, got, _ANY.dump_json(value)))
        validated, _ = field.validate(value, {}, loc=("response",))
        cap.undeclared += [(where, key) for key in undeclared(validated)]
        return content

    fastapi.routing.serialize_response = wrapped
    try:
        yield cap
    finally:
        fastapi.routing.serialize_response = original


@contextmanager
def always_paused() -> Iterator[None]:
    """The session starts paused, and a reset (which resumes) leaves it paused: time moves by
    the sequence's single steps only, so every run sees the same flight."""
    from tmdc_console.live.session import Session

    start, reset = Session.start, Session.reset

    def paused_start(self: Session) -> None:
        self.pause(True)  # before the loop starts: nothing else touches the session yet
        start(self)

    def paused_reset(self: Session, *args: Any, **kwargs: Any) -> None:
        reset(self, *args, **kwargs)
        self.pause(True)  # on the loop thread, inside the reset's command: no tick in between

    Session.start, Session.reset = paused_start, paused_reset  # type: ignore[method-assign]
    try:
        yield
    finally:
        Session.start, Session.reset = start, reset  # type: ignore[method-assign]


@contextmanager
def console(root: Path) -> Iterator[TestClient]:
    from tests.server.clients import local_client
    from tmdc_console.assembly import ConsoleConfig, create_app

    logs = root / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    prepare(logs)
    cfg = ConsoleConfig(speed=4.0, logs_dir=logs, profiles_dir=root / "profiles", ui=False, record=False)
    with always_paused(), local_client(create_app(cfg)) as c:
        yield c


def main() -> None:
    import tempfile

    with tempfile.TemporaryDirectory(prefix="tmdc-bytes-") as tmp, capture() as cap, console(Path(tmp)) as client:
        got = run(client, Path(tmp))
    bad = cap.mismatches()
    if bad:
        sys.exit(f"{len(bad)} responses differ from their untyped serialisation: {bad[:3]}")
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(got, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    print(f"{len(got)} calls, {len(cap.seen)} serialised, written to {DATA}")


if __name__ == "__main__":
    main()
