"""Faults that need the nodes as processes: a second graph on the domain, a node killed or
stopped, signals to pliobot-run, a recorder under CPU load. Each run is short (0.3-1 s of sim
time); each test asserts the named failure and exit status, or a result bit for bit the core
loop's (the graph equals it, test_core_loop). Runs use ROS_DOMAIN_ID 93 and 94 where a second
graph is involved, so that the suite's own domain stays free.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.context import Context

from pliobot_control.lab.graph import load, run_in_process
from pliobot_control.lab.start_nodes import DomainInUse, DomainLock

BIN = Path(sys.executable).parent
RUN = BIN / "pliobot-run"


def _scenario_file(tmp_path, name="p", duration_s=0.3, mission=None):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({
        "duration_s": duration_s, "controller": {"gait": "trot", "trajectory": "quintic"},
        "mission": mission or {"mode": "yaw_schedule",
                               "yaw_schedule_deg": [[0.0, 0.0], [0.1, 15.0]]}}))
    return path


def _env(domain):
    return {**os.environ, "ROS_DOMAIN_ID": str(domain)}


def _wait(predicate, timeout_s=60.0, period_s=0.02):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(period_s)
    return predicate()


def test_a_second_run_on_the_same_domain_refuses_to_start_naming_it(tmp_path):
    """The first run holds the domain for its whole life; the second, started meanwhile,
    refuses at once (exit status 8), naming the domain and the graph's nodes; the first
    completes exactly (exit status 0: the second sent nothing it could see)."""
    scenario = _scenario_file(tmp_path)
    lock_file = DomainLock(93, "").path
    first = subprocess.Popen([str(RUN), str(scenario), "--processes"], env=_env(93),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait(lambda: lock_file.exists() and lock_file.read_text().strip())
        second = subprocess.run([str(RUN), str(scenario)], env=_env(93), capture_output=True,
                                text=True, timeout=120)
        out, err = first.communicate(timeout=180)
    finally:
        if first.poll() is None:
            first.kill()
    assert second.returncode == 8, second.stdout + second.stderr
    message = second.stderr.strip().splitlines()[-1]
    assert message.startswith("pliobot-run: ROS_DOMAIN_ID 93 is in use by another graph: "
                              "pliobot-run --processes p (pid "), message
    assert "/pliobot_sim" in message and "Traceback" not in second.stderr
    assert first.returncode == 0, out + err
    assert "scenario p: completed\n" in out


def test_a_graph_found_by_discovery_is_refused_too(tmp_path):
    """A node started by hand holds no lock; once discovery has shown it, a run on its domain
    refuses to start, naming the domain and the node."""
    sim = subprocess.Popen([str(BIN / "pliobot-sim")], env=_env(94), stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    context = Context()
    rclpy.init(context=context, domain_id=94)
    try:
        probe = rclpy.create_node("discovery_probe", context=context)
        # (kept: a context whose last node is destroyed loses its participant and what it found)
        assert _wait(lambda: ("pliobot_sim", "/") in probe.get_node_names_and_namespaces())
        with pytest.raises(DomainInUse, match="ROS_DOMAIN_ID 94 is in use by another graph: "
                                              "found node /pliobot_sim; not starting"):
            run_in_process(load(_scenario_file(tmp_path)), progress=None, context=context)
    finally:
        sim.terminate()
        sim.wait(timeout=30)
        rclpy.try_shutdown(context=context)
