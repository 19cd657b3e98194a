"""One JSON fallback for the whole package (tmdc_console/jsonio.py): what it writes, and that no
module brings its own."""

from __future__ import annotations

import ast
import dataclasses
import enum
import json
import math
from pathlib import Path

import numpy as np

from tmdc_console.core import Gains
from tmdc_console.jsonio import json_default, plain

PACKAGE = Path(__file__).resolve().parents[1] / "tmdc_console"

#: json.dumps calls that keep ``default=str``: identities hashed from a case's text, which a
#: change of encoding would change (and with them the keys of the cases a sweep already flew)
KEYS = {("sweep/design.py", "case_key"), ("bench/suite.py", "_key")}


class Colour(enum.Enum):
    RED = "red"


@dataclasses.dataclass
class Point:
    x: float


def test_json_default_writes_what_json_cannot():
    doc = {"a": np.arange(3), "f": np.float32(1.5), "i": np.int64(7), "b": np.bool_(True), "s": {3, 1}}
    doc |= {"e": Colour.RED, "p": Point(2.0), "path": Path("/tmp/x"), "g": Gains()}
    back = json.loads(json.dumps(doc, default=json_default))
    assert back["a"] == [0, 1, 2] and back["f"] == 1.5 and back["i"] == 7 and back["b"] is True and back["s"] == [1, 3]
    assert back["e"] == "red" and back["p"] == {"x": 2.0} and back["path"] == "/tmp/x"
    assert back["g"] == Gains().model_dump()


def test_plain_makes_strict_json_of_numbers():
    doc = {"x": (1.0, math.nan), "y": [math.inf, np.float64(2.5)], "z": {"n": np.int32(3)}}
    assert plain(doc) == {"x": [1.0, None], "y": [None, 2.5], "z": {"n": 3}}
    assert json.dumps(plain(doc)) == '{"x": [1.0, null], "y": [null, 2.5], "z": {"n": 3}}'
    assert plain([-math.inf], repr) == ["-inf"]


def test_no_module_brings_its_own_json_fallback():
    own = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"))
        inside: dict[int, str] = {}  # call -> the innermost function it is in
        for fn in (n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)):
            inside.update((id(c), fn.name) for c in ast.walk(fn) if isinstance(c, ast.Call))
        for call in (c for c in ast.walk(tree) if isinstance(c, ast.Call)):
            if ast.unparse(call.func) not in ("json.dumps", "json.dump"):
                continue
            for kw in call.keywords:
                if kw.arg == "default" and ast.unparse(kw.value) != "json_default":
                    if (rel, inside.get(id(call), "")) not in KEYS:
                        own.append(f"{rel}:{call.lineno} default={ast.unparse(kw.value)}")
    assert not own, own
