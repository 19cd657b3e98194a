"""A/B compares like with like: every event records the gains it flew under; B's disturbance
rows are its newest ones under the gains in force now (an earlier push under other gains is not
B), the RMSE rows cover the same span of flight time on both sides, every row says B - A and
which side did better, and a kept flight's label says what flew over the whole flight."""

from __future__ import annotations

from .conftest import airborne, wait_for

PUSH = {"kind": "push", "params": {"force": [0, 0, -15], "duration": 0.3}}


def events(client) -> list[dict]:
    return client.get("/api/scenario/events").json()


def closed_push(client) -> dict:
    client.post("/api/scenario/events", json=PUSH)
    return wait_for(lambda: (lambda e: e if e["kind"] == "push" and not e["open"] else None)(events(client)[-1]), timeout=60)


def row(ab: dict, metric: str) -> dict:
    return next(r for r in ab["rows"] if r["metric"] == metric)


def test_b_is_the_newest_disturbance_under_the_gains_in_force_and_rows_carry_deltas(client):
    client.post("/api/gains/reset")
    airborne(client, 0.5)
    push_a = closed_push(client)
    assert push_a["gains"]["off_paper"] == {} and push_a["gains"]["preset"] == "tmdc"
    # A: 20 s of flight under the paper's gains, then 20 more with alpha_z off them
    t0 = client.get("/api/session").json()["flight_t"]
    assert client.put("/api/gains/tmaf.alpha_z", json={"value": 1.4}).status_code == 200
    wait_for(lambda: client.get("/api/session").json()["flight_t"] > t0 + 12.0, timeout=60)
    st = client.post("/api/references", json={"name": "half paper"}).json()
    label = st["active"]["label"]
    # not "paper gains" (the gains when it was kept are off them), and not only alpha_z 1.4:
    # how long each value flew
    assert "alpha_z 1.4 for 1" in label and "paper gains" not in label, label
    assert client.post("/api/gains/reset").status_code == 200  # B flies the paper's gains again ...
    gains_event = [e for e in events(client) if e["kind"] == "gains"][-1]
    assert gains_event["gains"]["off_paper"] == {}  # ... and the reset's event says so

    # B's only push flew under alpha_z 1.4 (before the reset): not compared with A's
    client.put("/api/gains/tmaf.alpha_z", json={"value": 1.4})
    airborne(client, 0.5)  # a new flight, same gains
    closed_push(client)
    client.post("/api/gains/reset")
    ab = client.get("/api/references/ab").json()
    r = row(ab, "last push: peak z (m)")
    assert r["A"] == push_a["peak_z"] and r["B"] is None and r["delta"] is None and "other gains" in r["note"]
    assert ab["B"].startswith("live:") and "paper gains" in ab["B"]

    # a push under the gains in force is B's, with its delta and the better side
    push_b = closed_push(client)
    assert push_b["gains"]["off_paper"] == {}
    ab = client.get("/api/references/ab").json()
    r = row(ab, "last push: peak z (m)")
    assert r["A"] == push_a["peak_z"] and r["B"] == push_b["peak_z"]
    assert abs(r["delta"] - (r["B"] - r["A"])) < 1e-12 and r["better"] in ("A", "B", "same")
    # the RMSE rows: the same length of flight time on both sides, lined up by the shift
    wa, wb = ab["windows"]["A"], ab["windows"]["B"]
    assert abs((wa[1] - wa[0]) - (wb[1] - wb[0])) < 1e-9 and abs((wb[0] - wa[0]) - ab["shift_s"]) < 1e-9
    rmse = row(ab, "RMSE z (m), same 10 s of flight time")
    tele = client.get("/api/telemetry", params={"since": 0, "limit": 20000}).json()
    f = {name: i for i, name in enumerate(tele["fields"])}

    def rmse_between(t0: float, t1: float) -> float:
        err = [
            r[f["z"]] - (r[f["z_sp"]] if r[f["z_sp"]] is not None else r[f["z"]])
            for r in tele["rows"]
            if r[f["t_flight"]] is not None and t0 <= r[f["t_flight"]] <= t1
        ]
        assert len(err) > 100
        return (sum(e * e for e in err) / len(err)) ** 0.5

    # B's own telemetry over the same window (the API rounds times to 1 us: a sample on an edge
    # may fall either side of it, so each edge is tried both ways)
    edge = 1e-5
    candidates = [rmse_between(wb[0] + a, wb[1] + b) for a in (-edge, edge) for b in (-edge, edge)]
    assert min(abs(rmse["B"] - c) for c in candidates) < 2e-6, (rmse["B"], candidates)
    client.delete("/api/references/half paper")


def test_a_window_a_reference_does_not_span_compares_nothing(client):
    """Lined up by flight time, B 60 s into its flight against an A that flew 10 s: A has no
    numbers for that window (not numbers from another part of its flight)."""
    client.post("/api/gains/reset")
    airborne(client, 0.5)
    t0 = client.get("/api/session").json()["flight_t"]
    wait_for(lambda: client.get("/api/session").json()["flight_t"] > t0 + 3.0, timeout=60)
    client.post("/api/references", json={"name": "short"})
    client.put("/api/references/align", json={"align": "flight time"})
    airborne(client, 0.5)
    t1 = client.get("/api/session").json()["flight_t"]
    wait_for(lambda: client.get("/api/session").json()["flight_t"] > t1 + 24.0, timeout=90)
    ab = client.get("/api/references/ab").json()
    r = row(ab, "RMSE z (m), same 10 s of flight time")
    assert r["A"] is None and r["B"] is not None and r["better"] is None
    client.delete("/api/references/short")


class Markdown:
    content = ""


class Gui:
    """What the Metrics tab builds on: markdown boxes (the real GUI is viser's)."""

    def add_markdown(self, content: str = "") -> Markdown:
        return Markdown()


def test_the_metrics_tab_shows_each_rows_delta_and_better_side(client):
    from tmdc_console.ui.metrics_panel import MetricsPanel

    client.post("/api/gains/reset")
    airborne(client, 0.5)
    closed_push(client)
    client.post("/api/references", json={"name": "tab"})
    client.put("/api/gains/tmaf.alpha_z", json={"value": 1.4})
    closed_push(client)
    panel = MetricsPanel(Gui(), client.app.state.session, Markdown())
    panel.refresh_ab()
    table = panel.ab_table_md.content
    ab = client.get("/api/references/ab").json()
    push = row(ab, "last push: peak z (m)")
    assert "| B - A |" in table and f"{push['delta']:+.3f}" in table
    side = {"A": "A better", "B": "B better", "same": "same"}[push["better"]]
    assert side in table and "alpha_z 1.4" in panel.ab_md.content.replace("\\", "")  # B named by its gains (escaped)
    client.delete("/api/references/tab")
    client.post("/api/gains/reset")
