"""Several vehicles in one PyBullet world fly exactly the flights each flies alone.

A sweep's batch puts up to eight vehicles in one world (one ``stepSimulation`` for all), each
in a collision group of its own: they start at the same spot, so any contact between them, any
shared solver state, would show in the numbers. It must not: the rows are compared exactly.
"""

from __future__ import annotations

import os
import signal

import pytest

from tmdc_console.flights.batch import ListSource, batch_key, fly_stream, grouped, run_batch
from tmdc_console.flights.case import Case, CaseFlight, run_case
from tmdc_console.flights.pool import run_cases
from tmdc_console.plants.pybullet_plant import PyBulletPlant, PyBulletWorld, Workspace
from tmdc_console.plants.quiet_pybullet import pb
from tmdc_console.vehicle import load_vehicle

pytestmark = pytest.mark.slow


def scenario(**events) -> dict:
    ev = [{"at": {"phase": "hover", "after": 1.0}, "push": {"force": [0, 0, -15], "duration": 0.3}}]
    for kind, (after, params) in events.items():
        ev.append({"at": {"phase": "hover", "after": after}, kind: params})
    return {
        "name": "batch",
        "vehicle": "paper_quad",
        "phases": [{"takeoff": {"z": 0.5, "vz": 0.4}}, {"hover": {"z": 0.5, "duration": 3.0}}, {"land": {}}],
        "events": ev,
    }


CASES = [
    Case(scenario(), "tmdc", 0),
    Case(scenario(rates=(0.0, {"scale": 0.5, "jitter_ms": 3.0})), "tmdc", 1, overrides={"tmaf.alpha_z": 1.2}),
    Case(scenario(grasp=(1.5, {"name": "box", "mass": 0.5, "where": "jaw"}), release=(2.5, {"name": "box"})), "da", 2),
    Case(scenario(gusts=(0.2, {"rms": 2.0})), "mi", 3),
    # a push that slams it into the ground: a crash ends this run early, the others fly on
    Case(scenario(push=(0.5, {"force": [0, 0, -200], "duration": 0.8})), "tmdc", 4),
    Case(scenario(), "tmdc", 5, overrides={"tmaf.alpha_z": -1.0}),  # refused gains: an error row
]


def same(a: dict, b: dict) -> None:
    assert a["ok"] == b["ok"] and (a["error"] is None) == (b["error"] is None)
    assert a["metrics"] == b["metrics"]  # exact, every float
    assert a["extra"] == b["extra"]


def test_a_batch_gives_each_case_its_single_vehicle_row() -> None:
    alone = [run_case(c) for c in CASES]
    together = run_batch(CASES)
    assert [r["case"] for r in together] == [c.to_dict() for c in CASES]
    for a, b in zip(alone, together, strict=True):
        same(a, b)
    assert alone[4]["metrics"]["crash"] is not None and alone[0]["metrics"]["crash"] is None
    assert not alone[5]["ok"] and "alpha" in alone[5]["error"]
    assert all(r["cpu_s"] > 0 for r in together[:5])


def test_vehicles_joining_a_world_in_flight_fly_their_single_vehicle_rows() -> None:
    # two slots for six cases: each case joins while another is mid-flight (or crashing)
    alone = [run_case(c) for c in CASES]
    rows: dict[int, dict] = {}
    fly_stream(ListSource(enumerate(CASES)), rows.__setitem__, 2)
    assert sorted(rows) == list(range(len(CASES)))
    for i, a in enumerate(alone):
        same(a, rows[i])
        assert rows[i]["case"] == CASES[i].to_dict()


def test_the_pool_with_worlds_gives_the_rows_of_the_pool_without() -> None:
    cases = CASES[:4]
    assert len({batch_key(c) for c in cases}) == 1
    other = Case(scenario() | {"workspace": {"kind": "constrained"}}, "tmdc", 7)
    assert batch_key(other) != batch_key(cases[0])
    assert grouped([*cases, other, cases[0]], [0, 4, 1, 5]) == [0, 1, 5, 4]  # one world per key
    cases = [*cases, other]
    for a, b in zip(
        run_cases(cases, workers=2, progress=False), run_cases(cases, workers=2, progress=False, batch=3), strict=True
    ):
        same(a, b)


def test_a_worker_that_dies_loses_no_case_and_names_the_one_that_kills(tmp_path, monkeypatch) -> None:
    # the workers are forked from this process, so they inherit the patched flight: seed 1
    # kills its worker once (as the OOM killer might), seed 66 every time it flies
    once = tmp_path / "killed-once"
    real = CaseFlight.commanded

    def commanded(self, cmd) -> None:
        if self.run.plant.time > 1.5 and (self.case.seed == 66 or (self.case.seed == 1 and not once.exists())):
            once.touch()
            os.kill(os.getpid(), signal.SIGKILL)
        real(self, cmd)

    monkeypatch.setattr(CaseFlight, "commanded", commanded)
    cases = [*CASES[:4], Case(scenario(), "tmdc", 66)]
    rows = run_cases(cases, workers=2, progress=False, batch=2)
    assert once.exists()
    assert [r["case"] for r in rows] == [c.to_dict() for c in cases]
    for c, row in zip(CASES[:4], rows, strict=False):
        same(run_case(c), row)  # the ones killed with their world mates flew again, alone
    assert not rows[4]["ok"] and rows[4]["error"].startswith("WorkerDied") and "signal 9" in rows[4]["error"]


def test_vehicles_in_one_world_never_touch() -> None:
    spec = load_vehicle("paper_quad")
    world = PyBulletWorld(spec, Workspace())
    plants = [PyBulletPlant(spec, seed=i, world=world) for i in range(3)]
    try:
        for p in plants:
            p.reset(start=(0.0, 0.0, 0.3))  # all in the same place, in the air
            p.open_loop_motors = [0.0] * 4  # they fall onto the ground, onto each other's spot
        for _ in range(600):
            for p in plants:
                p.dyn.pre_step()
            world.step()
            for p in plants:
                p.dyn.post_step()
        bodies = [p.body for p in plants]
        for a in bodies:
            for b in bodies:
                if a != b:
                    assert pb.getContactPoints(a, b, physicsClientId=world.client) == ()
        assert all(p.contact == "ground" for p in plants)
        z = [p.p[2] for p in plants]
        assert max(z) - min(z) < 1e-9  # each rests on the ground alone, none on top of another
    finally:
        for p in plants:
            p.close()
        world.close()
