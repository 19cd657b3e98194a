"""Gain profiles as YAML files: ``{block: {field: value}}``, partial files allowed.

A profile lists only what it changes or everything; missing fields take the paper's defaults.
Files carry an optional ``meta`` mapping (name, note, preset) that is not a gain.

Two places hold named profiles: the shipped ones in ``sim/profiles/`` (the benchmark's tuned
gains; read-only to the console) and the user's own, saved from the console into a folder
outside the package (``--profiles-dir``; by default ``$XDG_DATA_HOME/tmdc-console/profiles``,
i.e. ``~/.local/share/tmdc-console/profiles``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import yaml

from .core.gains import GainError, Gains
from .datafiles import read_yaml

SHIPPED_PROFILES = Path(__file__).resolve().parent.parent / "sim" / "profiles"
#: a profile name: a letter first, then letters, digits, ``_`` or ``-``; at most 64 characters
PROFILE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,63}")


class ProfileError(ValueError):
    """A profile file could not be read; the message names the file and the problem."""


def user_profiles_dir() -> Path:
    """Where the console saves the user's profiles by default (outside the package)."""
    base = os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share"
    return Path(base) / "tmdc-console" / "profiles"


def check_profile_name(name: str) -> str:
    """``name`` if it is a usable profile name, else ProfileError saying what one looks like."""
    if not isinstance(name, str) or not PROFILE_NAME.fullmatch(name):
        raise ProfileError(
            f"not a usable profile name: {name!r} (a letter, then letters, digits, '_' or '-'; at most 64 characters)"
        )
    return name


def gains_from_mapping(data: Any, source: str = "<profile>") -> tuple[Gains, dict[str, Any]]:
    """Validate a parsed profile; returns (gains, meta)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ProfileError(f"{source}: a profile must be a mapping of gain blocks, got {type(data).__name__}")
    data = dict(data)
    meta = data.pop("meta", {}) or {}
    if not isinstance(meta, dict):
        raise ProfileError(f"{source}: 'meta' must be a mapping")
    try:
        return Gains.from_nested(data), meta
    except GainError as exc:
        raise ProfileError(f"{source}: {exc}") from None


def load_profile(path: str | Path) -> tuple[Gains, dict[str, Any]]:
    """Read a YAML profile; :class:`ProfileError` naming the file on any problem."""
    path = Path(path)
    return gains_from_mapping(read_yaml(path, ProfileError), str(path))


def dump_profile(gains: Gains, meta: dict[str, Any] | None = None, only_changes: bool = False) -> str:
    """YAML text of a profile. ``only_changes`` writes just the fields that differ from the paper."""
    nested = gains.nested()
    if only_changes:
        changed = gains.diff()
        nested = {b: {f: v for f, v in fields.items() if f"{b}.{f}" in changed} for b, fields in nested.items()}
        nested = {b: f for b, f in nested.items() if f}
    doc: dict[str, Any] = {}
    if meta:
        doc["meta"] = dict(meta)
    doc.update(nested)
    return yaml.safe_dump(doc, sort_keys=False)


def save_profile(path: str | Path, gains: Gains, meta: dict[str, Any] | None = None, only_changes: bool = False) -> Path:
    """Write a profile atomically (temp file + rename), creating the folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(dump_profile(gains, meta, only_changes), encoding="utf-8")
    tmp.replace(path)
    return path
