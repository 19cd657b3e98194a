"""Reading the project's YAML data files (vehicles, scenarios, profiles, link profiles) with one
kind of error: a single line naming the file, the key and what is wrong."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:  # logs commands read YAML through this module without loading pydantic
    from pydantic import ValidationError

# libyaml where PyYAML has it: the same data from every shipped file, and the same text, several
# times faster (a run reads its vehicle and scenario, a sweep every case's; a recording's close
# writes metadata.yaml)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def parse_yaml(text: str) -> Any:
    """``yaml.safe_load``, with libyaml when available (raises ``yaml.YAMLError`` alike)."""
    return yaml.load(text, Loader=_LOADER)  # noqa: S506 - a safe loader


def dump_yaml(obj: Any) -> str:
    """``yaml.safe_dump(obj, sort_keys=False)``, with libyaml when available."""
    return yaml.dump(obj, Dumper=_DUMPER, sort_keys=False)


def describe_validation(exc: ValidationError) -> str:
    """``key.path: message (got value)`` for every error pydantic found, joined by ``; ``."""
    out = []
    for err in exc.errors():
        key = ".".join(str(x) for x in err["loc"])
        msg = err["msg"].removeprefix("Value error, ")
        if not key:  # a check of the whole file: its message names its own key
            out.append(msg)
            continue
        out.append(f"{key}: {msg}" + ("" if err["type"] == "missing" else f" (got {err.get('input')!r})"))
    return "; ".join(out)


def read_yaml(path: Path, error: type[ValueError]) -> Any:
    """Parse a YAML file; unreadable or malformed files raise ``error`` naming the file."""
    try:
        return parse_yaml(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML ({exc})") from None


def resolve_data_file(name_or_path: str | Path, folder: Path, what: str, error: type[ValueError]) -> Path:
    """A path as given, or a name (with or without .yaml) in one of the project's data folders."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    for candidate in (folder / f"{name_or_path}.yaml", folder / str(name_or_path)):
        if candidate.is_file():
            return candidate
    known = ", ".join(sorted(x.stem for x in folder.glob("*.yaml")))
    raise error(f"{name_or_path}: no such {what} file (shipped: {known})")
