"""Benchmark: what `pliobot-run --live` costs the real-time factor, side by side.

A script, not a test (not collected; prints, never asserts a time).

    .venv/bin/python test/benchmarks/bench_live.py [--scenario straight-trot] [--duration-s 4]
        [--repeats 3]

Runs the scenario (a copy with its duration shortened) through `pliobot-run` in one process,
repeatedly and interleaved, three ways: without the live view; with `--live PORT` and no client;
with `--live PORT` and a WebSocket client (the `websockets` package, Foxglove's protocol)
subscribed to every advertised channel and reading every frame. Reports each way's real-time
factors (pliobot-run's own summary), their median, and the ratio of medians against the run
without the view.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml
from websockets.sync.client import connect

from pliobot_control.scenario import resolve

BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _client(port: int, stop: threading.Event, frames: list) -> None:
    deadline = time.monotonic() + 60
    while not stop.is_set() and time.monotonic() < deadline:
        try:
            ws = connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=2)
            break
        except OSError:
            time.sleep(0.1)
    else:
        return
    with ws:
        subscribed = set()
        while not stop.is_set():
            try:
                frame = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # the server stopped: the run is over
                return
            if isinstance(frame, bytes):
                frames[0] += 1
                continue
            message = json.loads(frame)
            if message.get("op") == "advertise":
                new = [c for c in message["channels"] if c["id"] not in subscribed]
                subscribed.update(c["id"] for c in new)
                ws.send(
                    json.dumps(
                        {
                            "op": "subscribe",
                            "subscriptions": [{"id": c["id"], "channelId": c["id"]} for c in new],
                        }
                    )
                )


def _run(scenario: Path, way: str) -> tuple[float, int]:
    args = [str(BIN / "pliobot-run"), str(scenario)]
    stop, frames, thread = threading.Event(), [0], None
    if way != "off":
        port = _free_port()
        args += ["--live", str(port)]
        if way == "client":
            thread = threading.Thread(target=_client, args=(port, stop, frames), daemon=True)
            thread.start()
    done = subprocess.run(args, capture_output=True, text=True, env=dict(os.environ))
    stop.set()
    if thread is not None:
        thread.join(timeout=5)
    match = re.search(r"real-time factor ([\d.]+)", done.stdout)
    if done.returncode != 0 or not match:
        raise SystemExit(f"{way}: pliobot-run failed ({done.returncode}): {done.stderr[-500:]}")
    return float(match.group(1)), frames[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="straight-trot")
    parser.add_argument("--duration-s", type=float, default=4.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--json", type=Path, help="also write the medians here (test/benchmarks/speed.py)"
    )
    args = parser.parse_args()
    document = yaml.safe_load(resolve(args.scenario).read_text())
    document["duration_s"] = args.duration_s
    folder = Path(tempfile.mkdtemp(prefix="bench-live-"))
    scenario = folder / f"{args.scenario}.yaml"
    scenario.write_text(yaml.safe_dump(document))
    ways = ("off", "live", "client")
    rtf = {way: [] for way in ways}
    for repeat in range(args.repeats):
        for way in ways:
            value, frames = _run(scenario, way)
            rtf[way].append(value)
            print(
                f"repeat {repeat + 1} {way:6s} RTF {value:.3f}"
                + (f" ({frames} frames received)" if way == "client" else ""),
                flush=True,
            )
    base = statistics.median(rtf["off"])
    print(
        f"{args.scenario}, {args.duration_s:g} s sim time, {args.repeats} repeats, in one process:"
    )
    for way, label in zip(
        ways, ("without --live", "--live, no client", "--live, a client on every channel")
    ):
        med = statistics.median(rtf[way])
        print(
            f"  {label:34s} median RTF {med:.3f}  ({med / base:.2f} x without)  all: "
            + ", ".join(f"{v:.3f}" for v in rtf[way])
        )
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "scenario": args.scenario,
                    "repeats": args.repeats,
                    "rows": {
                        label: statistics.median(rtf[way])
                        for way, label in zip(
                            ways,
                            (
                                "without --live",
                                "--live, no client",
                                "--live, a client on every channel",
                            ),
                        )
                    },
                }
            )
        )


if __name__ == "__main__":
    main()
