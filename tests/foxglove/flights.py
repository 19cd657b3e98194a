"""A recorded flight streamed live, and a client speaking ``foxglove.websocket.v1`` to watch it."""

from __future__ import annotations

import asyncio
import json
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import websockets
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tmdc_console.access.credentials import Credentials
from tmdc_console.access.rules import GuardPolicy
from tmdc_console.foxglove.address import StreamAddress
from tmdc_console.foxglove.stream import FoxgloveStream
from tmdc_console.loop.runner import SimRun
from tmdc_console.recording import Recorder
from tmdc_console.scenarios import scenario_from_mapping
from tmdc_console.vehicle import load_vehicle

SUBPROTOCOL = "foxglove.websocket.v1"
MESSAGE_DATA = 1  # server binary opcode: subscription id (u32), log time (u64 ns), payload
MESSAGE_HEAD = struct.Struct("<BIQ")


def flight(hover_s: float = 2.0) -> Any:
    return scenario_from_mapping(
        {
            "name": "fox",
            "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"duration": hover_s}}],
            "events": [{"at": {"phase": "hover", "after": 0.5}, "push": {"force": [2, 0, -10], "duration": 0.2}}],
        },
        "fox",
    )


def new_recorder(folder: Path) -> Recorder:
    return Recorder(folder / "rec", {"flight": "fox"})


def fly(rec: Recorder, hover_s: float = 2.0) -> float:
    """Fly the flight into ``rec`` as fast as the machine goes and close it; the last plant time (s).
    The run's first write (its gains at t = 0, and the run info before them) happens here."""
    run = SimRun(flight(hover_s), load_vehicle("paper_quad"), "tmdc", seed=2, recorder=rec)
    try:
        return float(run.run().trace.t[-1])
    finally:
        run.close()


def start_stream(
    recorder: Callable[[], Recorder | None],
    policy: GuardPolicy | None = None,
    credentials: Credentials | None = None,
    **kwargs: Any,
) -> tuple[FoxgloveStream, int]:
    addr = StreamAddress("127.0.0.1", 0)
    stream = FoxgloveStream(addr, recorder, policy or GuardPolicy.build(), credentials or Credentials(), **kwargs)
    return stream, stream.start()


def wait_for(cond: Callable[[], bool], what: str, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting: {what}")
        time.sleep(0.01)


async def async_wait_for(cond: Callable[[], bool], what: str, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting: {what}")
        await asyncio.sleep(0.01)


@dataclass
class Received:
    """One message as a client got it."""

    topic: str
    log_ns: int
    cdr: bytes


@dataclass
class FoxgloveClient:
    """A client of the protocol over a real websocket: server info, channels, subscriptions."""

    ws: Any
    server_info: dict[str, Any]
    channels: dict[int, dict[str, Any]]  # advertised channel id -> advertisement
    topic_of_sub: dict[int, str] = field(default_factory=dict)

    @classmethod
    async def connect(cls, port: int, name: str = "127.0.0.1", path: str = "/", **kwargs: Any) -> FoxgloveClient:
        """Connect to 127.0.0.1:``port``, asking for it by ``name`` (the Host header)."""
        ws = await websockets.connect(
            f"ws://{name}:{port}{path}", subprotocols=[SUBPROTOCOL], max_size=None, host="127.0.0.1", port=port, **kwargs
        )
        info = json.loads(await ws.recv())
        advertise = json.loads(await ws.recv())
        assert info["op"] == "serverInfo" and advertise["op"] == "advertise", (info, advertise)
        return cls(ws, info, {c["id"]: c for c in advertise["channels"]})

    async def subscribe(self, topics: list[str] | None = None) -> None:
        subs = []
        for cid, ch in self.channels.items():
            if topics is None or ch["topic"] in topics:
                sub_id = len(self.topic_of_sub) + 1
                self.topic_of_sub[sub_id] = ch["topic"]
                subs.append({"id": sub_id, "channelId": cid})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def decode(self, frame: bytes) -> Received:
        op, sub_id, log_ns = MESSAGE_HEAD.unpack_from(frame)
        assert op == MESSAGE_DATA, f"unexpected binary opcode {op}"
        return Received(self.topic_of_sub[sub_id], log_ns, bytes(frame[MESSAGE_HEAD.size :]))

    async def receive_until_quiet(self, quiet_s: float = 1.0) -> list[Received]:
        """Every message frame until none came for ``quiet_s`` (s) or the server closed; status
        messages are skipped."""
        out = []
        while True:
            try:
                frame = await asyncio.wait_for(self.ws.recv(), quiet_s)
            except (TimeoutError, websockets.ConnectionClosed):  # quiet, or the server stopped
                return out
            if isinstance(frame, bytes):
                out.append(self.decode(frame))


async def receive_flight(client: FoxgloveClient, rec: Recorder) -> tuple[list[Received], float]:
    """Fly into ``rec`` (in a thread) while ``client`` receives, until the stream goes quiet: what
    it got, and the flight's last plant time (s)."""
    flown = asyncio.create_task(asyncio.to_thread(fly, rec))
    got = await client.receive_until_quiet()
    return got, await flown


def advertised_typestore(channels: dict[int, dict[str, Any]]) -> Any:
    """A typestore knowing only what the server advertised (its ros2msg schemas)."""
    store = get_typestore(Stores.EMPTY)
    types: dict[str, Any] = {}
    for ch in channels.values():
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", ch
        types.update(parse_ros2msg(ch["schema"], ch["schemaName"]))
    store.register(types)
    return store


def parse_ros2msg(text: str, name: str) -> dict[str, Any]:
    """A ros2msg schema (the type, then each dependency after a ``===`` line and ``MSG: name``)."""
    sep = "=" * 80 + "\n"
    parts = text.split(sep)
    types = dict(get_types_from_msg(parts[0], name))
    for part in parts[1:]:
        head, _, body = part.partition("\n")
        assert head.startswith("MSG: "), head
        dep = head[5:].strip()
        dep = dep if "/msg/" in dep else dep.replace("/", "/msg/")
        types.update(get_types_from_msg(body, dep))
    return types


def recorded(rec: Recorder) -> list[Received]:
    """Every message of the recording's file, in file order."""
    return recorded_file(rec.path)


def recorded_file(folder: Path) -> list[Received]:
    """Every message of the recording (bag folder) ``folder``, in file order."""
    with next(folder.glob("*.mcap")).open("rb") as fh:
        return [
            Received(ch.topic, msg.log_time, bytes(msg.data))
            for _, ch, msg in make_reader(fh).iter_messages(log_time_order=False)
        ]
