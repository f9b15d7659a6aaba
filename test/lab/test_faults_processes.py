"""Faults that need the nodes as processes: a second graph on the domain, a node killed or
stopped, signals to pliobot-run, a recorder under CPU load. Each run is short (0.3-3 s of sim
time); each test asserts the named failure and exit status, or a result bit for bit the core
loop's (the graph equals it, test_core_loop). Every run uses the test session's own
ROS_DOMAIN_ID (test/conftest.py): the tests run one at a time, so a "second graph" here is
always one this test started.
"""

from __future__ import annotations

import os
import pwd
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from process_tree import descendants
from rclpy.context import Context

from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load, node_parameters
from pliobot_control.lab.start_nodes import DomainInUse, DomainLock, process_stopped

BIN = Path(sys.executable).parent
RUN = BIN / "pliobot-run"


def _scenario_file(tmp_path, name="p", duration_s=0.3, mission=None):
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "duration_s": duration_s,
                "controller": {"gait": "trot", "trajectory": "quintic"},
                "mission": mission
                or {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [0.1, 15.0]]},
            }
        )
    )
    return path


DOMAIN = int(os.environ["ROS_DOMAIN_ID"])
"""The test session's own domain (test/conftest.py)."""


def _env(domain=DOMAIN):
    return {**os.environ, "ROS_DOMAIN_ID": str(domain)}


def _wait(predicate, timeout_s=60.0, period_s=0.02):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        time.sleep(period_s)
    return predicate()


def test_a_second_run_on_the_same_domain_refuses_to_start_naming_it(tmp_path):
    """The first run holds the domain for its whole life; the second, started meanwhile,
    refuses at once (exit status 8), naming the domain, the first run, its pid and user; the first
    completes exactly (exit status 0: the second sent nothing it could see)."""
    scenario = _scenario_file(tmp_path)
    first = subprocess.Popen(
        [str(RUN), str(scenario), "--processes"],
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert _wait(lambda: DomainLock.holder(DOMAIN) is not None)
        second = subprocess.run(
            [str(RUN), str(scenario)], env=_env(), capture_output=True, text=True, timeout=120
        )
        out, err = first.communicate(timeout=180)
    finally:
        if first.poll() is None:
            first.kill()
    assert second.returncode == 8, second.stdout + second.stderr
    message = second.stderr.strip().splitlines()[-1]
    assert message == (
        f"pliobot-run: ROS_DOMAIN_ID {DOMAIN} is in use by another graph: "
        f"pliobot-run --processes p (pid {first.pid}, user {pwd.getpwuid(os.geteuid()).pw_name}); "
        "not starting (set ROS_DOMAIN_ID to a free domain)"
    ), message
    assert "Traceback" not in second.stderr
    assert first.returncode == 0, out + err
    assert "scenario p: completed\n" in out


def test_a_graph_found_by_discovery_is_refused_too(tmp_path):
    """A node started by hand holds no lock; once discovery has shown it, a run on its domain
    refuses to start, naming the domain and the node."""
    sim = subprocess.Popen(
        [str(BIN / "pliobot-sim")], env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    try:
        probe = rclpy.create_node("discovery_probe", context=context)
        # (kept: a context whose last node is destroyed loses its participant and what it found)
        assert _wait(lambda: ("pliobot_sim", "/") in probe.get_node_names_and_namespaces())
        with pytest.raises(
            DomainInUse,
            match=f"ROS_DOMAIN_ID {DOMAIN} is in use by another graph: "
            "found node /pliobot_sim; not starting",
        ):
            run_in_process(load(_scenario_file(tmp_path)), progress=None, context=context)
    finally:
        sim.terminate()
        sim.wait(timeout=30)
        rclpy.try_shutdown(context=context)


# ---------------------------------------------------------------- nodes killed or stopped

import signal  # noqa: E402
import threading  # noqa: E402

from pliobot_control.lab.core_loop import run_core  # noqa: E402
from pliobot_control.lab.graph import processes  # noqa: E402
from pliobot_control.lab.graph.node_params import scenario_sim_config  # noqa: E402
from pliobot_control.lab.graph.processes import run_processes  # noqa: E402
from pliobot_msgs_py.mcap_io import read_ros2_messages  # noqa: E402
from pliobot_msgs_py.ros import contract  # noqa: E402


@pytest.fixture
def started_graphs(monkeypatch):
    """The NodeGraphs run_processes starts, to reach their processes from a test."""
    graphs = []

    class Recorded(processes.NodeGraph):
        def start(self):
            graphs.append(self)
            return super().start()

    monkeypatch.setattr(processes, "NodeGraph", Recorded)
    return graphs


def _when_ticking(graphs, at_tick, seen_ticks, fault, then=None):
    """In a thread, once the watcher has seen tick `at_tick`: freeze the sim (SIGSTOP), wait
    until the watcher has every tick it published, call `fault(graph)` (signal the node under
    test), let the sim go on (SIGCONT), then call `then(graph)`.

    The frozen sim makes the moment of the fault known: the watcher's view lags the run on a
    loaded machine (by 0.3 s of wall time, a whole 0.5 s run, at least once), so a fault sent
    on the watcher's word alone may come after the run. Returns (thread, at): `at["tick"]` is
    the sim's tick at the fault, None when the sim had ended before it could be frozen (no
    fault sent), for the test to check that the run had room left for what it tests."""
    at = {"tick": None}

    def body():
        if not _wait(lambda: graphs and seen_ticks() >= at_tick, timeout_s=120.0, period_s=0.005):
            return
        graph = graphs[0]
        sim = graph.processes["pliobot_sim"]
        sim.send_signal(signal.SIGSTOP)
        try:
            if (
                not _wait(
                    lambda: process_stopped(sim.pid) or sim.poll() is not None,
                    timeout_s=10.0,
                    period_s=0.001,
                )
                or sim.poll() is not None
            ):
                return  # the run ended first
            at["tick"] = _steady(seen_ticks)
            fault(graph)
        finally:
            sim.send_signal(signal.SIGCONT)
        if then is not None:
            then(graph)

    thread = threading.Thread(target=body, daemon=True)
    thread.start()
    return thread, at


def _signal(name, sig):
    """A fault for `_when_ticking`: `sig` to the node `name`."""
    return lambda graph: graph.processes[name].send_signal(sig)


def _steady(value, quiet_s=0.3, timeout_s=30.0):
    """`value()` once it has not changed for `quiet_s` (the watcher caught up with a frozen
    sim)."""
    latest, since = value(), time.monotonic()
    deadline = since + timeout_s
    while time.monotonic() - since < quiet_s and time.monotonic() < deadline:
        time.sleep(0.01)
        if value() != latest:
            latest, since = value(), time.monotonic()
    return latest


def _progress_probe(scenario):
    """A progress callback for run_processes called at every turn of its watch loop (it is
    `continuous`, as a terminal's bar is), and a function giving the latest tick the watcher has
    seen."""
    period_s = scenario_sim_config(scenario).control_period_s
    state = {"tick": 0}

    def progress(line):
        state["tick"] = round(line.t_s / period_s)

    progress.continuous = True
    return progress, lambda: state["tick"]


def _ticks(scenario):
    return round(scenario.duration_s / scenario_sim_config(scenario).control_period_s)


def _core_poses(scenario):
    core = run_core(scenario)
    return [
        tuple(p) + tuple(q)
        for p, q in zip(core.position_m.tolist(), core.orientation_xyzw.tolist())
    ]


def _recorded_poses(record):
    return [
        (
            m.pose.pose.position.x,
            m.pose.pose.position.y,
            m.pose.pose.position.z,
            m.pose.pose.orientation.x,
            m.pose.pose.orientation.y,
            m.pose.pose.orientation.z,
            m.pose.pose.orientation.w,
        )
        for _, _, m in read_ros2_messages(record, [contract.ODOM.name])
    ]


def test_a_node_killed_by_sigkill_is_named_with_its_signal(tmp_path, started_graphs):
    scenario = load(_scenario_file(tmp_path, "killed", duration_s=2.0))
    progress, ticks = _progress_probe(scenario)
    thread, at = _when_ticking(
        started_graphs, 100, ticks, _signal("pliobot_controller", signal.SIGKILL)
    )
    summary = run_processes(scenario, progress=progress, max_wall_s=120.0)
    thread.join(timeout=10)
    assert at["tick"] is not None, "the run ended before the fault"
    assert not summary.completed and summary.status == 1
    assert summary.reason == "pliobot_controller was killed by SIGKILL", summary.reason
    assert summary.text().splitlines()[0] == (
        "scenario killed: FAILED (pliobot_controller was killed by SIGKILL)"
    )
    assert all(p.poll() is not None for p in started_graphs[0].processes.values())


def test_a_mission_stopped_for_seconds_is_waited_for_and_the_run_stays_exact(
    tmp_path, started_graphs
):
    """SIGSTOP to the mission for 2.3 s, past the nodes' 2 s timeouts: the lockstep waits (no
    wall time stands in for its setpoints), the waits are reported, and the recording is bit
    for bit the core loop's; exit status 7 (timeouts)."""
    scenario = load(_scenario_file(tmp_path, "stopped", duration_s=2.0))
    progress, ticks = _progress_probe(scenario)

    def resume(graph):
        time.sleep(2.3)
        graph.processes["pliobot_mission"].send_signal(signal.SIGCONT)

    thread, at = _when_ticking(
        started_graphs, 100, ticks, _signal("pliobot_mission", signal.SIGSTOP), then=resume
    )
    record = tmp_path / "stopped.mcap"
    summary = run_processes(scenario, str(record), progress=progress, max_wall_s=120.0)
    thread.join(timeout=30)
    assert at["tick"] is not None, "the run ended before the fault"
    assert summary.completed, summary.reason
    assert _recorded_poses(record) == _core_poses(scenario)
    assert summary.count("timeouts") >= 1 and summary.status == 7, summary.text()
    assert "timeouts: " in summary.text() and "exit status 7 (timeouts)" in summary.text()


def test_a_mission_stopped_for_good_is_named_by_the_watchdog(tmp_path, started_graphs):
    """SIGSTOP to the mission for good: the watchdog ends the run after stall_s and names the
    mission, whose process it finds stopped (the watcher may hold the setpoint the controller
    never got, see who_stalled_seen); exit status 3, every node stopped."""
    scenario = load(_scenario_file(tmp_path, "frozen", duration_s=2.0))
    progress, ticks = _progress_probe(scenario)
    thread, at = _when_ticking(
        started_graphs, 100, ticks, _signal("pliobot_mission", signal.SIGSTOP)
    )
    summary = run_processes(scenario, progress=progress, max_wall_s=120.0, stall_s=1.5)
    thread.join(timeout=10)
    assert at["tick"] is not None, "the run ended before the fault"
    assert not summary.completed and summary.status == 3, summary.text()
    assert re.fullmatch(
        r"pliobot_mission \(no yaw setpoint for tick \d+: its process is "
        r"stopped\) for \d+\.\d s",
        summary.stalled,
    ), summary.stalled
    assert all(p.poll() is not None for p in started_graphs[0].processes.values())


def test_a_recorder_stopped_for_good_is_named_by_the_watchdog(tmp_path, started_graphs):
    """SIGSTOP to the recorder for good: the sim steps at most the window past what it holds,
    then waits; the watchdog ends the run after stall_s and names the recorder, whose process
    it finds stopped (the topics alone would name the sim: its tick answered, not stepped);
    exit status 3, every node stopped."""
    scenario = load(_scenario_file(tmp_path, "frozen_recorder", duration_s=2.0))
    progress, ticks = _progress_probe(scenario)
    thread, at = _when_ticking(
        started_graphs, 100, ticks, _signal("pliobot_recorder", signal.SIGSTOP)
    )
    summary = run_processes(
        scenario,
        str(tmp_path / "frozen_recorder.mcap"),
        progress=progress,
        max_wall_s=120.0,
        stall_s=1.5,
    )
    thread.join(timeout=10)
    assert at["tick"] is not None, "the run ended before the fault"
    assert not summary.completed and summary.status == 3, summary.text()
    assert re.fullmatch(
        r"pliobot_recorder \(tick \d+ held for the recorder: its process is "
        r"stopped\) for \d+\.\d s",
        summary.stalled,
    ), summary.stalled
    assert all(p.poll() is not None for p in started_graphs[0].processes.values())


# ---------------------------------------------------------------- signals to pliobot-run

from pliobot_msgs_py.mcap_io import message_counts  # noqa: E402


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("processes", [False, True], ids=["in_process", "processes"])
@pytest.mark.parametrize(
    "sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=["SIGINT", "SIGTERM", "SIGHUP"]
)
def test_a_signal_stops_every_node_finishes_the_recording_and_exits_128_plus_n(
    tmp_path, sig, processes
):
    scenario = _scenario_file(tmp_path, "signalled", duration_s=3.0)
    record = tmp_path / "signalled.mcap"
    argv = [str(RUN), str(scenario), "--record", str(record)] + (
        ["--processes"] if processes else []
    )
    run = subprocess.Popen(
        argv,
        env={**_env(92 if not processes else 92), "PYTHONUNBUFFERED": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []
    reader = threading.Thread(
        target=lambda: lines.extend(iter(run.stdout.readline, "")), daemon=True
    )
    reader.start()
    try:
        assert _wait(lambda: any("signalled: sim time" in line for line in lines), timeout_s=120.0)
        children = descendants(run.pid)
        assert len(children) >= (4 if processes else 0)
        run.send_signal(sig)
        err = run.stderr.read()
        run.wait(timeout=120)
        reader.join(timeout=10)
    finally:
        if run.poll() is None:
            run.kill()
    out = "".join(lines)
    assert run.returncode == 128 + sig, out + err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert f"scenario signalled: STOPPED by {signal.Signals(sig).name}" in out
    assert f"exit status {128 + sig} ({signal.Signals(sig).name})" in out
    counts = message_counts(record)  # a finished MCAP file
    assert counts[contract.ODOM.name] > 0
    assert not [pid for pid in children if _alive(pid)], "orphaned nodes"


# ---------------------------------------------------------------- nothing recorded is lost


def _complete_and_exact(summary, record, scenario):
    assert summary.completed, summary.reason
    assert summary.missing == {} and summary.status == 0, summary.text()
    assert _recorded_poses(record) == _core_poses(scenario)


def test_a_recorder_stopped_half_a_second_loses_nothing(tmp_path, started_graphs):
    """SIGSTOP to the recorder for 0.5 s: without the handshake the run would go on some
    hundred ticks, past the writers' keep-last 100, and those messages would be lost. Instead
    the sim stays within the window of what the recorder holds while it is stopped: every
    message is recorded, the run bit for bit the core loop's, exit status 0.

    What holds the sim varies: mostly the handshake (the sim counts its waits); in 2 of 14
    runs beside two busy loops the graph did not step at all while the recorder was stopped,
    no wait counted, and went on with it, with the same result: the recorder had been stopped
    holding the lock of its shared-memory port, on which the sim's and the controller's
    publishes then wait (py-spy, docs/decisions.md#recorder-handshake). So this test asserts
    the window, not the count; the handshake's rule is checked tick by tick in
    test/sim/test_sim_node_recorder_window.py, and its waits for a starved recorder by the
    CPU-hog test below."""
    scenario = load(_scenario_file(tmp_path, "paused_recorder", duration_s=2.0))
    progress, ticks = _progress_probe(scenario)
    seen_while_stopped = []

    def resume(graph):
        recorder = graph.processes["pliobot_recorder"]
        _wait(lambda: process_stopped(recorder.pid), timeout_s=10.0, period_s=0.001)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            seen_while_stopped.append(ticks())
            time.sleep(0.01)
        recorder.send_signal(signal.SIGCONT)

    thread, at = _when_ticking(
        started_graphs, 100, ticks, _signal("pliobot_recorder", signal.SIGSTOP), then=resume
    )
    record = tmp_path / "paused_recorder.mcap"
    summary = run_processes(scenario, str(record), progress=progress, max_wall_s=120.0)
    thread.join(timeout=30)
    window = node_parameters(scenario, str(record))["pliobot_sim"]["node.recorder_window_ticks"]
    # the recorder stopped at or before the sim's tick, the run longer than the window, so
    # the sim had to be held
    assert at["tick"] is not None and at["tick"] + window < _ticks(scenario), (at, window)
    assert seen_while_stopped and max(seen_while_stopped) <= at["tick"] + window, (
        at,
        max(seen_while_stopped),
    )
    print(
        f"the recorder stopped at tick {at['tick']}, the sim at most at tick "
        f"{max(seen_while_stopped)} while it was, the sim waited for it on "
        f"{summary.recorder_waits} ticks"
    )
    _complete_and_exact(summary, record, scenario)


def _hog(seconds):
    """A busy loop on one core, ending by itself."""
    return subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end: pass",
        ]
    )


def test_a_processes_recording_beside_a_cpu_hog_holds_every_message(tmp_path, started_graphs):
    """Once the run ticks, one busy loop per core, and the recorder at the lowest priority
    (nice 19), so that it falls behind the run (the recorder once lost 6-7 messages per state
    topic of a long run under load): the sim waits for it, every message is recorded, bit for
    bit the core loop's. The hogs start and stop with the run's ticking part (start-up under
    them would only make the test slower)."""
    scenario = load(_scenario_file(tmp_path, "hogged", duration_s=1.0))
    record = tmp_path / "hogged.mcap"
    progress, ticks = _progress_probe(scenario)
    hogs = []

    def starve(graph):
        os.setpriority(os.PRIO_PROCESS, graph.processes["pliobot_recorder"].pid, 19)
        hogs.extend(_hog(60) for _ in range(os.cpu_count() or 2))

    thread, at = _when_ticking(started_graphs, 50, ticks, starve)
    try:
        summary = run_processes(scenario, str(record), progress=progress, max_wall_s=300.0)
    finally:
        thread.join(timeout=10)
        for hog in hogs:
            hog.kill()
            hog.wait()
    assert hogs and at["tick"] is not None, "the run ended before the hogs started"
    # Exact and complete; the sim may have waited past its 2 s timeout for the starved recorder,
    # which the summary reports (status 7), but nothing else.
    assert summary.completed and summary.missing == {}, summary.text()
    assert set(summary.classes()) <= {7}, summary.text()
    assert _recorded_poses(record) == _core_poses(scenario)
    assert summary.recorder_waits > 0  # it did fall behind, and the sim waited
    print(
        f"beside {len(hogs)} busy loops, the recorder at nice 19: real-time factor "
        f"{summary.real_time_factor:.2f}, the sim waited for the recorder on "
        f"{summary.recorder_waits} ticks"
    )


def test_a_recording_that_cannot_be_written_is_removed_and_reported(tmp_path):
    """A file-size limit of 64 kB (what a full disk does to a write): the recorder removes its
    partial file (its own temporary) and says so, the previous recording is byte for byte; the
    run goes on and exits with status 5."""
    import resource

    def limited():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (64_000, 64_000))

    scenario = _scenario_file(tmp_path, "full", duration_s=1.0)
    record = tmp_path / "full.mcap"
    old = b"the previous recording\n"
    record.write_bytes(old)
    done = subprocess.run(
        [str(RUN), str(scenario), "--record", str(record)],
        env=_env(92),
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=limited,
    )
    assert done.returncode == 5, done.stdout + done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    assert record.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.mcap", "full.yaml"]
    assert re.search(
        rf"recording {re.escape(str(record))} \(not written: File too large writing "
        rf"{re.escape(str(record))}; removed the partial file full\.mcap\.recording-\d+\.partial; "
        rf"{re.escape(str(record))} is as it was\)",
        done.stdout,
    ), done.stdout
    assert "scenario full: completed, but recording incomplete" in done.stdout
