"""The house rules between the console's floors, read from the source: the live session knows no
web framework, the UI knows no web server, the access rules know no server, only the assembly
(started by ``tmdc_console.serve``) knows every part; and the row types the loops build agree
with what reads them."""

from __future__ import annotations

import ast
import dataclasses
import typing
from pathlib import Path

import pytest

from tmdc_console.analysis.metrics import Trace, TraceRow
from tmdc_console.core import Gains
from tmdc_console.hil.link_run import LinkRun
from tmdc_console.live.pilot import ManualPilot
from tmdc_console.live.sim_run import ConsoleSimRun
from tmdc_console.live.telemetry import FIELDS, TelemetryRow
from tmdc_console.loop.runs import Capabilities, Run
from tmdc_console.scenarios import scenario_from_mapping
from tmdc_console.vehicle import DEFAULT_VEHICLE, load_vehicle

PACKAGE = Path(__file__).resolve().parents[1] / "tmdc_console"


def imports_of(folder: str) -> dict[str, set[str]]:
    """module file -> the absolute module names it imports (relative imports resolved)."""
    out: dict[str, set[str]] = {}
    for path in sorted((PACKAGE / folder).rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        pkg = parts[:-1]  # the package a relative import starts from (an __init__'s own)
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = list(pkg[: len(pkg) - node.level + 1]) if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                names.add(mod)
                names |= {f"{mod}.{a.name}" for a in node.names}
        out[str(path.relative_to(PACKAGE.parent))] = names
    return out


def offenders(folder: str, forbidden: tuple[str, ...]) -> dict[str, list[str]]:
    return {
        f: sorted(n for n in names if any(n == p or n.startswith(p + ".") for p in forbidden))
        for f, names in imports_of(folder).items()
        if any(n == p or n.startswith(p + ".") for p in forbidden for n in names)
    }


def test_the_live_session_knows_no_web_framework_and_no_viewer():
    assert offenders("live", ("fastapi", "starlette", "uvicorn", "viser", "tmdc_console.server", "tmdc_console.ui")) == {}


def test_the_ui_imports_the_live_session_never_the_web_server():
    assert offenders("ui", ("fastapi", "tmdc_console.server", "tmdc_console.assembly")) == {}


def test_the_web_server_knows_neither_the_ui_nor_the_assembly():
    assert offenders("server", ("tmdc_console.ui", "tmdc_console.assembly", "tmdc_console.serve")) == {}


def test_the_access_rules_sit_below_every_server_that_applies_them():
    """The web server and the Foxglove stream (served by ``hil fly`` too) both import them."""
    forbidden = ("fastapi", "starlette", "uvicorn", "websockets", "tmdc_console.server", "tmdc_console.foxglove")
    assert offenders("access", (*forbidden, "tmdc_console.hil", "tmdc_console.live")) == {}


def test_the_tabs_of_the_gui_never_import_the_panels_that_hold_them():
    """Each tab module is handed what it needs; only panels.py puts them together (no circles)."""
    assert offenders("ui", ("tmdc_console.ui.panels",)) == {}


def test_a_trace_row_has_the_traces_fields_in_its_order():
    assert TraceRow._fields == tuple(f.name for f in dataclasses.fields(Trace))


def test_the_telemetry_columns_are_the_rows_fields():
    assert FIELDS == TelemetryRow._fields and len(set(FIELDS)) == len(FIELDS)


def run_members() -> set[str]:
    """Everything the Run protocol declares: methods, properties and attributes."""
    declared = {n for n in vars(Run) if not n.startswith("_")}
    return declared | set(typing.get_type_hints(Run))


@pytest.mark.parametrize("cls", [ConsoleSimRun, LinkRun])
def test_both_plants_implement_every_member_of_the_run_interface(cls):
    """Methods and properties on the class; attributes set in its constructor (read from the
    source: a LinkRun needs a vehicle on a link to be built)."""
    assigned: set[str] = set()
    for klass in cls.__mro__:
        if klass.__module__.startswith("tmdc_console"):
            tree = ast.parse(Path(typing.cast(str, __import__(klass.__module__, fromlist=["_"]).__file__)).read_text())
            for node in ast.walk(tree):
                if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store) and isinstance(node.value, ast.Name):
                    if node.value.id == "self":
                        assigned.add(node.attr)
    missing = {m for m in run_members() if not hasattr(cls, m) and m not in assigned}
    assert missing == set(), f"{cls.__name__} lacks {sorted(missing)}"
    assert isinstance(cls.caps, Capabilities)


def test_a_simulated_run_is_a_run_at_run_time(tmp_path):
    sc = scenario_from_mapping({"name": "t", "phases": [{"hover": {"duration": 1.0}}]}, "<test>")
    run = ConsoleSimRun.build(sc, True, load_vehicle(DEFAULT_VEHICLE), "tmdc", Gains(), 0, None, {}, ManualPilot(), 60.0)
    try:
        for _ in range(5):
            run.step()
        assert run.time > 0 and run.crash_reason is None and run.payloads() == () and run.link_status() is None
        run.set_motors(False)  # what the session does each tick while its pilot is disarmed
        assert run.motors_on(pilot_armed=False) is False
        run.set_motors(True)
        assert run.motors_on(pilot_armed=True) is True
        assert run.to_safe_state("test") is False  # its safe state is KILL, which the session applies
        with pytest.raises(ValueError, match="MAVLink link"):
            run.set_dry_run(False)
    finally:
        run.close()
