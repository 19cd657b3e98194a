"""The console's recordings folder: list runs, serve a run's MCAP for download.

A recording a killed console left unfinished is closed when the console starts again
(:func:`recover_at_start`) and listed as recovered. The live recording downloads as a valid,
closed MCAP of everything recorded up to the request: the recorder closes its open chunk, and
the file on disk up to its last complete chunk is served with a summary built for it.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..isolated import ChildFailed, ChildLimits, run_isolated
from .bagfolder import bag_metadata, read_custom_data
from .mcapfile import tail_for
from .mcapscan import scan
from .recovery import Recovered, RecoveryError, is_live, recover, topic_info, unfinished_recordings

log = logging.getLogger(__name__)
FLUSH_WAIT_S = 1.0  # how long a download of the live recording waits for its open chunk to close


def recover_at_start(logs_dir: Path, limits: ChildLimits | None = None) -> list[Recovered]:
    """Close every recording under ``logs_dir`` that a killed process left unfinished, each in
    a child process under ``limits`` (a damaged or hostile file costs that child, not the
    console); one that cannot be recovered is logged with the reason and left as it is."""
    done = []
    for rec in unfinished_recordings(logs_dir):
        try:
            r = run_isolated(recover, rec, what=str(rec), limits=limits)
        except (RecoveryError, ChildFailed) as exc:
            log.warning("recording not recovered: %s", exc)
            continue
        log.warning("recording %s", r.summary())
        done.append(r)
    return done


def list_recordings(logs_dir: Path) -> list[dict[str, Any]]:
    """Runs under ``logs_dir`` that hold a recording, newest first."""
    out = []
    if not logs_dir.exists():
        return out
    for folder in logs_dir.iterdir():
        rec = folder / "recording"
        if not rec.is_dir():
            continue
        mcaps = list(rec.glob("*.mcap"))
        size = sum(f.stat().st_size for f in rec.iterdir() if f.is_file())
        custom = read_custom_data(rec)
        out.append(
            {
                "name": folder.name,
                "path": str(folder),
                "mcap": str(mcaps[0]) if mcaps else None,
                "size_mb": size / 1e6,
                "complete": (rec / "metadata.yaml").exists(),
                "live": bool(mcaps) and is_live(mcaps[0]),
                "recovered": "recovered" in custom,
                "recovered_note": custom.get("recovered"),
                "stopped_note": custom.get("stopped"),  # why it ended before the flight did (a full disk)
                "mtime": folder.stat().st_mtime,
            }
        )
    out.sort(key=lambda r: r["mtime"], reverse=True)
    return out


def recording_file(logs_dir: Path, name: str) -> Path:
    """The MCAP file of run ``name``; ValueError for a bad name, FileNotFoundError if absent."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        raise ValueError(f"not a recording name: {name!r}")
    rec = logs_dir / name / "recording"
    mcaps = sorted(rec.glob("*.mcap")) if rec.is_dir() else []
    if not mcaps:
        raise FileNotFoundError(f"no recording named {name!r}")
    return mcaps[0]


@dataclass
class Snapshot:
    """A valid MCAP made of a file's first ``prefix`` bytes and ``tail`` (summary, footer)."""

    path: Path
    prefix: int
    tail: bytes
    messages: int

    @property
    def size(self) -> int:
        return self.prefix + len(self.tail)

    def chunks(self, block: int = 1 << 20) -> Iterator[bytes]:
        with self.path.open("rb") as fh:
            left = self.prefix
            while left > 0:
                data = fh.read(min(block, left))
                if not data:
                    raise OSError(f"{self.path} shrank while being served")
                left -= len(data)
                yield data
        yield self.tail


def snapshot(mcap: Path, recorder: Any | None = None) -> Snapshot:
    """The recording as a closed MCAP of what it holds now. ``recorder``: the one writing it
    (asked to close its open chunk first, so the snapshot reaches the present)."""
    if recorder is not None:
        before = recorder.chunks_written
        recorder.request_flush()
        deadline = time.monotonic() + FLUSH_WAIT_S
        while recorder.chunks_written == before and time.monotonic() < deadline and not recorder.closed:
            time.sleep(0.01)
    with mcap.open("rb") as fh:
        c = scan(fh, mcap.stat().st_size)
    if c.complete:
        return Snapshot(mcap, c.size, b"", c.message_count)
    topics, counts = topic_info(c)
    md = bag_metadata(mcap.name, topics, counts, c.start_ns, c.end_ns, {"snapshot": "the live recording, as it was"})
    return Snapshot(mcap, c.valid_end, tail_for(c, {"rosbag2": {"serialized_metadata": md["text"]}}), c.message_count)
