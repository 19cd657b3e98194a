"""The vehicle in Foxglove's 3D panel: its transform tree (``/tf``) and its model
(``/tmdc/model``), live and in the recording alike; the state topics reach a viewer that
subscribes late; ``hil fly --foxglove`` streams a flight on a link."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
from typing import Any

from rosbags.highlevel import AnyReader

from tests.foxglove.flights import (
    FoxgloveClient,
    Received,
    advertised_typestore,
    async_wait_for,
    fly,
    new_recorder,
    receive_flight,
    recorded,
    recorded_file,
    start_stream,
)
from tests.hil.conftest import free_port
from tmdc_console.recording import TOPICS, Recorder, make_typestore
from tmdc_console.vehicle import load_vehicle
from tmdc_console.vehicle_shapes import vehicle_shapes

STATE_TOPICS = ["/tmdc/run_info", "/tmdc/gains", "/tmdc/model"]


def stamp_ns(header: Any) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def decoded(messages: list[Received], topic: str, types: Any) -> list[Any]:
    return [types.deserialize_cdr(m.cdr, TOPICS[topic].msgtype) for m in messages if m.topic == topic]


def assert_follows(tfs: list[Any], odoms: list[Any]) -> None:
    """Each transform is world -> base_link at the pose of the odometry with its stamp."""
    pose_at = {stamp_ns(o.header): o.pose.pose for o in odoms}
    for msg in tfs:
        (tf,) = msg.transforms
        assert (tf.header.frame_id, tf.child_frame_id) == ("world", "base_link")
        pose, t, q = pose_at[stamp_ns(tf.header)], tf.transform.translation, tf.transform.rotation
        assert (t.x, t.y, t.z) == (pose.position.x, pose.position.y, pose.position.z)
        assert (q.x, q.y, q.z, q.w) == (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w)


def test_a_client_gets_the_transform_tree_and_the_model_of_the_recorded_flight(tmp_path):
    rec = new_recorder(tmp_path)
    stream, port = start_stream(lambda: rec)

    async def watch() -> tuple[FoxgloveClient, list[Received]]:
        client = await FoxgloveClient.connect(port)
        await client.subscribe(["/tf", "/tmdc/model"])
        await async_wait_for(lambda: stream.tapped is rec, "the stream taps the recorder")
        got, _ = await receive_flight(client, rec)
        await client.ws.close()
        return client, got

    try:
        client, got = asyncio.run(watch())
    finally:
        stream.stop()
    want = [m for m in recorded(rec) if m.topic in ("/tf", "/tmdc/model")]
    assert [(m.topic, m.log_ns, m.cdr) for m in got] == [(m.topic, m.log_ns, m.cdr) for m in want]
    live, file = advertised_typestore(client.channels), make_typestore()
    tfs = decoded(got, "/tf", live)
    assert len(tfs) > 200  # the whole flight, at the message time of its stamp
    assert [stamp_ns(m.transforms[0].header) for m in tfs] == [m.log_ns for m in got if m.topic == "/tf"]
    # the simulator has a ground truth: the tree follows it, pose for pose
    assert_follows(tfs, decoded(recorded(rec), "/truth/odom", file))
    (model,) = decoded(got, "/tmdc/model", live)  # decoded with the advertised schema: the vehicle's drawing
    drawn = [(m.pose.position.x, m.pose.position.y, m.pose.position.z, m.scale.x, m.scale.y, m.scale.z) for m in model.markers]
    assert drawn == [(*s.position, *s.size) for s in vehicle_shapes(load_vehicle("paper_quad"))]


def test_a_late_subscriber_gets_the_model_gains_and_run_info_at_once(tmp_path):
    rec = new_recorder(tmp_path)
    stream, port = start_stream(lambda: rec)
    fly(rec)  # nobody watched: nothing was tapped

    async def late(topics: list[str]) -> list[Received]:
        client = await FoxgloveClient.connect(port)
        await client.subscribe(topics)
        got = await client.receive_until_quiet(0.5)
        await client.ws.close()
        return got

    async def two_viewers() -> tuple[list[Received], list[Received]]:
        first = await FoxgloveClient.connect(port)
        await first.subscribe(["/tmdc/model"])  # the channel has a subscriber already ...
        second = await late(STATE_TOPICS)  # ... and a second viewer still gets the current model
        got = await first.receive_until_quiet(0.5)
        await first.ws.close()
        return got, second

    try:
        first, second = asyncio.run(two_viewers())
    finally:
        stream.stop()
    last = {m.topic: (m.topic, m.log_ns, m.cdr) for m in recorded(rec)}
    assert [(m.topic, m.log_ns, m.cdr) for m in first] == [last["/tmdc/model"]]
    assert sorted((m.topic, m.log_ns, m.cdr) for m in second) == sorted(last[t] for t in STATE_TOPICS)


def test_a_new_run_brings_its_own_model_to_who_watches(tmp_path):
    runs = [new_recorder(tmp_path / "a")]
    stream, port = start_stream(lambda: runs[-1])
    runs[0].model(0.0, load_vehicle("paper_quad"))

    async def watch() -> list[Received]:
        client = await FoxgloveClient.connect(port)
        await client.subscribe(["/tmdc/model"])
        got = [client.decode(await client.ws.recv())]  # the current run's, at once
        second = Recorder(tmp_path / "b" / "rec", {"flight": "bare"})
        second.model(0.0, load_vehicle("paper_quad_bare"))  # written before the stream follows it
        runs.append(second)
        got += await client.receive_until_quiet()
        await client.ws.close()
        return got

    try:
        got = asyncio.run(watch())
    finally:
        stream.stop()
        for r in runs:
            r.close()
    types = make_typestore()
    models = [types.deserialize_cdr(m.cdr, "visualization_msgs/msg/MarkerArray") for m in got]
    assert [len(m.markers) for m in models] == [len(vehicle_shapes(load_vehicle(v))) for v in ("paper_quad", "paper_quad_bare")]


def test_the_recording_opened_with_rosbags_has_the_tree_and_the_model(tmp_path):
    rec = new_recorder(tmp_path)
    fly(rec, hover_s=1.0)
    by_topic: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([rec.path]) as reader:  # rosbags' own typestore, the bag's schemas
        for conn, t, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    tfs, odoms = by_topic["/tf"], by_topic["/truth/odom"]
    assert [t for t, _ in tfs] == [t for t, _ in odoms]  # one transform per truth sample, same stamps
    assert_follows([m for _, m in tfs], [m for _, m in odoms])
    ((t0, model),) = by_topic["/tmdc/model"]
    spec = load_vehicle("paper_quad")
    assert t0 == 0 and len(model.markers) == len(vehicle_shapes(spec))
    assert all(m.header.frame_id == "base_link" and m.frame_locked and m.action == m.ADD for m in model.markers)
    discs = [m for m in model.markers if m.type == m.CYLINDER and m.color.a < 1.0]
    assert len(discs) == 4 and all(m.scale.x == 2 * spec.rotors.radius for m in discs)
    hubs = {(round(m.pose.position.x, 9), round(m.pose.position.y, 9)) for m in discs}
    assert hubs == {(round(x, 9), round(y, 9)) for x, y, _ in spec.rotor_positions}
    jaw = max(m.pose.position.x for m in model.markers)
    assert abs(jaw - spec.gripper.jaw[0]) < 0.1  # the gripper reaches out to its jaw


def test_hil_fly_streams_the_flight_on_the_link(procs, tmp_path):
    """``hil fly --foxglove``: a dry run against the test vehicle on loopback, watched live. A
    link has no ground truth, so the tree follows the estimate."""
    link_port, fox_port = free_port(), free_port(socket.SOCK_STREAM)
    procs.vehicle(f"udpin:127.0.0.1:{link_port}")
    out = tmp_path / "session"
    argv = ["hil", "fly", "--link", f"udpout:127.0.0.1:{link_port}", "--duration", "3", "--out", str(out)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "tmdc_console.cli", *argv, "--foxglove", f"127.0.0.1:{fox_port}"],
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        assert proc.stderr is not None
        lines = []
        for line in proc.stderr:
            lines.append(line)
            if "Foxglove:" in line:
                break
        assert f"ws://127.0.0.1:{fox_port} (read-only)" in lines[-1], lines

        async def watch() -> tuple[FoxgloveClient, list[Received]]:
            client = await FoxgloveClient.connect(fox_port)
            await client.subscribe(["/tf", "/tmdc/model"])
            return client, await client.receive_until_quiet(5.0)  # until the run ends and the stream closes

        client, got = asyncio.run(watch())
        assert proc.wait(timeout=60) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=15)
    file = recorded_file(out / "recording")
    assert set((m.topic, m.log_ns, m.cdr) for m in got) <= set((m.topic, m.log_ns, m.cdr) for m in file)
    assert got[0].topic == "/tmdc/model"  # the run started before the viewer subscribed: sent at once
    types = advertised_typestore(client.channels)
    tfs = decoded(got, "/tf", types)
    assert len(tfs) > 100  # of the ~240 in 3 s at 80 Hz
    assert_follows(tfs, decoded(file, "/estimate/odom", make_typestore()))
    assert sum(m.topic == "/tf" for m in file) == sum(m.topic == "/estimate/odom" for m in file)


def test_recording_without_truth_follows_the_estimate(tmp_path):
    """A recorder made for a run without ground truth writes /tf with each estimate."""
    rec = Recorder(tmp_path / "rec", {"flight": "link"}, tf_from="estimate")
    fly(rec, hover_s=0.5)  # the simulator's truth is recorded too, but the tree follows the estimate
    types = make_typestore()
    file = recorded(rec)
    assert_follows(decoded(file, "/tf", types), decoded(file, "/estimate/odom", types))
    assert sum(m.topic == "/tf" for m in file) == sum(m.topic == "/estimate/odom" for m in file)
