"""What the live Foxglove stream costs the simulated loop, beside what recording costs.

    python tests/benchmarks/bench_foxglove.py [--seconds 60] [--rounds 3]

The simulated loop (1 kHz physics, 80 Hz controller) flies ``--seconds`` of hover as fast as
it can, in a fresh process per run, in interleaved rounds (every case once per round, so all
see the machine's load of the same minute):

- ``no recording``: the loop alone;
- ``recording``: the loop writing its MCAP;
- ``+ stream, no subscriber``: recording, and the Foxglove server listening (a client
  connected, subscribed to nothing): the recorder has no tap;
- ``+ subscribed client``: a client in another process subscribed to every channel, reading
  everything;
- ``+ stalled client``: a client subscribed to every channel that never reads.

The real-time factor is simulated s / wall s of the unpaced loop (the stream's thread competes
with the loop for the interpreter in the same process, as in the console, and has a fast
flight's messages to send); CPU ms per simulated s is the whole process's, until the stream
has sent its backlog too: what a loop paced to the wall clock (the console's x1) pays per
second of flight. The median over rounds is
printed, with the messages of the last round.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
CASES = ("no recording", "recording", "+ stream, no subscriber", "+ subscribed client", "+ stalled client")

CLIENT = r"""
import asyncio, json, socket, sys, websockets
port, mode = int(sys.argv[1]), sys.argv[2]
async def main():
    sock = socket.socket()
    if mode == "stalled":  # a small receive window, as a client on a network that stopped reading
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", port))
    async with websockets.connect(f"ws://127.0.0.1:{port}/", subprotocols=["foxglove.websocket.v1"], sock=sock,
                                  max_size=None, max_queue=1 if mode == "stalled" else 16) as ws:
        json.loads(await ws.recv()); chans = json.loads(await ws.recv())["channels"]
        if mode != "idle":
            subs = [{"id": i, "channelId": c["id"]} for i, c in enumerate(chans)]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        print("ready", flush=True)
        n = 0
        if mode == "stalled":
            await asyncio.sleep(3600)
        while True:
            try:
                frame = await asyncio.wait_for(ws.recv(), 2.0)
            except (TimeoutError, websockets.ConnectionClosed):
                break
            n += isinstance(frame, bytes)
        print(json.dumps({"messages": n}), flush=True)
asyncio.run(main())
"""


def child(case: str, seconds: float) -> dict:
    sys.path.insert(0, str(REPO))
    from tmdc_console.access.credentials import Credentials
    from tmdc_console.access.rules import GuardPolicy
    from tmdc_console.foxglove.address import StreamAddress
    from tmdc_console.foxglove.stream import FoxgloveStream
    from tmdc_console.loop.runner import SimRun
    from tmdc_console.recording import Recorder
    from tmdc_console.scenarios import scenario_from_mapping
    from tmdc_console.vehicle import load_vehicle

    sc = scenario_from_mapping({"name": "bench", "phases": [{"takeoff": {"z": 0.5}}, {"hover": {"duration": seconds}}]}, "bench")
    with tempfile.TemporaryDirectory() as tmp:
        rec = Recorder(Path(tmp) / "rec", {"bench": True}) if case != "no recording" else None
        stream = client = None
        if case.startswith("+"):
            stream = FoxgloveStream(StreamAddress("127.0.0.1", 0), lambda: rec, GuardPolicy.build(), Credentials())
            port = stream.start()
            mode = {"+ stream, no subscriber": "idle", "+ subscribed client": "read", "+ stalled client": "stalled"}[case]
            client = subprocess.Popen([sys.executable, "-c", CLIENT, str(port), mode], stdout=subprocess.PIPE, text=True)
            assert client.stdout is not None and client.stdout.readline().strip() == "ready"
            end = time.monotonic() + 10
            while mode != "idle" and stream.tapped is not rec and time.monotonic() < end:
                time.sleep(0.01)
        run = SimRun(sc, load_vehicle("paper_quad"), "tmdc", recorder=rec)
        w0, c0 = time.perf_counter(), time.process_time()
        run.run()
        run.close()
        wall = time.perf_counter() - w0
        while stream is not None and stream.pending:  # the stream's backlog is part of its cost
            time.sleep(0.001)
        cpu = time.process_time() - c0
        out = {"sim_s": run.plant.time, "wall_s": wall, "cpu_s": cpu, "messages": None}
        if stream is not None and client is not None:
            if case == "+ stalled client":
                client.kill()
            else:
                line = client.communicate(timeout=60)[0].strip().splitlines()
                out["messages"] = json.loads(line[-1])["messages"] if line and line[-1].startswith("{") else None
            client.wait(timeout=10)
            out["stats"] = vars(stream.stats)
            stream.stop()
        return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated s of hover per run")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.seconds)))
        return 0
    results: dict[str, list[dict]] = {c: [] for c in CASES}
    for r in range(args.rounds):
        for case in CASES:
            proc = subprocess.run(
                [sys.executable, __file__, "--child", case, "--seconds", str(args.seconds)],
                capture_output=True,
                text=True,
                check=True,
                cwd=REPO,
            )
            results[case].append(json.loads(proc.stdout.strip().splitlines()[-1]))
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr, flush=True)
    base = statistics.median(x["sim_s"] / x["wall_s"] for x in results["recording"])
    print(f"{args.seconds:.0f} s of simulated hover, median of {args.rounds} rounds\n")
    print(
        "| case | real-time factor, unpaced (sim s / wall s; range) | vs recording | CPU ms per simulated s | messages sent / client got | skipped |"
    )
    print("|---|---|---|---|---|---|")
    for case in CASES:
        xs = results[case]
        rtfs = [x["sim_s"] / x["wall_s"] for x in xs]
        rtf = statistics.median(rtfs)
        cpu = statistics.median(1e3 * x["cpu_s"] / x["sim_s"] for x in xs)
        stats = xs[-1].get("stats") or {}
        got = xs[-1]["messages"]
        sent = f"{stats.get('sent', '-')} / {got if got is not None else '-'}" if stats else "-"
        print(
            f"| {case} | {rtf:.1f}x ({min(rtfs):.0f}-{max(rtfs):.0f}) | {rtf / base - 1:+.1%} | {cpu:.1f} | {sent} | {stats.get('skipped', '-') if stats else '-'} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
