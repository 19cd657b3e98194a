"""Bad scenario and vehicle files fail with a message naming the file, the key and the problem."""

import pytest

from tmdc_console.scenarios import ScenarioError, load_scenario, scenario_from_mapping
from tmdc_console.vehicle import VehicleError, load_vehicle, vehicle_from_mapping

OK_PHASES = [{"takeoff": {"z": 0.5}}, {"hover": {"duration": 5}}]


@pytest.mark.parametrize(
    "data, pattern",
    [
        ({"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "explode": {}}]}, r"events\[0\]: unknown event 'explode'"),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "grasp": {"mass": -1, "where": "centre"}}]},
            r"events\[0\]\.grasp: mass: Input should be greater than 0",
        ),
        ({"name": "s", "phases": OK_PHASES, "events": [{"push": {}}]}, r"events\[0\]: missing 'at'"),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": {"phase": "hover", "index": 3}, "push": {}}]},
            r"events\[0\]\.at: the scenario has 1 'hover' phase",
        ),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": {"phase": "cruise"}, "push": {}}]},
            r"events\[0\]\.at: phase: .*unknown phase 'cruise'",
        ),
        ({"name": "s", "phases": [{"hover": {"duration": -2}}]}, r"phases\[0\]\.hover: duration: Input should be greater than 0"),
        ({"name": "s", "phases": [{"fly": {}}]}, r"phases\[0\]: unknown phase 'fly'"),
        ({"phases": OK_PHASES}, r"missing required key 'name'"),
        ({"name": "s", "phases": OK_PHASES, "events": [{"at": 0, "grasp": {"mass": 0.5}}]}, r"give exactly one of 'offset'"),
        ({"name": "s", "phases": OK_PHASES, "events": [{"at": 0, "fan": {True: 1}}]}, r"parameter names must be text"),
        ({"name": "s", "phases": OK_PHASES, "workspace": "cave"}, r"workspace: kind: Input should be 'open' or 'constrained'"),
        # NaN, inf and absurd numbers never reach the physics (YAML's .nan and .inf are floats)
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "push": {"force": [float("nan"), 0, 0]}}]},
            r"events\[0\]\.push: force\.0: Input should be a finite number",
        ),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "push": {"force": [1e308, 0, 0]}}]},
            r"events\[0\]\.push: force\.0: Input should be less than or equal to 200",
        ),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "grasp": {"mass": 0.1, "offset": [0, 0, float("inf")]}}]},
            r"events\[0\]\.grasp: offset\.2: Input should be a finite number",
        ),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "fan": {"center": [float("nan"), 0]}}]},
            r"events\[0\]\.fan: center\.0: Input should be a finite number",
        ),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "battery": {"level": float("nan")}}]},
            r"events\[0\]\.battery: level\.",
        ),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": 1, "battery": {"level": 3.0}}]},
            r"events\[0\]\.battery: .*less than or equal to 1",
        ),
        (
            {"name": "s", "phases": OK_PHASES, "events": [{"at": float("nan"), "push": {}}]},
            r"events\[0\]\.at: must be a time of 0",
        ),
        ({"name": "s", "phases": OK_PHASES, "events": [{"at": 1e300, "push": {}}]}, r"events\[0\]\.at: must be a time of 0"),
        ({"name": "s", "phases": OK_PHASES, "duration": 1e300}, r"duration: Input should be less than or equal to 3600"),
        ({"name": "s", "phases": [{"hover": {"duration": 1e300}}]}, r"phases\[0\]\.hover: duration: Input should be less than"),
        (
            {"name": "s", "phases": [{"hover": {"duration": 3000}}, {"hover": {"duration": 3000}}]},
            r"phases: the flight would last 6000 s, longer than 3600 s",
        ),
        ({"name": "s", "phases": [{"hover": {"x": float("nan")}}]}, r"phases\[0\]\.hover: x: Input should be a finite number"),
        ({"name": "s", "phases": [{"velocity": {"v": [0, 1e9, 0]}}]}, r"phases\[0\]\.velocity: v\.1: Input should be less"),
        ({"name": "s", "phases": [{"circle": {"laps": 1e9}}]}, r"phases\[0\]\.circle: laps: Input should be less"),
        ({"name": "s", "phases": [{"step": {"axis": "yaw", "by": 10}}]}, r"phases\[0\]\.step: a yaw step must be within"),
        ({"name": "s", "phases": OK_PHASES, "seed": -1}, r"seed: Input should be greater than or equal to 0"),
    ],
)
def test_bad_scenarios_are_refused_with_file_key_and_problem(data, pattern):
    with pytest.raises(ScenarioError, match=r"^my\.yaml: .*" + pattern):
        scenario_from_mapping(data, "my.yaml")


def test_a_nan_push_in_a_scenario_file_is_refused_by_run(tmp_path):
    """Before: `run` flew it, exited 0 and printed "max tilt nan deg"."""
    from tmdc_console.cli import main

    p = tmp_path / "nan_push.yaml"
    p.write_text(
        "name: nan_push\nphases:\n  - takeoff: {z: 0.5}\n  - hover: {duration: 2}\n"
        "events:\n  - at: 1\n    push: {force: [.nan, 0, 0], duration: 0.3}\n"
    )
    assert main(["run", str(p), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_every_shipped_scenario_loads_and_names_a_shipped_vehicle():
    from tmdc_console.scenarios.model import SCENARIO_DIR

    files = sorted(SCENARIO_DIR.glob("*.yaml"))
    assert len(files) >= 20
    for f in files:
        sc = load_scenario(f)
        load_vehicle(sc.vehicle or "paper_quad")


def test_scenario_file_errors_name_the_path(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError, match=r"broken\.yaml: not valid YAML"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match=r"nope: no such scenario file \(shipped: .*hover_push"):
        load_scenario("nope")


def test_bad_vehicles_are_refused_with_file_key_and_problem(tmp_path):
    base = load_vehicle("paper_quad").model_dump()
    bad = dict(base, airframe=dict(base["airframe"], mass=-1.0))
    with pytest.raises(VehicleError, match=r"^v\.yaml: airframe\.mass: Input should be greater than 0"):
        vehicle_from_mapping(bad, "v.yaml")
    missing = {k: v for k, v in base.items() if k != "rotors"}
    with pytest.raises(VehicleError, match=r"^v\.yaml: rotors: Field required"):
        vehicle_from_mapping(missing, "v.yaml")
    overlap = dict(base, rotors=dict(base["rotors"], arm_length=0.25))
    with pytest.raises(VehicleError, match=r"rotors overlap"):
        vehicle_from_mapping(overlap, "v.yaml")
    rates = dict(base, physics_hz=1100.0)
    with pytest.raises(VehicleError, match=r"must be an integer multiple of flight_controller.rate_hz"):
        vehicle_from_mapping(rates, "v.yaml")
    typo = dict(base, airframe=dict(base["airframe"], masss=2.0))
    with pytest.raises(VehicleError, match=r"airframe\.masss: Extra inputs are not permitted"):
        vehicle_from_mapping(typo, "v.yaml")
    loop = tmp_path / "a.yaml"
    loop.write_text("extends: " + str(loop) + "\nname: a\n")
    with pytest.raises(VehicleError, match="loops back"):
        load_vehicle(loop)


def test_a_user_vehicle_extends_a_shipped_one(tmp_path):
    p = tmp_path / "mine.yaml"
    p.write_text("extends: paper_quad\nname: mine\nrotors:\n  max_thrust: 20.0\n")
    v = load_vehicle(p)
    assert v.rotors.max_thrust == 20.0 and v.rotors.radius == 0.23 and v.gripper is not None
    assert v.hover_thrust_pct == pytest.approx(100 * 3.4 * 9.81 / 80.0)
