"""Recover a recording its process never closed (killed, power lost): a valid bag again.

The recorder writes small chunks and flushes each as it closes (:mod:`.mcapfile`), so an
unfinished MCAP holds every message up to the last closed chunk. :func:`recover` cuts the file
after that chunk, appends the summary and footer, and writes ``metadata.yaml`` with
``custom_data.recovered`` saying when and how much was cut; the console lists it as recovered.
A file still being written (its recorder holds a lock on it) is left alone.
"""

from __future__ import annotations

import fcntl
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from .bagfolder import bag_metadata, read_custom_data, write_metadata_yaml
from .mcapfile import McapContents, McapScanError
from .mcapscan import recover_mcap, scan


class RecoveryError(ValueError):
    """The path cannot be recovered; the message names it and says why."""


@dataclass
class Recovered:
    """What :func:`recover` did to one recording."""

    path: Path  # the bag folder (or the bare .mcap)
    mcap: Path
    was_complete: bool  # nothing to do: already closed
    messages: int
    topics: dict[str, int]
    first_s: float | None  # plant time of the first and last message kept (s)
    last_s: float | None
    dropped_bytes: int  # the unfinished tail that was cut off

    def summary(self) -> str:
        if self.was_complete:
            return f"{self.path}: complete already ({self.messages} messages)"
        span = f", {self.first_s:.2f}-{self.last_s:.2f} s" if self.first_s is not None and self.last_s is not None else ""
        return f"{self.path}: recovered {self.messages} messages on {len(self.topics)} topics{span}; cut {self.dropped_bytes} unfinished bytes"


def is_live(mcap: Path) -> bool:
    """True while a recorder holds the file open (its lock); a killed one holds nothing."""
    try:
        with mcap.open("rb") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(fh, fcntl.LOCK_UN)
    except OSError:
        return False
    return False


def _mcap_of(path: Path) -> tuple[Path, Path | None]:
    """(the .mcap, its bag folder or None) for a folder or a bare file."""
    if path.is_dir():
        mcaps = sorted(path.glob("*.mcap"))
        if len(mcaps) != 1:
            raise RecoveryError(f"{path}: expected one .mcap file in the bag folder, found {len(mcaps)}")
        return mcaps[0], path
    if path.suffix != ".mcap":
        raise RecoveryError(f"{path}: not an MCAP recording (expected a bag folder or a .mcap file)")
    folder = path.parent if (path.parent / "metadata.yaml").exists() or path.stem == path.parent.name else None
    return path, folder


def topic_info(c: McapContents) -> tuple[dict[str, tuple[str, str]], dict[str, int]]:
    """Topic -> (message type, type hash), and topic -> messages, of scanned contents."""
    topics, counts = {}, {}
    for cid, ch in c.channels.items():
        schema = c.schemas.get(ch.schema_id)
        topics[ch.topic] = (schema.name if schema else "", ch.metadata.get("type_description_hash", ""))
        counts[ch.topic] = counts.get(ch.topic, 0) + c.counts.get(cid, 0)
    return topics, counts


def recover(path: Path | str) -> Recovered:
    """Close an unfinished recording (bag folder or .mcap) in place; see the module doc."""
    path = Path(path)
    if not path.exists():
        raise RecoveryError(f"{path}: does not exist")
    mcap, folder = _mcap_of(path)
    if mcap.stat().st_size == 0:
        raise RecoveryError(f"{mcap}: empty file: the recorder was killed before it wrote anything")
    if is_live(mcap):
        raise RecoveryError(f"{mcap}: still being written by a running recorder; nothing to recover")
    size = mcap.stat().st_size
    try:
        with mcap.open("rb") as fh:
            c = scan(fh)
        complete = c.complete and (folder is None or (folder / "metadata.yaml").exists())
        if not c.complete:
            topics, counts = topic_info(c)
            md = bag_metadata(mcap.name, topics, counts, c.start_ns, c.end_ns, {})
            has_rosbag2 = any(m.name == "rosbag2" for m, _ in c.metadata)
            c = recover_mcap(mcap, None if has_rosbag2 else {"rosbag2": {"serialized_metadata": md["text"]}})
    except (McapScanError, OSError) as exc:
        raise RecoveryError(f"{mcap}: cannot be recovered: {exc}") from None
    topics, counts = topic_info(c)
    dropped = size - c.valid_end if not complete else 0
    if folder is not None and not complete:
        custom = read_custom_data(folder) if (folder / "metadata.yaml").exists() else {}
        custom["recovered"] = (
            f"{datetime.now(UTC).isoformat(timespec='seconds')}: closed after the recorder stopped without closing; "
            f"{dropped} bytes of an unfinished chunk cut"
        )
        write_metadata_yaml(folder, bag_metadata(mcap.name, topics, counts, c.start_ns, c.end_ns, custom)["doc"])
    return Recovered(
        path=path,
        mcap=mcap,
        was_complete=complete,
        messages=sum(counts.values()),
        topics=counts,
        first_s=None if c.start_ns is None else c.start_ns / 1e9,
        last_s=None if c.end_ns is None else c.end_ns / 1e9,
        dropped_bytes=dropped,
    )


def recovered_note(folder: Path) -> str | None:
    """The ``custom_data.recovered`` note of a bag folder, or None."""
    return read_custom_data(folder).get("recovered")


def unfinished_recordings(logs_dir: Path) -> list[Path]:
    """The recordings (``RUN/recording/`` folders) under ``logs_dir`` without a metadata.yaml."""
    if not logs_dir.is_dir():
        return []
    return [rec for rec in sorted(logs_dir.glob("*/recording")) if rec.is_dir() and not (rec / "metadata.yaml").exists()]


def recover_unfinished(logs_dir: Path) -> list[Recovered]:
    """Recover every unfinished recording under ``logs_dir`` (``RUN/recording/``) that no
    running recorder holds. Unreadable ones are skipped."""
    out = []
    for rec in unfinished_recordings(logs_dir):
        try:
            out.append(recover(rec))
        except RecoveryError:
            continue
    return out
