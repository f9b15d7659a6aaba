"""The node starter: the same executables as `[project.scripts]`, run by this interpreter; a node
that exits is named with its status and the others are stopped by SIGINT (SIGKILL past the
timeout). Stand-in nodes are one-line Python processes; one test starts the real nodes with a
parameter the controller refuses. (The recorder finishing its file on SIGINT or SIGTERM:
test/ros/test_recorder_signals.py; on a stop by the runner: test_graph's processes runs.)
"""

from __future__ import annotations

import os
import pwd
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from pliobot_control.lab import start_nodes
from pliobot_control.lab.graph.node_params import load, node_parameters, write_params_file
from pliobot_control.lab.start_nodes import DomainLock, NodeGraph

ROOT = Path(__file__).resolve().parents[2]

# Stand-in nodes: each writes argv[1] once its SIGINT handler is set, then sleeps. The first
# answers SIGINT by writing "SIGINT" to argv[2] and exiting 0; the second ignores SIGINT.
ON_SIGINT = (
    "import pathlib, signal, sys, time; "
    "signal.signal(signal.SIGINT, lambda *a: (pathlib.Path(sys.argv[2]).write_text("
    "'SIGINT'), sys.exit(0))); pathlib.Path(sys.argv[1]).touch(); time.sleep(60)"
)
IGNORES_SIGINT = (
    "import pathlib, signal, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "pathlib.Path(sys.argv[1]).touch(); time.sleep(60)"
)


def _wait(predicate, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(0.02)
    return predicate()


def test_each_node_is_its_installed_executable_run_by_this_interpreter(tmp_path):
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    by_module = {target.split(":")[0]: target for target in scripts.values()}
    for name, module in (start_nodes.RECORDER,) + start_nodes.NODES:
        assert by_module[module] == f"{module}:main", name
    graph = NodeGraph.from_params(tmp_path / "p.yaml", record=True)
    assert [name for name, _ in graph.nodes] == [
        "pliobot_recorder",
        "pliobot_controller",
        "pliobot_mission",
        "pliobot_sim",
    ]
    for _, argv in graph.nodes:
        assert argv[0] == sys.executable
        assert argv[-3:] == ["--ros-args", "--params-file", str(tmp_path / "p.yaml")]


def test_a_node_that_exits_is_named_and_the_others_are_stopped_by_sigint(tmp_path):
    ready, marker = tmp_path / "ready", tmp_path / "stopped"
    graph = NodeGraph(
        [
            ("early", [sys.executable, "-c", "import sys; sys.exit(3)"]),
            ("waiting", [sys.executable, "-c", ON_SIGINT, str(ready), str(marker)]),
        ]
    )
    graph.start()
    try:
        assert _wait(lambda: graph.failure() is not None and ready.exists())
        assert graph.failure() == "early exited with status 3"
        # The nodes share a process group of their own: a terminal's Ctrl-C reaches only us.
        groups = {os.getpgid(p.pid) for p in graph.processes.values() if p.poll() is None}
        assert groups and os.getpgid(0) not in groups
    finally:
        statuses = graph.stop(timeout_s=20.0)
    assert statuses == {"early": 3, "waiting": 0}
    assert marker.read_text() == "SIGINT"


def test_a_node_deaf_to_sigint_is_killed_after_the_timeout(tmp_path):
    ready = tmp_path / "ready"
    graph = NodeGraph([("deaf", [sys.executable, "-c", IGNORES_SIGINT, str(ready)])])
    graph.start()
    try:
        assert _wait(ready.exists)
        assert graph.failure() is None
    finally:
        statuses = graph.stop(timeout_s=0.5)
    assert statuses == {"deaf": -signal.SIGKILL}
    assert start_nodes.describe_status(statuses["deaf"]) == "was killed by SIGKILL"
    assert start_nodes.shell_status(statuses["deaf"]) == 128 + signal.SIGKILL


def test_a_node_stopped_by_a_signal_is_reported_until_it_continues(tmp_path):
    """SIGSTOP makes a node's process state T in /proc; NodeGraph.stopped() names it (and
    no other) until SIGCONT; a process that has exited, or no such pid, is not stopped."""
    ready = {name: tmp_path / name for name in ("paused", "running")}
    graph = NodeGraph(
        [(name, [sys.executable, "-c", IGNORES_SIGINT, str(path)]) for name, path in ready.items()]
    )
    graph.start()
    try:
        assert _wait(lambda: all(path.exists() for path in ready.values()))
        assert graph.stopped() == set()
        graph.processes["paused"].send_signal(signal.SIGSTOP)
        assert _wait(lambda: graph.stopped() == {"paused"})
        graph.processes["paused"].send_signal(signal.SIGCONT)
        assert _wait(lambda: graph.stopped() == set())
    finally:
        statuses = graph.stop(timeout_s=0.5)
    assert statuses == {"paused": -signal.SIGKILL, "running": -signal.SIGKILL}
    assert not start_nodes.process_stopped(graph.processes["paused"].pid)
    assert graph.stopped() == set()


def test_start_nodes_names_the_node_that_died_and_exits_with_its_status(tmp_path):
    """The real nodes with a gain the controller refuses: it exits with status 2, the others
    are stopped, and `python -m ...start_nodes` says which node and ends with that status."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "duration_s: 0.05\ncontroller: {gait: pace, trajectory: quintic}\n"
        "mission: {mode: yaw_schedule, yaw_schedule_deg: [[0.0, 0.0]]}\n"
    )
    params = node_parameters(load(scenario), None)
    params["pliobot_controller"]["controller.kp_m_per_deg"] = -1.0
    params_file = write_params_file(params, tmp_path / "params.yaml")
    done = subprocess.run(
        [sys.executable, "-m", "pliobot_control.lab.start_nodes", str(params_file)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    assert "parameter 'controller.kp_m_per_deg' = -1.0 is outside [0, 1]" in done.stderr
    assert "start_nodes: pliobot_controller exited with status 2; stopped the others" in done.stderr


def test_start_nodes_refuses_a_domain_another_graph_holds(tmp_path):
    """The per-domain lock (start_nodes.DomainLock): held here as another graph would, it makes
    start_nodes refuse at once with status 8, naming the domain and the holder, starting
    nothing."""
    domain = int(os.environ["ROS_DOMAIN_ID"])  # the session's own (test/conftest.py)
    params_file = write_params_file({"pliobot_sim": {}}, tmp_path / "params.yaml")
    with DomainLock(domain, "a test standing in for another graph"):
        done = subprocess.run(
            [sys.executable, "-m", "pliobot_control.lab.start_nodes", str(params_file)],
            capture_output=True,
            text=True,
            timeout=120,
            env=os.environ,
        )
    assert done.returncode == 8, done.stderr
    assert (
        f"start_nodes: ROS_DOMAIN_ID {domain} is in use by another graph: a test standing "
        f"in for another graph (pid {os.getpid()}, user {pwd.getpwuid(os.geteuid()).pw_name}); "
        "not starting (set ROS_DOMAIN_ID to a free domain)\n"
    ) in done.stderr
    assert DomainLock(domain, "after").acquire().release() is None  # released with its holder
