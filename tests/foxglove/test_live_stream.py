"""The live flight over the Foxglove WebSocket protocol, watched by real clients over loopback:
what they get is the recording, message for message; a client that stops reading or drops
off costs the flight nothing; a foreign page cannot open the stream."""

from __future__ import annotations

import asyncio
import json

import pytest
import websockets
from websockets.frames import Frame, Opcode

from tests.foxglove.flights import (
    SUBPROTOCOL,
    FoxgloveClient,
    advertised_typestore,
    async_wait_for,
    fly,
    new_recorder,
    receive_flight,
    recorded,
    start_stream,
    wait_for,
)
from tests.server.raw_clients import StalledClient
from tmdc_console.access.credentials import Credentials
from tmdc_console.access.rules import GuardPolicy
from tmdc_console.recording import TOPICS, make_typestore


def test_a_subscribed_client_gets_the_recording_message_for_message(tmp_path):
    rec = new_recorder(tmp_path)
    stream, port = start_stream(lambda: rec)

    async def watch() -> tuple[FoxgloveClient, list]:
        client = await FoxgloveClient.connect(port)
        await client.subscribe()
        await async_wait_for(lambda: stream.tapped is rec, "the stream taps the recorder")
        got, _ = await receive_flight(client, rec)
        await client.ws.close()
        return client, got

    try:
        client, got = asyncio.run(watch())
    finally:
        stream.stop()
    # read-only: no publishing, no services, no parameters
    assert client.server_info["capabilities"] == []
    # every recorded topic, with its ROS 2 type and CDR
    assert sorted(c["topic"] for c in client.channels.values()) == sorted(TOPICS)
    for ch in client.channels.values():
        assert ch["schemaName"] == TOPICS[ch["topic"]].msgtype and ch["encoding"] == "cdr"
    # the same messages as the file, in the same order, with the same stamps and bytes
    want = [m for m in recorded(rec)]
    assert [(m.topic, m.log_ns) for m in got] == [(m.topic, m.log_ns) for m in want]
    assert all(a.cdr == b.cdr for a, b in zip(got, want, strict=True))
    # decoded with nothing but the advertised schemas, they read as the recording does
    live_types, rec_types = advertised_typestore(client.channels), make_typestore()
    seen = set()
    for live, file in zip(got, want, strict=True):
        msgtype = TOPICS[live.topic].msgtype
        a, b = live_types.deserialize_cdr(live.cdr, msgtype), rec_types.deserialize_cdr(file.cdr, msgtype)
        if hasattr(a, "header"):
            assert a.header.stamp.sec * 1_000_000_000 + a.header.stamp.nanosec == live.log_ns
            assert a.header.frame_id == b.header.frame_id
        if live.topic == "/truth/odom":
            p, q = a.pose.pose.position, b.pose.pose.position
            assert (p.x, p.y, p.z) == (q.x, q.y, q.z)
        seen.add(live.topic)
    assert {"/truth/odom", "/imu", "/tmdc/command", "/tmdc/events", "/rosout", "/tmdc/gains"} <= seen
    assert max(m.log_ns for m in got if m.topic == "/truth/odom") > 2e9  # the whole flight came


def test_only_what_is_subscribed_is_sent_and_nothing_is_tapped_without_a_subscriber(tmp_path):
    rec = new_recorder(tmp_path)
    stream, port = start_stream(lambda: rec)

    async def watch() -> list:
        client = await FoxgloveClient.connect(port)
        assert stream.tapped is None  # connected, not subscribed: the recorder writes as before
        await client.subscribe(["/truth/odom", "/tmdc/events"])
        await async_wait_for(lambda: stream.tapped is rec, "the stream taps the recorder")
        got, _ = await receive_flight(client, rec)
        await client.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": list(client.topic_of_sub)}))
        await async_wait_for(lambda: stream.tapped is None, "the last unsubscription takes the tap off")
        await client.ws.close()
        return got

    try:
        got = asyncio.run(watch())
    finally:
        stream.stop()
    assert {m.topic for m in got} == {"/truth/odom", "/tmdc/events"}
    want = [m for m in recorded(rec) if m.topic in ("/truth/odom", "/tmdc/events")]
    assert [(m.topic, m.log_ns, m.cdr) for m in got] == [(m.topic, m.log_ns, m.cdr) for m in want]


def subscribe_frame(channel_ids: list[int]) -> bytes:
    subs = [{"id": i + 1, "channelId": c} for i, c in enumerate(channel_ids)]
    return Frame(Opcode.TEXT, json.dumps({"op": "subscribe", "subscriptions": subs}).encode()).serialize(mask=True)


def test_a_client_that_never_reads_is_skipped_and_the_others_get_everything(tmp_path):
    rec = new_recorder(tmp_path)
    limit = 32 * 1024
    stream, port = start_stream(lambda: rec, client_buffer=limit)
    stalled = StalledClient(port, "/", SUBPROTOCOL)
    assert stalled.handshake.status == 101
    stalled.sock.sendall(subscribe_frame(list(range(len(TOPICS)))))  # every channel, then it reads nothing
    wait_for(lambda: stream.tapped is rec, "the stalled client's subscription taps the recorder")

    async def watch() -> list:
        client = await FoxgloveClient.connect(port)
        await client.subscribe()
        got, t_end = await receive_flight(client, rec)
        assert t_end > 2.0  # the flight flew to its end
        await client.ws.close()
        return got

    try:
        got = asyncio.run(watch())
        buffered = stream.buffered()
    finally:
        stream.stop()
        stalled.close()
    assert stream.stats.skipped > 0  # the stalled client's messages were dropped ...
    assert max(buffered) <= limit + 64 * 1024  # ... so the server holds at most its limit and a message for it
    assert stream.stats.queue_dropped == 0
    want = recorded(rec)  # ... and the reading client missed nothing
    assert [(m.topic, m.log_ns, m.cdr) for m in got] == [(m.topic, m.log_ns, m.cdr) for m in want]


def test_a_client_that_drops_mid_flight_costs_the_flight_nothing(tmp_path):
    rec = new_recorder(tmp_path)
    stream, port = start_stream(lambda: rec)

    async def watch() -> int:
        client = await FoxgloveClient.connect(port)
        await client.subscribe()
        await async_wait_for(lambda: stream.tapped is rec, "the stream taps the recorder")
        flown = asyncio.create_task(asyncio.to_thread(fly, rec))
        n = 0
        while n < 200:
            if isinstance(await client.ws.recv(), bytes):
                n += 1
        client.ws.transport.abort()  # gone without a close frame
        await async_wait_for(lambda: stream.tapped is None, "the tap comes off when the last subscriber is gone")
        assert await flown > 2.0
        # a new client afterwards is served as usual
        late = await FoxgloveClient.connect(port)
        assert len(late.channels) == len(TOPICS)
        await late.ws.close()
        return n

    try:
        assert asyncio.run(watch()) == 200
    finally:
        stream.stop()
    topics = {m.topic for m in recorded(rec)}  # the recording is whole
    assert "/truth/odom" in topics and max(m.log_ns for m in recorded(rec)) > 2e9


@pytest.mark.parametrize(
    ("headers", "status"),
    [
        ({"Origin": "https://evil.example"}, 403),  # a page on another site
        ({"Origin": "https://app.foxglove.dev"}, 403),  # Foxglove's web app too, unless allowed
        ({"Origin": "null"}, 403),
    ],
)
def test_a_foreign_origin_is_refused(tmp_path, headers, status):
    stream, port = start_stream(lambda: None)

    async def attempt() -> int:
        try:
            await FoxgloveClient.connect(port, additional_headers=headers)
        except websockets.InvalidStatus as exc:
            return exc.response.status_code
        return 101

    try:
        assert asyncio.run(attempt()) == status
    finally:
        stream.stop()


def test_an_allowed_origin_and_the_token_are_the_consoles():
    policy = GuardPolicy.build("s3cret", allowed_origins=["https://app.foxglove.dev"])
    credentials = Credentials()
    ticket = credentials.new_ticket()  # as the console's POST /api/session/ticket draws one
    stream, port = start_stream(lambda: None, policy, credentials)

    async def attempt(headers: dict[str, str], path: str = "/") -> int:
        try:
            client = await FoxgloveClient.connect(port, path=path, additional_headers=headers)
        except websockets.InvalidStatus as exc:
            return exc.response.status_code
        await client.ws.close()
        return 101

    async def attempts() -> list[int]:
        return [
            await attempt({"Origin": "https://app.foxglove.dev"}),  # no token
            await attempt({"Origin": "https://app.foxglove.dev", "Authorization": "Bearer wrong"}),
            await attempt({"Origin": "https://app.foxglove.dev", "Authorization": "Bearer s3cret"}),
            await attempt({"Origin": "https://evil.example", "Authorization": "Bearer s3cret"}),
            await attempt({"Origin": "https://app.foxglove.dev"}, f"/?ticket={ticket}"),  # a browser: no header
            await attempt({"Origin": "https://app.foxglove.dev"}, "/?ticket=made-up"),
        ]

    try:
        assert asyncio.run(attempts()) == [401, 401, 101, 403, 101, 401]
    finally:
        stream.stop()


def test_a_rebound_host_name_is_refused_without_a_token():
    stream, port = start_stream(lambda: None)

    async def attempt() -> int:
        try:
            await FoxgloveClient.connect(port, name="evil.example")
        except websockets.InvalidStatus as exc:
            return exc.response.status_code
        return 101

    try:
        assert asyncio.run(attempt()) == 403
    finally:
        stream.stop()
