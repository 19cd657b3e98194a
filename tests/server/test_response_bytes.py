"""Typed responses: every JSON route's body is what it was before its response model (keys,
their order, numbers as written, nulls), every field is declared, and /openapi.json documents
every response's fields."""

from __future__ import annotations

import json

from .response_bytes import DATA, calls, capture, console, run


def test_every_body_is_the_recorded_bytes_and_its_untyped_serialisation(tmp_path):
    recorded = json.loads(DATA.read_text(encoding="utf-8"))
    assert [r["call"] for r in recorded] == [f"{c.method} {c.path}" for c in calls()], "re-record: see response_bytes.py"
    with capture() as cap, console(tmp_path) as client:
        got = run(client, tmp_path)
    for want, have in zip(recorded, got, strict=True):
        assert have == want, f"{want['call']}:\n got  {have['body']}\n want {want['body']}"
    assert len(cap.seen) >= len(recorded)
    assert not cap.mismatches(), cap.mismatches()[:3]
    assert not cap.undeclared, f"keys no response model declares: {sorted(set(cap.undeclared))}"


def _resolve(schema: dict, components: dict) -> dict:
    ref = schema.get("$ref")
    return components[ref.rsplit("/", 1)[-1]] if ref else schema


def _models(schema: object, components: dict, found: set[str]) -> set[str]:
    """The names of the components ``schema`` refers to, and theirs."""
    if isinstance(schema, dict):
        ref = schema.get("$ref")
        if ref and ref.rsplit("/", 1)[-1] not in found:
            found.add(ref.rsplit("/", 1)[-1])
            _models(components[ref.rsplit("/", 1)[-1]], components, found)
        for v in schema.values():
            _models(v, components, found)
    elif isinstance(schema, list):
        for v in schema:
            _models(v, components, found)
    return found


def _typed(schema: dict, components: dict) -> bool:
    """An object with declared properties, an array of typed items, a string, or a union of those."""
    s = _resolve(schema, components)
    if "anyOf" in s:
        return all(_typed(x, components) for x in s["anyOf"])
    if s.get("type") == "array":
        return _typed(s.get("items", {}), components)
    if s.get("type") == "object":
        return bool(s.get("properties")) or s.get("maxProperties") == 0
    return s.get("type") in ("string", "number", "integer", "boolean")


def test_openapi_documents_every_json_response(tmp_path):
    with console(tmp_path) as client:
        doc = client.get("/openapi.json").json()
    components = doc["components"]["schemas"]
    untyped, n, models = [], 0, set()
    for path, ops in doc["paths"].items():
        for method, op in ops.items():
            for code, resp in op["responses"].items():
                schema = resp.get("content", {}).get("application/json", {}).get("schema")
                if schema is None or code != "200":
                    continue
                if not schema and path.endswith(("/download", "/figure/{image}")):
                    continue  # files, not JSON (their content type says so)
                n += 1
                _models(schema, components, models)
                if not _typed(schema, components):
                    untyped.append(f"{method.upper()} {path}")
    assert n >= 55 and not untyped, untyped  # 55 JSON routes today: a new one is checked too
    # every field of every response says what it is (units and frames in the description)
    bare = [
        f"{name}.{field}"
        for name in sorted(models)
        for field, prop in components[name].get("properties", {}).items()
        if not prop.get("description")
    ]
    assert len(models) > 25 and not bare, bare
