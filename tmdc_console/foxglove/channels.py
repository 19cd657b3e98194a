"""What the live stream advertises, and how a recorder's buffer of MCAP message records is cut
into the messages it holds.

The channels are the recording's: every topic of :data:`~tmdc_console.recording.schema.TOPICS`
with its ROS 2 type as the schema name, the definition a recording embeds (``ros2msg``) and
``cdr`` as the message encoding, so a Foxglove layout made on a recording works live and the
other way round.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

from rosbags.typesys.store import Typestore

from ..recording.mcapfile import MESSAGE_HEADER
from ..recording.schema import TOPICS, make_typestore, message_schema

_RECORD_HEAD = 9  # opcode (1) and record length (8) before the fields MESSAGE_HEADER unpacks


class LiveChannel(NamedTuple):
    """One advertised channel, in the protocol's field names (``ChannelWithoutId``)."""

    topic: str
    encoding: str  # always "cdr"
    schemaName: str
    schema: str
    schemaEncoding: str

    def advertisement(self) -> dict[str, str]:
        return self._asdict()


def live_channels(store: Typestore | None = None) -> list[LiveChannel]:
    """The channels of every recorded topic, in the recording's order."""
    ts = store or make_typestore()
    out = []
    for topic, info in TOPICS.items():
        schema = message_schema(ts, info.msgtype)
        out.append(LiveChannel(topic, "cdr", info.msgtype, schema.text, schema.encoding))
    return out


class RecordedMessage(NamedTuple):
    """One message of a buffer: its MCAP channel id, log time (ns, plant time) and CDR bytes."""

    channel_id: int
    log_ns: int
    cdr: memoryview


def split_records(records: tuple[tuple[int, int], ...], buf: bytes, wanted: frozenset[int]) -> Iterator[RecordedMessage]:
    """The messages of ``buf`` (MCAP message records at the offsets of ``records``) whose channel
    is in ``wanted``; the others are not looked at. The CDR is a view of ``buf``, not a copy."""
    view = memoryview(buf)
    for cid, off in records:
        if cid not in wanted:
            continue
        _op, length, _cid, _seq, log_ns, _pub = MESSAGE_HEADER.unpack_from(buf, off)
        yield RecordedMessage(cid, log_ns, view[off + MESSAGE_HEADER.size : off + _RECORD_HEAD + length])
