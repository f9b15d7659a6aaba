"""Inputs from outside that ended in a traceback, a hang or a wrong word now end in one line naming
the input, with the documented status (issue #28, item 5): a taken --live port, parameter files
that are FIFOs, too big or of the wrong type, file names that are not UTF-8, a scenario past its
size bound, a stop signal in the first instant of pliobot-run and of its node processes, and a
stop signal sent to the sim alone."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml

from pliobot_control.lab.graph import cli
from pliobot_control.lab.graph.processes import run_processes
from pliobot_control.lab.start_nodes import STOPPED_FROM_OUTSIDE
from pliobot_control.scenario import MAX_SCENARIO_BYTES, ScenarioError, load_scenario
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.ros.membership import children_of
from pliobot_msgs_py.yaml_files import MAX_YAML_BYTES, check_params_files

BIN = Path(sys.executable).parent
SHORT = {"duration_s": 0.3, "mission": {"mode": "yaw_schedule"}}
READ_LIMIT_S = 60.0  # a refusal comes in well under a second; a hang would pass this


def _one_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]


def _scenario(tmp_path, name="short.yaml", **extra) -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump({**SHORT, **extra}))
    return path


def test_a_taken_live_port_is_one_line_before_anything_starts(capsys):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert cli.main(["straight", "--live", str(port)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"--live {port}: the port is taken" in line and "--live 0" in line
    assert not rclpy.ok()


def test_a_params_file_that_is_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "params.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ParameterError, match="is a FIFO, not a file to read"):
        check_params_files(["--ros-args", "--params-file", str(fifo)])
    assert cli.main(["straight", "--ros-args", "--params-file", str(fifo)]) == 2
    assert "is a FIFO" in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    "content, fragment",
    [
        ("pliobot_mission:\n  ros__parameters:\n    use_sim_time: 'true'\n", "use_sim_time"),
        ("x: '" + "a" * (MAX_YAML_BYTES + 1) + "'\n", f"more than the {MAX_YAML_BYTES}"),
        ("FIFO", "is a FIFO"),
    ],
)
def test_a_node_given_a_bad_params_file_exits_2_with_one_line(tmp_path, content, fragment):
    path = tmp_path / "params.yaml"
    if content == "FIFO":
        os.mkfifo(path)
    else:
        path.write_text(content)
    done = subprocess.run(
        [str(BIN / "pliobot-mission"), "--ros-args", "--params-file", str(path)],
        capture_output=True,
        text=True,
        timeout=READ_LIMIT_S,
    )
    assert done.returncode == 2, done.stderr
    assert fragment in _one_line(done.stderr)
    assert "Traceback" not in done.stderr


def test_a_file_name_that_is_not_utf8_is_one_line(tmp_path, capsys):
    name = os.fsdecode(b"short\xff.yaml")
    path = _scenario(tmp_path, name)
    with pytest.raises(ScenarioError, match="the file name is not UTF-8"):
        load_scenario(path)
    assert cli.main([str(path)]) == 2
    assert "short\\xff.yaml: the file name is not UTF-8" in _one_line(capsys.readouterr().err)
    record = str(tmp_path / os.fsdecode(b"run\xfe.mcap"))
    assert cli.main(["straight", "--record", record]) == 2
    assert "--record" in _one_line(capsys.readouterr().err)
    assert not rclpy.ok()


def test_a_scenario_past_its_size_bound_is_refused_at_once(tmp_path):
    """A long path of waypoints (the probe's was 0.64 MB and took 26-60 s to parse): refused by
    its size before any parsing."""
    points = [[i * 1e-3, 0.0] for i in range(MAX_SCENARIO_BYTES // 8)]
    path = _scenario(tmp_path, mission={"mode": "path", "waypoints_m": points})
    assert path.stat().st_size > MAX_SCENARIO_BYTES
    with pytest.raises(ScenarioError, match=f"more than the {MAX_SCENARIO_BYTES} a scenario"):
        load_scenario(path)


@pytest.mark.parametrize("processes", [False, True])
def test_a_stop_signal_in_the_first_instant_prints_no_traceback(tmp_path, processes):
    """SIGINT as soon as pliobot-run's entry point has its handlers (while it imports the
    runner, about a second), and, as processes, 1.5 s later as well (while the node processes
    import theirs): no traceback anywhere, the signal's status. (The interpreter's own start-up,
    before any of the project's code runs, is Python's: a SIGINT there ends it with Python's
    own message, so the test waits for the entry point's handlers, read from /proc.)"""
    argv = [str(BIN / "pliobot-run"), str(_scenario(tmp_path))]
    argv += ["--processes"] if processes else []
    delays = (0.0,) if not processes else (0.0, 1.5)
    for delay in delays:
        run = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + READ_LIMIT_S
        while not _catches(run.pid, signal.SIGTERM) and time.monotonic() < deadline:
            time.sleep(0.005)  # Python catches SIGINT by itself; SIGTERM only once entry.py ran
        assert _catches(run.pid, signal.SIGTERM), "pliobot-run never installed its handlers"
        time.sleep(delay)
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=120)
        assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
        assert run.returncode == 128 + signal.SIGINT, (delay, out, err)


def _catches(pid: int, sig: int) -> bool:
    """Whether process `pid` has a handler for `sig` (SigCgt in /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) >> (sig - 1) & 1)


@pytest.mark.parametrize(
    "name, module",
    [
        ("pliobot_sim", "pliobot_sim.sim_node"),
        ("pliobot_controller", "pliobot_control.controller_node"),
    ],
)
def test_a_stop_signal_to_one_node_alone_is_named(tmp_path, name, module):
    """SIGTERM to one node's process (not to pliobot-run) once the run goes: the summary says
    that node was stopped by a signal from outside (the sim: before its duration), not a
    wall-time limit nor "exited with status 0" (exit 1)."""
    scenario = load_scenario(_scenario(tmp_path, duration_s=30.0))
    sent = []

    def progress(_line):
        if sent:
            return
        for pid in _children_running(module):
            os.kill(pid, signal.SIGTERM)
            sent.append(pid)

    progress.continuous = True
    summary = run_processes(scenario, progress=progress, max_wall_s=120.0)
    assert sent
    assert not summary.completed
    assert f"{name} {STOPPED_FROM_OUTSIDE}" in summary.reason, summary.reason
    assert "wall-time limit" not in summary.text()
    assert summary.status == 1, summary.text()


def _children_running(module: str) -> list[int]:
    """This process's children whose command line runs `module`."""
    out = []
    for pid in children_of(os.getpid()):
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if f"from {module} import main" in cmdline:
            out.append(pid)
    return out
