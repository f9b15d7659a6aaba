"""pliobot-run's command line as a ROS user expects it: progress in sim time (a bar on a
terminal, flushed plain lines when piped), the ROS_DOMAIN_ID printed and choosable, `--ros-args`
passed through to every node, each node logging whom it waits for and then that it runs; and
`--live`, whose relay leaves the in-process result bit-identical.

The commands run as a user runs them, piped, on this test session's own domain (test/conftest.py).
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import yaml
from mcap.reader import make_reader

from pliobot_control.lab import graph
from pliobot_msgs_py import contract
from pliobot_msgs_py.mcap_io import message_counts
from pliobot_msgs_py.ros.tf_message import TF_TOPIC

BIN = Path(sys.executable).parent
NODES = ("pliobot_sim", "pliobot_controller", "pliobot_mission", "pliobot_recorder")


def _scenario_file(tmp_path, name="cli", duration_s=0.3) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({
        "duration_s": duration_s, "controller": {"gait": "trot", "trajectory": "quintic"},
        "mission": {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [0.1, 10.0]]}}))
    return path


def _run(*args, env=None):
    return subprocess.run([str(BIN / "pliobot-run"), *map(str, args)], capture_output=True, text=True,
                          timeout=600, env=env or dict(os.environ))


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
        progress = graph.Progress(stream)
        for t in (0.0, 0.5, 1.0):
            progress(graph.SimTime("square", t, 1.0))
        progress.close()
    assert piped.getvalue().splitlines() == [f"  square: sim time {t:6.2f} / 1.00 s" for t in (0.0, 0.5, 1.0)]
    assert piped.flushes == 3 and not graph.Progress(piped).continuous
    frames = terminal.getvalue().split("\r")[1:]
    assert len(frames) == 3 and terminal.getvalue().endswith("\n") and graph.Progress(terminal).continuous
    bars = [f[f.index("[") + 1:f.index("]")] for f in frames]
    assert [b.count("#") for b in bars] == [0, 15, 30] and all(len(b) == 30 for b in bars)


def test_a_piped_run_prints_its_domain_its_progress_and_each_nodes_wait_then_run(tmp_path):
    domain = os.environ["ROS_DOMAIN_ID"]
    done = _run(_scenario_file(tmp_path), "--domain-id", domain, "--record", tmp_path / "cli.mcap")
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.splitlines()
    assert f"on ROS_DOMAIN_ID {domain} " in lines[0]
    progress = [float(m.group(1)) for m in map(re.compile(r"  cli: sim time +([\d.]+) / 0.30 s").fullmatch, lines) if m]
    assert len(progress) >= 3 and progress == sorted(progress)
    assert "pybullet build time" not in done.stdout + done.stderr and "argv[0]=" not in done.stdout + done.stderr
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
        counts = message_counts(record)         # either mode's recording gets its /tf
        assert counts[TF_TOPIC] == counts[contract.ODOM.name] == 51 and counts[contract.ROBOT_DESCRIPTION.name] == 1
    bad = _run(scenario, "--ros-args", "-p", "oops")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert bad.stderr.startswith("pliobot-run: --ros-args -p oops: refused by rcl")
    wrong = _run(scenario, "--domain-id", "999")
    assert wrong.returncode == 2 and wrong.stderr.strip() == "pliobot-run: --domain-id = 999 must be in 0..232"


def _per_tick_bytes(record) -> dict[str, list[bytes]]:
    wanted = {t.name for t in contract.PER_TICK_TOPICS}
    out: dict[str, list[bytes]] = {name: [] for name in wanted}
    with open(record, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if channel.topic in wanted:
                out[channel.topic].append(bytes(message.data))
    return out


def test_the_live_view_leaves_the_result_bit_identical(tmp_path):
    """The same run with and without the relay: every per-tick message of the two recordings is
    the same bytes, and the final state the same floats."""
    scenario = graph.load(_scenario_file(tmp_path))
    runs, finals = {}, {}
    for live in (None, 0):
        record = tmp_path / f"live-{live}.mcap"
        summary, _ = graph.run_in_process(scenario, str(record), progress=None, live_port=live)
        assert summary.completed and summary.status == 0, summary.text()
        runs[live] = _per_tick_bytes(record)
        finals[live] = (summary.final_position_m, summary.final_yaw_rad)
    ticks = round(scenario.duration_s / 1e-3) + 1
    assert all(len(runs[None][t.name]) == ticks for t in contract.PER_TICK_TOPICS)
    assert runs[0] == runs[None]
    assert finals[0] == finals[None]
