"""The live stream: a Foxglove WebSocket server (``foxglove-websocket``) fed with the bytes the
recorder writes.

Threads and cost:

- The server runs on its own thread and asyncio loop, never on the control loop's.
- While no client subscribes to anything, the recorder has no tap and a write costs what it
  always did. The first subscription taps the live recorder (:meth:`Recorder.tap`): each buffer
  of MCAP message records the recorder writes is put, as it is, in a bounded queue
  (``queue_max`` buffers; the oldest go first when a client is slower than the flight), and the
  server's loop is woken once per burst (``call_soon_threadsafe``). The last unsubscription
  removes the tap.
- On the server's loop each buffer is cut into its messages, and only those of channels someone
  subscribed to are sent: the recorder's CDR bytes with the record's log time (plant time, ns)
  as the message time. Nothing is encoded twice.
- The protocol has no latching, so the state topics (:data:`~tmdc_console.recording.schema.LATCHED`:
  the run's provenance, its gains, the vehicle's model) are sent as the recorder holds them
  (:meth:`Recorder.latest`) to each new subscriber of their channel, and to every subscriber
  when a new run's recorder is followed: a viewer that connects mid-flight has the vehicle, the
  gains and the run info at once (a message written just as a client subscribes may reach it
  twice, never not at all).
- A client whose socket buffer holds more than ``client_buffer`` bytes (it stopped reading)
  is skipped until it drains: its messages are dropped, the others' are not delayed, and its
  memory stays bounded. ``websockets``' keep-alive pings close a connection that stays stuck.

Read-only: the server advertises no capability (no client publishing, services or
parameters); what a client sends besides subscribing is ignored. The handshake is checked with
the console's rules (:mod:`.handshake`).
"""

from __future__ import annotations

import asyncio
import collections
import logging
import threading
import warnings
from collections.abc import Awaitable, Callable, Iterable
from dataclasses import dataclass
from typing import Any

from ..access.credentials import Credentials
from ..access.rules import GuardPolicy
from ..recording.schema import LATCHED
from ..recording.writer import Recorder
from .address import StreamAddress
from .channels import LiveChannel, live_channels, split_records
from .handshake import HandshakeGuard, guarded_protocol

with warnings.catch_warnings():  # foxglove-websocket runs on websockets' legacy server
    warnings.simplefilter("ignore", DeprecationWarning)
    from foxglove_websocket.server import FoxgloveServer, FoxgloveServerListener, MessageDataHeader
    from foxglove_websocket.types import BinaryOpcode, ChannelId
    from websockets.exceptions import ConnectionClosed

LOG = logging.getLogger(__name__)
QUEUE_MAX = 4096  # recorder buffers: ~25 s of a simulated flight (~160 a second: calls, IMU samples)
CLIENT_BUFFER = 1 << 20  # bytes a client's socket may hold before its messages are dropped
CLIENT_MESSAGE_MAX = 64 * 1024  # bytes: a client sends subscriptions, nothing big
FOLLOW_S = 0.1  # how often the stream looks for a new run's recorder (wall time)


class StreamError(RuntimeError):
    """The live stream could not start (the port is taken, the address is not this machine's)."""


@dataclass
class StreamStats:
    """What the stream did so far (counts since start)."""

    buffers: int = 0  # recorder buffers taken from the queue
    queue_dropped: int = 0  # buffers dropped because the queue was full
    sent: int = 0  # messages sent (to one client each)
    skipped: int = 0  # messages not sent to a client whose socket was full


class _Server(FoxgloveServer):
    """foxglove-websocket's server, with a fan-out that skips a client that stopped reading, and
    a word on each client's new subscriptions (the library tells only a channel's first)."""

    client_buffer = CLIENT_BUFFER
    stats: StreamStats
    #: ``(client, channel ids)`` after a client subscribed to those channels
    on_subscribed: Callable[[Any, list[ChannelId]], Awaitable[None]] | None = None

    @property
    def clients(self) -> tuple[Any, ...]:
        """The connected clients (foxglove-websocket's ``ClientState``: ``connection``, subscriptions)."""
        return self._clients

    def start(self) -> None:
        super().start()
        self.task: asyncio.Task[None] = self._task  # fails with the reason when it cannot listen

    async def _handle_client_text_message(self, client: Any, message: Any) -> None:
        before = set(client.subscriptions_by_channel)
        await super()._handle_client_text_message(client, message)
        new = [c for c in client.subscriptions_by_channel if c not in before]
        if new and self.on_subscribed is not None:
            await self.on_subscribed(client, new)

    async def send_message(self, chan_id: ChannelId, timestamp: int, payload: bytes) -> None:
        for client in self.clients:
            await self.send_to(client, chan_id, timestamp, payload)

    async def send_to(self, client: Any, chan_id: ChannelId, timestamp: int, payload: bytes) -> None:
        """One message to ``client`` if it subscribes to ``chan_id`` (timestamp: ns) and reads."""
        sub_id = client.subscriptions_by_channel.get(chan_id)
        if sub_id is None:
            return
        transport = client.connection.transport
        if transport is None or transport.get_write_buffer_size() > self.client_buffer:
            self.stats.skipped += 1
            return
        # one frame (the library's header and opcode, then the CDR), not the two fragments
        # of _send_message_data: half the frames, and the websocket's per-send work once
        try:
            await client.connection.send(MessageDataHeader.pack(BinaryOpcode.MESSAGE_DATA, sub_id, timestamp) + payload)
        except ConnectionClosed:
            return
        self.stats.sent += 1


class FoxgloveStream:
    """The Foxglove WebSocket server of one console (see the module doc).

    ``recorder``: returns the recorder writing the flight now (None: not recording); called on
    the stream's thread every :data:`FOLLOW_S`, so a new run's recording is followed.
    ``policy`` and ``credentials``: the console's (same token, tickets and allowed origins).
    """

    def __init__(
        self,
        address: StreamAddress,
        recorder: Callable[[], Recorder | None],
        policy: GuardPolicy,
        credentials: Credentials,
        *,
        name: str = "TMDC Console",
        queue_max: int = QUEUE_MAX,
        client_buffer: int = CLIENT_BUFFER,
    ) -> None:
        if queue_max < 1 or client_buffer < 1:
            raise ValueError(f"queue_max and client_buffer must be >= 1, got {queue_max}, {client_buffer}")
        self.address, self.name = address, name
        self._recorder = recorder
        self._guard = HandshakeGuard(policy, credentials)
        self._client_buffer = client_buffer
        self._queue: collections.deque[tuple[tuple[tuple[int, int], ...], bytes]] = collections.deque(maxlen=queue_max)
        self._idle = True  # the server's loop waits for the wake-up (set on the recorder's thread)
        self.stats = StreamStats()
        self._channels: list[LiveChannel] = live_channels()
        self._fox_of_cid: dict[int, ChannelId] = {}  # recorder channel id -> advertised channel id
        self._topic_of_fox: dict[ChannelId, str] = {}
        self._wanted_topics: set[str] = set()
        self._wanted: frozenset[int] = frozenset()  # recorder channel ids someone subscribed to
        self._tapped: Recorder | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._wake: asyncio.Event | None = None
        self._stop: asyncio.Event | None = None
        self._thread: threading.Thread | None = None
        self._server: _Server | None = None
        self._started = threading.Event()
        self._start_error: BaseException | None = None
        self.port: int | None = None

    # ---- the recorder's side (its thread) --------------------------------------------------
    def _sink(self, ns: int, records: tuple[tuple[int, int], ...], buf: bytes) -> None:
        queue = self._queue
        if len(queue) == queue.maxlen:
            self.stats.queue_dropped += 1
        queue.append((records, buf))
        if self._idle:
            self._idle = False
            loop, wake = self._loop, self._wake
            if loop is not None and wake is not None:
                loop.call_soon_threadsafe(wake.set)

    # ---- lifecycle (the caller's thread) ---------------------------------------------------
    def start(self, timeout: float = 10.0) -> int:
        """Start serving; returns the port it listens on. StreamError if it cannot."""
        self._thread = threading.Thread(target=self._run, name="foxglove-stream", daemon=True)
        self._thread.start()
        if not self._started.wait(timeout):
            raise StreamError(f"the Foxglove stream on {self.address} did not start within {timeout} s")
        if self._start_error is not None:
            err = self._start_error
            raise StreamError(f"the Foxglove stream cannot listen on {self.address}: {err}") from err
        assert self.port is not None
        return self.port

    def stop(self) -> None:
        """Stop serving and take the tap off the recorder. Idempotent."""
        loop, stop = self._loop, self._stop
        if loop is not None and stop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(stop.set)
            except RuntimeError:  # the loop already closed
                pass
        if self._thread is not None:
            self._thread.join(timeout=10)
        self._untap()

    @property
    def tapped(self) -> Recorder | None:
        """The recorder whose writes are streamed now (None: nobody subscribes, or no recording)."""
        return self._tapped

    @property
    def pending(self) -> int:
        """Recorder buffers taken from the recorder and not yet sent (at most ``queue_max``)."""
        return len(self._queue)

    def buffered(self) -> list[int]:
        """Bytes waiting in each connected client's socket buffer on the server's side."""
        server = self._server
        return [
            c.connection.transport.get_write_buffer_size()
            for c in (server.clients if server is not None else ())
            if c.connection.transport is not None
        ]

    # ---- the server's loop ------------------------------------------------------------------
    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:
            if not self._started.is_set():
                self._start_error = exc
                self._started.set()
            else:
                LOG.exception("the Foxglove stream stopped")

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._wake, self._stop = asyncio.Event(), asyncio.Event()
        server = _Server(
            self.address.host,
            self.address.port,
            self.name,
            capabilities=[],
            supported_encodings=[],
            logger=LOG,
            server_kwargs={
                "compression": None,
                "create_protocol": guarded_protocol(self._guard),
                "max_size": CLIENT_MESSAGE_MAX,
                "write_limit": 4 * self._client_buffer,  # above the skip limit: a send never waits
                "close_timeout": 1.0,  # s: a client that stopped reading never acknowledges the close
            },
        )
        server.client_buffer, server.stats = self._client_buffer, self.stats
        server.on_subscribed = lambda client, ids: self._send_latest((client,), ids)
        self._server = server
        server.set_listener(_Listener(self))
        server.start()
        opened = asyncio.ensure_future(server.wait_opened())
        await asyncio.wait([opened, server.task], return_when=asyncio.FIRST_COMPLETED)
        if not opened.done():
            opened.cancel()
            server.task.result()  # raises why it could not listen
            raise StreamError("the server stopped before it listened")
        ws_server = opened.result()
        self.port = ws_server.sockets[0].getsockname()[1]
        for ch in self._channels:
            fox_id = await server.add_channel(ch.advertisement())  # type: ignore[arg-type]
            self._topic_of_fox[fox_id] = ch.topic
        self._started.set()
        tasks = [asyncio.create_task(self._pump(server)), asyncio.create_task(self._follow())]
        try:
            await self._stop.wait()
        finally:
            for t in tasks:
                t.cancel()
            self._untap()
            server.close()
            await server.wait_closed()

    def subscribed(self, fox_id: ChannelId, on: bool) -> None:
        """A channel got its first subscriber (``on``) or lost its last."""
        topic = self._topic_of_fox.get(fox_id)
        if topic is None:
            return
        (self._wanted_topics.add if on else self._wanted_topics.discard)(topic)
        self._retap()

    def _retap(self) -> bool:
        """Tap the live recorder while someone subscribes, and only then; True if it tapped a
        recorder it did not tap before."""
        rec = self._recorder() if self._wanted_topics else None
        switched = rec is not self._tapped and rec is not None
        if rec is not self._tapped:
            self._untap()
            if rec is not None:
                ids = rec.channel_ids
                fox_of_topic = {t: f for f, t in self._topic_of_fox.items()}
                self._fox_of_cid = {cid: fox_of_topic[t] for t, cid in ids.items() if t in fox_of_topic}
                self._tapped = rec
                rec.tap(self._sink)
        ids = self._tapped.channel_ids if self._tapped is not None else {}
        self._wanted = frozenset(ids[t] for t in self._wanted_topics if t in ids)
        return switched

    async def _send_latest(self, clients: Iterable[Any], fox_ids: Iterable[ChannelId]) -> None:
        """The tapped recorder's current message of each latched channel of ``fox_ids``, to those
        of ``clients`` that subscribe to it (the protocol has no latching of its own)."""
        rec, server = self._tapped, self._server
        if rec is None or server is None:
            return
        for fox_id in fox_ids:
            topic = self._topic_of_fox.get(fox_id)
            latest = rec.latest(topic) if topic in LATCHED else None
            if latest is not None:
                for client in clients:
                    await server.send_to(client, fox_id, *latest)

    def _untap(self) -> None:
        rec, self._tapped = self._tapped, None
        if rec is not None:
            rec.tap(None)

    async def _follow(self) -> None:
        while True:
            await asyncio.sleep(FOLLOW_S)
            if self._retap() and self._server is not None:  # a new run: its state topics to whoever subscribes
                await self._send_latest(self._server.clients, list(self._topic_of_fox))

    async def _pump(self, server: _Server) -> None:
        queue, wake = self._queue, self._wake
        assert wake is not None
        while True:
            wake.clear()
            self._idle = True
            if not queue:
                await wake.wait()
            while queue:
                records, buf = queue.popleft()
                self.stats.buffers += 1
                fox_of, wanted = self._fox_of_cid, self._wanted
                for msg in split_records(records, buf, wanted):
                    fox_id = fox_of.get(msg.channel_id)
                    if fox_id is not None:
                        await server.send_message(fox_id, msg.log_ns, msg.cdr)  # type: ignore[arg-type]


class _Listener(FoxgloveServerListener):
    """Subscriptions switch the tap; everything a client could write is refused by doing nothing."""

    def __init__(self, stream: FoxgloveStream) -> None:
        self._stream = stream

    def on_subscribe(self, server: FoxgloveServer, channel_id: ChannelId) -> None:
        self._stream.subscribed(channel_id, True)

    def on_unsubscribe(self, server: FoxgloveServer, channel_id: ChannelId) -> None:
        self._stream.subscribed(channel_id, False)

    async def on_client_advertise(self, server: FoxgloveServer, channel: Any) -> None:
        return None

    async def on_client_unadvertise(self, server: FoxgloveServer, channel_id: Any) -> None:
        return None

    async def on_client_message(self, server: FoxgloveServer, channel_id: Any, payload: bytes) -> None:
        return None

    async def on_get_parameters(self, server: FoxgloveServer, param_names: list[str], request_id: str | None) -> list[Any]:
        return []

    async def on_set_parameters(self, server: FoxgloveServer, params: list[Any], request_id: str | None) -> list[Any]:
        return []  # nothing is ever set

    async def on_parameters_subscribe(self, server: FoxgloveServer, param_names: list[str], subscribe: bool) -> None:
        return None
