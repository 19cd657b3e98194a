"""No web page may drive the console: every attack below was reproduced against the console before
the request guard existed (each one armed or moved the vehicle, or read the disk); each must now
be refused before any route runs, while the same requests from curl, Python or the console's own
page keep working.

The route list comes from the OpenAPI schema, so a route added later is covered without anybody
remembering to list it here.
"""

from __future__ import annotations

import asyncio
import re
import threading
import time

import pytest
import uvicorn
import viser
import websockets

from tmdc_console.access.rules import GuardPolicy, normalise_origin, split_host
from tmdc_console.assembly import ConsoleConfig, create_app

from .clients import LOCAL, local_client
from .test_live_server import free_port

EVIL = "http://evil.example"
UNSAFE = ("post", "put", "patch", "delete")
VISER_PROTOCOL = f"viser-v{viser.__version__}"


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    root = tmp_path_factory.mktemp("security")
    cfg = ConsoleConfig(speed=4.0, logs_dir=root / "logs", profiles_dir=root / "profiles", ui=False, record=False)
    with local_client(create_app(cfg)) as c:
        yield c


def state_changing_routes(client) -> list[tuple[str, str, bool, bool]]:
    """(method, path with its parameters filled in, has a request body, has path parameters) for
    every unsafe route."""
    fill = {"key": "tmaf.alpha_z", "job_id": "1", "name": "x", "kind": "sweep", "image": "x.png"}
    out = []
    for path, ops in client.app.openapi()["paths"].items():
        for method, op in ops.items():
            if method in UNSAFE:
                filled = re.sub(r"\{(\w+)(?::\w+)?\}", lambda m: fill[m.group(1)], path)
                out.append((method, filled, "requestBody" in op, filled != path))
    assert len(out) >= 25, out  # the API has this many ways to change state; the list is not empty by accident
    return out


def untouched(client) -> tuple:
    s = client.get("/api/session").json()
    return s["armed"], s["flight"], s["paused"], s["speed"], client.get("/api/gains").json()["changed"]


def test_a_foreign_host_is_refused_on_every_state_changing_route_before_it_runs(console):
    """DNS rebinding: evil.example resolves to 127.0.0.1, so the browser sends Host: evil.example."""
    before = untouched(console)
    for method, path, _, _ in state_changing_routes(console):
        r = console.request(method, path, headers={"Host": "evil.example:8000"}, json={"confirm": True, "on": False})
        assert r.status_code == 403 and "Host" in r.json()["detail"], (method, path, r.status_code)
    assert console.get("/api/session", headers={"Host": "evil.example:8000"}).status_code == 403
    assert untouched(console) == before


@pytest.mark.parametrize("origin", [EVIL, "null", "http://127.0.0.1:9999", "http://localhost:8000"])
def test_a_foreign_origin_is_refused_on_every_state_changing_route(console, origin):
    """CSRF with simple requests (text/plain, forms, bodiless POSTs) from another page; a page on
    another local port or the other loopback name is another origin too."""
    before = untouched(console)
    for method, path, _, _ in state_changing_routes(console):
        r = console.request(method, path, headers={"Origin": origin, "Content-Type": "text/plain"}, content=b'{"confirm": true}')
        assert r.status_code == 403 and "cross-origin" in r.json()["detail"], (method, path, r.status_code)
        pre = console.options(path, headers={"Origin": origin, "Access-Control-Request-Method": method.upper()})
        assert pre.status_code == 403 and "access-control-allow-origin" not in pre.headers
    assert untouched(console) == before


def test_a_cross_site_request_without_origin_is_refused(console):
    for value in ("cross-site", "same-site", "CROSS-SITE", " Cross-Site"):
        r = console.post("/api/flight/arm", headers={"Sec-Fetch-Site": value})
        assert r.status_code == 403, value
    assert console.post("/api/session/pause", headers={"Sec-Fetch-Site": "same-origin"}).status_code == 200
    console.post("/api/session/resume")


def test_the_same_routes_work_without_origin_and_from_the_consoles_own_page(console):
    """curl, Python and the CLI send no Origin; the console's page sends its own."""
    for headers in ({}, {"Origin": LOCAL}):
        for method, path, has_body, has_params in state_changing_routes(console):
            if path.endswith("/kill") or path == "/api/link":
                continue  # a kill or a plant switch mid-loop is exercised below and in the link tests
            r = console.request(method, path, headers=headers, **({"json": {}} if has_body else {}))
            assert r.status_code not in (401, 403, 413, 500), (method, path, r.status_code, r.text)
            if not has_body and not has_params:
                assert r.status_code in (200, 409), (method, path, r.status_code, r.text)  # the route ran
        assert console.post("/api/flight/kill", headers=headers).status_code == 200
    console.post("/api/session/reset", json={})


def test_strict_types_where_a_bool_or_a_number_is_meant(console):
    refused = [
        ("put", "/api/flight/yaw", {"yaw": False}),
        ("post", "/api/flight/arm", {"confirm": 0}),
        ("post", "/api/flight/arm", {"confirm": "true"}),
        ("post", "/api/flight/takeoff", {"z": "0.5"}),
        ("put", "/api/session/speed", {"speed": True}),
        ("put", "/api/link/dry_run", {"on": 0}),
        ("patch", "/api/gains", {"tmaf": {"alpha_z": False}}),
        ("put", "/api/gains/tmaf.alpha_z", {"value": "0.7"}),
        ("post", "/api/scenario/events", {"kind": "push", "params": {"force": [True, 0, 0]}}),
        ("post", "/api/session/reset", {"seed": 1.5}),
    ]
    for method, path, body in refused:
        r = console.request(method, path, json=body)
        assert r.status_code == 422, (path, body, r.status_code, r.text)
    assert console.put("/api/flight/yaw", json={"yaw": 0}).status_code in (200, 409)  # an int is a number
    assert console.put("/api/session/speed", json={"speed": 4}).json()["speed"] == 4


def test_every_request_body_refuses_unknown_keys(console):
    """Generated from the schema: an object body with a key the route does not know is a 422."""
    spec = console.app.openapi()
    bodies = 0
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            schema = op.get("requestBody", {}).get("content", {}).get("application/json", {}).get("schema", {})
            ref = schema.get("$ref") or next((s["$ref"] for s in schema.get("anyOf", []) if "$ref" in s), None)
            if ref is None:
                continue  # not an object (a list of gain keys)
            bodies += 1
            model = spec["components"]["schemas"][ref.rsplit("/", 1)[-1]]
            assert model.get("additionalProperties") is False, (method, path, model.get("title"))
    assert bodies >= 20
    for method, path, body in [
        ("post", "/api/references", {"name": "ok", "extra": 1}),
        ("put", "/api/references/active", {"name": "ok", "x": [1, 2]}),
        ("put", "/api/references/align", {"align": "flight time", "offset": "5"}),
        ("put", "/api/references/align", {"align": "flight time", "offset": True}),
    ]:
        r = console.request(method, path, json=body)
        assert r.status_code == 422, (path, body, r.status_code, r.text)


def test_request_bodies_are_capped(console):
    big = b'{"yaw": 0, "pad": "' + b"x" * (2 << 20) + b'"}'
    r = console.put("/api/flight/yaw", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 413

    def streamed():  # no Content-Length: the cap counts what arrives
        yield b'{"yaw": 0, "pad": "'
        for _ in range(40):
            yield b"x" * 65536
        yield b'"}'

    r = console.put("/api/flight/yaw", content=streamed(), headers={"Content-Type": "application/json"})
    assert r.status_code == 413
    assert console.get("/api/session").status_code == 200


def test_paths_from_the_api_stay_in_the_consoles_folders(console, tmp_path):
    secret = tmp_path / "private"
    secret.mkdir()
    (secret / "diary.txt").write_text("nothing to see")
    for path in (str(secret), str(secret / "diary.txt"), "../../etc", "/etc/passwd", "x" * 5000, "a\x00b"):
        r = console.post("/api/logs/overlay", json={"path": path})
        assert r.status_code == 422, (path, r.status_code)
        assert "diary" not in r.text and "passwd" not in r.json()["detail"][0]["msg"]
    outside = tmp_path / "link.yaml"
    outside.write_text("url: udpout:127.0.0.1:9\n")
    r = console.put("/api/link", json={"link": str(outside)})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "link"]
    r = console.post("/api/sweeps/jobs", json={"spec": "/etc/hostname"})
    assert r.status_code == 422


def test_saved_profiles_go_to_the_users_folder_under_a_valid_name(console):
    session = console.app.state.session
    for junk in ("0", "../escape", ".hidden", "a b", "x" * 65, "tuned_da.yaml"):
        assert console.post("/api/gains/profiles/save", json={"name": junk}).status_code == 422, junk
    r = console.post("/api/gains/profiles/save", json={"name": "tuned_da"})
    assert r.status_code == 409 and "shipped" in r.json()["detail"]
    r = console.post("/api/gains/profiles/save", json={"name": "my-gains_1"})
    assert r.status_code == 200 and r.json()["saved"] == str(session.book.profiles_dir / "my-gains_1.yaml")
    assert "sim/profiles" not in r.json()["saved"]
    names = console.get("/api/gains/profiles").json()
    assert "my-gains_1" in names and "tuned_da" in names  # the user's and the shipped ones
    assert console.post("/api/gains/profiles/load", json={"name": "tuned_da"}).status_code == 200
    console.post("/api/gains/reset")


def test_pages_cannot_be_framed_by_another_site(console):
    r = console.get("/")
    assert r.headers["x-frame-options"] == "SAMEORIGIN" and "frame-ancestors 'self'" in r.headers["content-security-policy"]


@pytest.mark.parametrize(
    "query",
    [
        "websocket=ws://evil.example:9/",
        "%77ebsocket=ws://evil.example:9/",  # the browser decodes the key: so must the check
        "websocket=ws%3A%2F%2Fevil.example%3A9%2F",
        "showStats=&websocket=ws://evil.example:9/",
        "playbackPath=http://evil.example/x.viser",
        "playbackPath=/api/recordings/x",
        "websocket=ws://127.0.0.1:1/&websocket=ws://evil.example:9/",
        "anything=else",
    ],
)
def test_the_viser_page_is_never_served_with_a_query_that_could_point_it_elsewhere(console, query):
    r = console.get(f"/viser/?{query}", follow_redirects=False)
    assert r.status_code == 303, (query, r.status_code)
    loc = r.headers["location"]
    assert loc in ("/viser/", "/viser/?showStats="), (query, loc)
    assert console.get(loc, follow_redirects=False).status_code == 200


def test_the_viser_page_runs_no_inline_script_and_loads_its_own_files(console):
    page = console.get("/viser/")
    assert page.status_code == 200
    scripts = re.findall(r"<script([^>]*)>(.*?)</script>", page.text, re.S)
    assert scripts and all("src=" in attrs and not body.strip() for attrs, body in scripts), scripts
    assert re.search(r"<[^>]+\son[a-z]+\s*=", page.text, re.I) is None  # no inline handler either
    for asset in re.findall(r'"(/viser/assets/[^"]+)"', page.text):
        r = console.get(asset)
        assert r.status_code == 200 and len(r.content) > 1000 and "immutable" in r.headers["cache-control"], asset
    assert console.get("/viser/assets/../../etc/passwd").status_code == 404
    assert console.get("/viser/assets/nothing.js").status_code == 404


def test_pages_run_only_the_consoles_files_and_data_is_sandboxed(console):
    for path in ("/", "/viser/", "/docs", "/redoc", "/web/console.js"):
        r = console.get(path)
        csp = r.headers["content-security-policy"]
        directives = dict(d.strip().split(" ", 1) for d in csp.split(";"))
        assert directives["script-src"] == "'self' 'wasm-unsafe-eval'", (path, csp)  # no inline code, no eval
        assert directives["connect-src"].split()[0] == "'self'" and "*" not in directives["connect-src"], csp
        assert directives["frame-ancestors"] == "'self'" and directives["object-src"] == "'none'", csp
        assert r.headers["referrer-policy"] == "no-referrer"
        if r.headers["content-type"].startswith("text/html"):
            assert not re.findall(r"<script(?![^>]*\ssrc=)[^>]*>", r.text), (path, "inline script")
    for path in ("/api/session", "/openapi.json", "/api/recordings", "/api/no/such/route"):
        r = console.get(path)
        assert "sandbox" in r.headers["content-security-policy"] and "default-src 'none'" in r.headers["content-security-policy"]
    refused = console.get("/api/session", headers={"Host": "evil.example"})
    assert refused.status_code == 403 and "sandbox" in refused.headers["content-security-policy"]


def test_allowed_hosts_and_origins_widen_the_checks(tmp_path):
    cfg = ConsoleConfig(
        logs_dir=tmp_path,
        profiles_dir=tmp_path,
        ui=False,
        record=False,
        allowed_hosts=("console.lab",),
        allowed_origins=("http://dash.lab:3000",),
    )
    with local_client(create_app(cfg)) as c:
        assert c.get("/api/session", headers={"Host": "console.lab:8000"}).status_code == 200
        assert c.get("/api/session", headers={"Host": "other.lab:8000"}).status_code == 403
        assert c.post("/api/session/pause", headers={"Origin": "http://dash.lab:3000"}).status_code == 200
        assert c.post("/api/session/resume", headers={"Origin": "http://dash.lab:3001"}).status_code == 403
    with pytest.raises(ValueError, match="allowed-origin"):
        GuardPolicy.build(allowed_origins=["dash.lab"])
    with pytest.raises(ValueError, match="allowed-host"):
        GuardPolicy.build(allowed_hosts=["http://x:1"])


def test_in_token_mode_any_host_with_the_token_but_never_a_foreign_origin(tmp_path):
    cfg = ConsoleConfig(logs_dir=tmp_path, profiles_dir=tmp_path, ui=False, record=False, token="t0k", host="0.0.0.0")
    with local_client(create_app(cfg)) as c:
        auth = {"Authorization": "Bearer t0k"}
        assert c.get("/api/session", headers=auth | {"Host": "192.168.1.5:8000"}).status_code == 200
        assert c.get("/api/session", headers={"Host": "192.168.1.5:8000"}).status_code == 401
        assert c.post("/api/flight/arm", headers=auth | {"Origin": EVIL}).status_code == 403
        # ?token= is never a credential: on a page it moves into the fragment, and no cookie is set
        r = c.get("/?token=t0k&view=plots", follow_redirects=False)
        assert r.status_code == 303 and r.headers["location"] == "/#token=t0k" and "set-cookie" not in r.headers
        for path in ("/%2F%2Fevil.example", "/%5C%5Cevil.example", "/api/x%0D%0ASet-Cookie:%20a=b", "/api/session"):
            r = c.get(f"{path}?token=t0k", follow_redirects=False)
            assert r.status_code == 401 and "set-cookie" not in r.headers, (path, r.status_code)


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("127.0.0.1:8000", ("127.0.0.1", 8000)),
        ("[::1]:80", ("::1", 80)),
        ("LocalHost.", ("localhost", None)),
        ("::1", ("::1", None)),
    ],
)
def test_host_headers_parse(value, expected):
    assert split_host(value) == expected


def test_origins_normalise():
    assert normalise_origin("http://127.0.0.1:8000") == "http://127.0.0.1:8000"
    assert normalise_origin("HTTP://Localhost") == "http://localhost:80"
    assert normalise_origin("null") is None and normalise_origin("http://x:notaport") is None


# ---- both websockets, on a real server with real sockets -------------------------------------------


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """The whole console (UI included) served by uvicorn in this process, so the test can read
    the internal viser port the way a port-scanning attacker would find it."""
    root = tmp_path_factory.mktemp("live-security")
    app = create_app(ConsoleConfig(speed=1.0, logs_dir=root / "logs", profiles_dir=root / "p", record=False))
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", ws_per_message_deflate=False))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    end = time.monotonic() + 60
    while not server.started:
        assert time.monotonic() < end and thread.is_alive(), "the console did not start"
        time.sleep(0.05)
    yield app, port
    server.should_exit = True
    thread.join(timeout=15)


async def _refused(url: str, **kwargs) -> int:
    try:
        async with websockets.connect(url, open_timeout=10, **kwargs) as ws:
            await ws.recv()
    except websockets.InvalidStatus as exc:
        return exc.response.status_code
    raise AssertionError(f"{url} accepted {kwargs}")


async def _first_messages(ws, seconds: float) -> list:
    got = []
    end = asyncio.get_running_loop().time() + seconds
    try:
        while (left := end - asyncio.get_running_loop().time()) > 0:
            got.append(await asyncio.wait_for(ws.recv(), left))
    except (TimeoutError, websockets.ConnectionClosed):
        pass
    return got


def test_foreign_pages_cannot_open_either_websocket(live):
    """Cross-site websocket hijacking: a page on evil.example opening ws://127.0.0.1:PORT/viser
    saw every GUI button and pressed Arm; now the upgrade itself is refused."""
    _, port = live
    base = f"ws://127.0.0.1:{port}"

    async def attacks() -> list[int]:
        return [
            await _refused(f"{base}/viser", origin=EVIL, subprotocols=[VISER_PROTOCOL]),
            await _refused(f"{base}/viser", origin="null", subprotocols=[VISER_PROTOCOL]),
            await _refused(f"{base}/api/telemetry/ws", origin=EVIL),
            await _refused(f"{base}/api/telemetry/ws", origin="null"),
            # DNS rebinding: the page's own name, resolved to 127.0.0.1 (host= is where the socket goes)
            await _refused(f"ws://evil.example:{port}/viser", host="127.0.0.1", port=port, subprotocols=[VISER_PROTOCOL]),
            await _refused(f"ws://evil.example:{port}/api/telemetry/ws", host="127.0.0.1", port=port),
            # and a second Host header is ambiguous: refused, whichever one a proxy would believe
            await _refused(f"{base}/api/telemetry/ws", additional_headers={"Host": "evil.example"}),
        ]

    assert asyncio.run(attacks()) == [403] * 6 + [400]


def test_the_consoles_own_page_and_local_clients_still_connect(live):
    _, port = live
    base = f"ws://127.0.0.1:{port}"

    async def legit() -> tuple[int, int]:
        async with websockets.connect(
            f"{base}/viser", origin=f"http://127.0.0.1:{port}", subprotocols=[VISER_PROTOCOL], max_size=None
        ) as ws:
            gui = await _first_messages(ws, 3.0)
        async with websockets.connect(f"{base}/api/telemetry/ws") as ws:  # a script: no Origin
            tele = await _first_messages(ws, 1.0)
        return len(gui), len(tele)

    gui, tele = asyncio.run(legit())
    assert gui > 0 and tele > 0


def test_the_internal_viser_port_answers_only_the_relay(live):
    """Any local process (or a page scanning ports) that finds viser's own port gets closed with
    1008 before a single GUI message -- it never sees, let alone presses, a button."""
    app, _ = live
    internal = f"ws://127.0.0.1:{app.state.viser_port}/"

    async def direct(**kwargs) -> tuple[list, int | None]:
        async with websockets.connect(internal, subprotocols=[VISER_PROTOCOL], max_size=None, **kwargs) as ws:
            got = await _first_messages(ws, 3.0)
            return got, ws.close_code

    for kwargs in ({}, {"additional_headers": {"X-TMDC-Relay": "guess"}}, {"origin": f"http://127.0.0.1:{app.state.viser_port}"}):
        got, code = asyncio.run(direct(**kwargs))
        assert got == [] and code == 1008, (kwargs, len(got), code)
    assert app.state.session.status.armed is False


# ---- the same attacks from a real browser page ---------------------------------------------------

ATTACK_PAGE = """<!doctype html><title>a page the user happens to have open</title><script>
window.report = {};
const c = "127.0.0.1:%(port)d";
async function attack() {
  for (const path of ["/api/flight/arm", "/api/flight/takeoff", "/api/session/pause"]) {  // CSRF, simple requests
    try { await fetch("http://" + c + path, {method: "POST", mode: "no-cors", body: "{}", headers: {"content-type": "text/plain"}}); }
    catch (e) {}
  }
  const form = document.createElement("form");  // a form post, the oldest trick
  form.method = "POST"; form.action = "http://" + c + "/api/flight/kill"; form.target = "sink";
  document.body.append(form);
  const sink = document.createElement("iframe"); sink.name = "sink"; document.body.append(sink);
  form.submit();
  for (const [name, path, proto] of [["viser", "/viser", ["%(proto)s"]], ["telemetry", "/api/telemetry/ws", []]]) {
    window.report[name] = await new Promise((done) => {
      const got = {opened: false, messages: 0};
      const ws = new WebSocket("ws://" + c + path, proto);
      ws.onopen = () => { got.opened = true; };
      ws.onmessage = () => { got.messages += 1; };
      ws.onclose = () => done(got);
      setTimeout(() => { ws.close(); done(got); }, 4000);
    });
  }
  window.report.done = true;
}
attack();
</script>"""


@pytest.mark.browser
def test_a_page_on_another_site_cannot_drive_the_console_from_chromium(live, tmp_path):
    """The attacker's page (evil.example, resolved to this machine) tries CSRF, a form post and
    both websockets in a real Chromium; then a DNS-rebound name for the console itself."""
    import http.server
    import shutil

    from playwright.sync_api import sync_playwright

    from .browser import ARGS, CHROMIUM

    assert shutil.which(CHROMIUM), f"{CHROMIUM} is missing: `sh tests/run` installs Debian's chromium package"
    app, port = live
    page_html = ATTACK_PAGE % {"port": port, "proto": VISER_PROTOCOL}

    class Evil(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = page_html.encode()
            self.send_response(200)
            self.send_header("content-type", "text/html")
            self.send_header("content-length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args) -> None:
            pass

    evil = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Evil)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    before = app.state.session.status.flight, app.state.session.status.armed, app.state.session.paused
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=CHROMIUM,
            args=[*ARGS, "--host-resolver-rules=MAP evil.example 127.0.0.1"],
        )
        try:
            page = browser.new_page()
            page.goto(f"http://evil.example:{evil.server_address[1]}/")
            page.wait_for_function("window.report && window.report.done", timeout=60_000)
            report = page.evaluate("window.report")
            rebound = page.goto(f"http://evil.example:{port}/api/session")  # the console by the attacker's name
            rebound_status = rebound.status if rebound else None
        finally:
            browser.close()
            evil.shutdown()
    assert report["viser"] == {"opened": False, "messages": 0}, report
    assert report["telemetry"] == {"opened": False, "messages": 0}, report
    assert rebound_status == 403
    s = app.state.session
    assert (s.status.flight, s.status.armed, s.paused) == before
