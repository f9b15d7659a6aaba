"""pliobot-run's command line as a ROS user expects it: progress in sim time (a bar on a
terminal, flushed plain lines when piped), the ROS_DOMAIN_ID printed and choosable, `--ros-args`
passed through to every node, each node logging whom it waits for and then that it runs; and
`--live`, whose relay leaves the in-process result bit-identical.

The commands run as a user runs them, piped, on this test session's own domain (test/conftest.py).
"""

from __future__ import annotations

import io
import json
import os
import re
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

from mcap_ros2._dynamic import generate_dynamic
from run_files import per_tick_bytes, short_scenario_file
from websockets.sync.client import connect

from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load
from pliobot_control.lab.graph.watchdog import Progress, SimTime
from pliobot_msgs_py.mcap_io import message_counts
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.tf_message import TF_STATIC_TOPIC, TF_TOPIC
from pliobot_sim.description import robot_description

BIN = Path(sys.executable).parent
NODES = ("pliobot_sim", "pliobot_controller", "pliobot_mission", "pliobot_recorder")


def _scenario_file(tmp_path, name="cli", duration_s=0.3) -> Path:
    return short_scenario_file(tmp_path, name, duration_s)


def _run(*args, env=None):
    return subprocess.run(
        [str(BIN / "pliobot-run"), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
        env=env or dict(os.environ),
    )


class _Stream(io.StringIO):
    def __init__(self, tty):
        super().__init__()
        self.tty, self.flushes = tty, 0

    def isatty(self):
        return self.tty

    def flush(self):
        self.flushes += 1
        super().flush()


def test_progress_is_a_bar_on_a_terminal_and_flushed_lines_when_piped():
    piped, terminal = _Stream(False), _Stream(True)
    for stream in (piped, terminal):
        progress = Progress(stream)
        for t in (0.0, 0.5, 1.0):
            progress(SimTime("square", t, 1.0))
        progress.close()
    assert piped.getvalue().splitlines() == [
        f"  square: sim time {t:6.2f} / 1.00 s" for t in (0.0, 0.5, 1.0)
    ]
    assert piped.flushes == 3 and not Progress(piped).continuous
    frames = terminal.getvalue().split("\r")[1:]
    assert len(frames) == 3 and terminal.getvalue().endswith("\n") and Progress(terminal).continuous
    bars = [f[f.index("[") + 1 : f.index("]")] for f in frames]
    assert [b.count("#") for b in bars] == [0, 15, 30] and all(len(b) == 30 for b in bars)


def test_a_piped_run_prints_its_domain_its_progress_and_each_nodes_wait_then_run(tmp_path):
    domain = os.environ["ROS_DOMAIN_ID"]
    done = _run(_scenario_file(tmp_path), "--domain-id", domain, "--record", tmp_path / "cli.mcap")
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.splitlines()
    assert f"on ROS_DOMAIN_ID {domain} " in lines[0]
    progress = [
        float(m.group(1))
        for m in map(re.compile(r"  cli: sim time +([\d.]+) / 0.30 s").fullmatch, lines)
        if m
    ]
    assert len(progress) >= 3 and progress == sorted(progress)
    assert (
        "pybullet build time" not in done.stdout + done.stderr
        and "argv[0]=" not in done.stdout + done.stderr
    )
    for node in NODES:
        said = [line for line in done.stderr.splitlines() if f"[{node}]:" in line]
        waiting = next(i for i, line in enumerate(said) if "waiting for" in line)
        running = next(i for i, line in enumerate(said) if "running" in line)
        assert waiting < running, node


def test_ros_args_reach_every_node_in_either_mode(tmp_path):
    """--log-level warn, given after --ros-args, silences every node's INFO lines, in one process
    and as processes; refused ROS arguments are one line, exit 2."""
    scenario = _scenario_file(tmp_path, duration_s=0.05)
    for mode in ((), ("--processes",)):
        record = tmp_path / f"quiet{len(mode)}.mcap"
        done = _run(scenario, *mode, "--record", record, "--ros-args", "--log-level", "warn")
        assert done.returncode == 0, done.stderr[-2000:]
        assert "[INFO]" not in done.stderr and "waiting for" not in done.stderr, mode
        assert "sim time" in done.stdout
        counts = message_counts(record)  # either mode's recording gets its /tf
        assert (
            counts[TF_TOPIC] == counts[contract.ODOM.name] == 51
            and counts[contract.ROBOT_DESCRIPTION.name] == 1
        )
    bad = _run(scenario, "--ros-args", "-p", "oops")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert bad.stderr.startswith("pliobot-run: --ros-args -p oops: refused by rcl")
    wrong = _run(scenario, "--domain-id", "999")
    assert (
        wrong.returncode == 2
        and wrong.stderr.strip() == "pliobot-run: --domain-id = 999 must be in 0..232"
    )


def test_the_live_view_leaves_the_result_bit_identical(tmp_path):
    """The same run with and without the relay: every per-tick message of the two recordings is
    the same bytes, and the final state the same floats."""
    scenario = load(_scenario_file(tmp_path))
    runs, finals = {}, {}
    for live in (None, 0):
        record = tmp_path / f"live-{live}.mcap"
        summary, _ = run_in_process(scenario, str(record), progress=None, live_port=live)
        assert summary.completed and summary.status == 0, summary.text()
        runs[live] = per_tick_bytes(record)
        finals[live] = (summary.final_position_m, summary.final_yaw_rad)
    ticks = round(scenario.duration_s / 1e-3) + 1
    assert all(len(runs[None][t.name]) == ticks for t in contract.PER_TICK_TOPICS)
    assert runs[0] == runs[None]
    assert finals[0] == finals[None]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_websocket_client_watches_a_real_run(tmp_path):
    """The graph itself behind --live (in process): a Foxglove WebSocket client on localhost sees
    every contract topic and the visual ones advertised, and decodes with the advertised schemas
    the sim's own latched URDF, the static frames and the run's odometry and /tf, whose base
    transform is the odometry of its stamp."""
    scenario = load(_scenario_file(tmp_path, "watched", duration_s=1.0))
    port = _free_port()
    got: dict[str, list] = {}
    advertised: dict[str, dict] = {}
    stop = threading.Event()
    wanted = (contract.ROBOT_DESCRIPTION.name, TF_STATIC_TOPIC, TF_TOPIC, contract.ODOM.name)

    def client():
        for _ in range(600):  # until the relay's server is up
            try:
                ws = connect(
                    f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=5
                )
                break
            except OSError:
                time.sleep(0.05)
        else:
            return
        with ws:
            subs, decoders = {}, {}
            while not stop.is_set():
                try:
                    frame = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                except Exception:  # the server stopped with the run
                    return
                if isinstance(frame, bytes):
                    if frame[0] == 1:
                        sub, log_time = struct.unpack_from("<IQ", frame, 1)
                        got.setdefault(subs[sub], []).append((log_time, decoders[sub](frame[13:])))
                    continue
                message = json.loads(frame)
                if message.get("op") != "advertise":
                    continue
                new = [
                    c
                    for c in message["channels"]
                    if c["topic"] in wanted and c["topic"] not in advertised
                ]
                advertised.update({c["topic"]: c for c in message["channels"]})
                for c in new:
                    subs[c["id"]] = c["topic"]
                    decoders[c["id"]] = generate_dynamic(c["schemaName"], c["schema"])[
                        c["schemaName"]
                    ]
                if new:
                    ws.send(
                        json.dumps(
                            {
                                "op": "subscribe",
                                "subscriptions": [
                                    {"id": c["id"], "channelId": c["id"]} for c in new
                                ],
                            }
                        )
                    )

    thread = threading.Thread(target=client, daemon=True)
    thread.start()
    summary, nodes = run_in_process(scenario, progress=None, live_port=port)
    for _ in range(100):  # what is in flight still arrives
        if got.get(TF_TOPIC) and got.get(contract.ROBOT_DESCRIPTION.name):
            break
        time.sleep(0.05)
    stop.set()
    thread.join(timeout=10)
    assert summary.completed and summary.status == 0, summary.text()
    assert {t.name for t in contract.TOPICS} | {TF_TOPIC, TF_STATIC_TOPIC, "/pliobot/scene"} <= set(
        advertised
    )
    assert all(
        advertised[t]["encoding"] == "cdr" and advertised[t]["schemaEncoding"] == "ros2msg"
        for t in wanted
    )
    urdf = got[contract.ROBOT_DESCRIPTION.name][-1][1].data
    assert urdf == robot_description(nodes["pliobot_sim"].sim.config)
    assert len(got[TF_STATIC_TOPIC][0][1].transforms) == 8
    odom = {log_time: m.pose.pose for log_time, m in got[contract.ODOM.name]}
    # The client subscribes to all four channels in one request, which the server applies one
    # channel after the other, and the server stops with the run: a tick's /tf may come without
    # its odometry at either edge of what the client saw, but not inside it.
    first, last = min(odom), max(odom)
    inside = [(log_time, tf) for log_time, tf in got[TF_TOPIC] if first <= log_time <= last]
    missing = [log_time for log_time, _ in inside if log_time not in odom]
    assert len(inside) >= max(1, len(got[TF_TOPIC]) - 2) and not missing, (
        f"/tf at {[t for t, _ in got[TF_TOPIC]][:3]}... ({len(got[TF_TOPIC])}), "
        f"odometry {first}..{last} "
        f"({len(odom)}), /tf without it inside: {missing[:5]}"
    )
    for log_time, tf in inside:
        base, p = tf.transforms[0].transform, odom[log_time]
        assert (base.translation.x, base.translation.y, base.rotation.z, base.rotation.w) == (
            p.position.x,
            p.position.y,
            p.orientation.z,
            p.orientation.w,
        )
