"""The rosbag2 side of a recording: ``metadata.yaml`` (format version 9, as rosbags and
``ros2 bag`` write it), for a finished recording and for a recovered one."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ..datafiles import dump_yaml, parse_yaml

BAG_VERSION = 9


def bag_metadata(
    mcap_name: str,
    topics: dict[str, tuple[str, str]],
    counts: dict[str, int],
    start_ns: int | None,
    end_ns: int | None,
    custom_data: dict[str, str],
) -> dict[str, Any]:
    """``{"doc": metadata.yaml as a dict, "text": the bag information as YAML}``.

    topics: name -> (message type, RIHS01 type hash); counts: name -> messages; times in ns.
    """
    start = start_ns or 0
    duration = max(0, (end_ns or 0) - start)
    total = sum(counts.values())
    info = {
        "version": BAG_VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [mcap_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": name,
                    "type": msgtype,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": [],
                    "type_description_hash": digest,
                },
                "message_count": counts.get(name, 0),
            }
            for name, (msgtype, digest) in topics.items()
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": mcap_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": total,
            }
        ],
        "custom_data": dict(custom_data) or None,
        "ros_distro": "rosbags",
    }
    return {"doc": {"rosbag2_bagfile_information": info}, "text": dump_yaml(info).strip()}


def write_metadata_yaml(folder: Path, doc: dict[str, Any]) -> Path:
    """Write ``folder/metadata.yaml`` atomically (a reader never sees half of it)."""
    path = folder / "metadata.yaml"
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(dump_yaml(doc), encoding="utf-8")
    tmp.replace(path)
    return path


def read_custom_data(folder: Path) -> dict[str, str]:
    """The ``custom_data`` of a bag folder's metadata.yaml ({} if none or unreadable)."""
    try:
        doc = parse_yaml((folder / "metadata.yaml").read_text(encoding="utf-8"))
        return dict((doc or {}).get("rosbag2_bagfile_information", {}).get("custom_data") or {})
    except (OSError, yaml.YAMLError, AttributeError, TypeError, ValueError):
        return {}
