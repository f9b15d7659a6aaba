"""The graph as processes: each node its own process (`pliobot-run --processes`), watched.

    summary = run_processes(load("square"), record="run.mcap", progress=None)

The nodes start through this interpreter (start_nodes.NodeGraph) from one generated parameter
file; this process only watches the sim's state, the controller's rates, the mission's
setpoints and each node's input summary on /diagnostics, and names a node that exits early with
its status or signal.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import time
from collections.abc import Callable, Sequence

import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.serialization import deserialize_message

from pliobot_control.lab.graph.domain import check_domain
from pliobot_control.lab.graph.node_params import (
    node_parameters,
    scenario_sim_config,
    write_params_file,
)
from pliobot_control.lab.graph.outcome import RunSummary, expected_counts, missing_messages
from pliobot_control.lab.graph.watchdog import report_progress, stall_limit_s, who_stalled_seen
from pliobot_control.lab.leftovers import make_run_dir, reclaim_and_report
from pliobot_control.lab.live import LiveRelay
from pliobot_control.lab.start_nodes import (
    DOMAIN_IN_USE_STATUS,
    STOPPED_FROM_OUTSIDE,
    DomainLock,
    NodeGraph,
    domain_id,
)
from pliobot_control.scenario import Scenario
from pliobot_msgs_py.cdr import cdr_leading_stamp_ns
from pliobot_msgs_py.mcap_io import message_counts
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import NS_PER_S, quaternion_to_yaw
from pliobot_msgs_py.ros.diagnostics import ERROR, FAULT_KINDS, SUMMARY
from pliobot_msgs_py.ros.membership import host_of, owned_by
from pliobot_msgs_py.ros.senders import identified_subscription, take_in_arrival_order

WATCH_PERIOD_S = 0.01
"""The --processes runner's watch loop: it takes what its watcher heard at this period (s)."""
PROCESS_START_ALLOWANCE_S = 60.0
"""Wall time the watchdog grants, on top of the first tick's, for the node processes to start
(Python imports, the compiled kernels' cache, DDS discovery; a few seconds on an idle machine,
several times that on a loaded one) before a run whose first state never came is ended."""
FINAL_WAIT_S = 10.0
"""Wall time pliobot-run --processes waits, once the sim has reached its duration, for the sim
to exit and for the controller's answer to the final state, before it stops the nodes."""


def _spin_and_take(executor, watched, timeout_s: float) -> None:
    """One turn of the watch loop: the watcher's executor (timers, discovery), then every
    message its subscriptions hold, in publication order."""
    executor.spin_once(timeout_sec=timeout_s)
    take_in_arrival_order(watched)


def _parse_summary(status) -> tuple[dict, dict]:
    """({kind: count}, {"/source on /topic": n}) of a node's SUMMARY diagnostic status."""
    values = {kv.key: kv.value for kv in status.values}
    counts = {kind: int(values.get(kind, 0)) for kind in FAULT_KINDS}
    foreign = {}
    for part in filter(None, values.get("foreign_publishers", "").split("; ")):
        source, _, n = part.rpartition(": ")
        foreign[source] = int(n) if n.isdigit() else 0
    return counts, foreign


def run_processes(
    scenario: Scenario,
    record: str | None = None,
    gui: bool = False,
    progress: Callable[[str], None] | None = print,
    max_wall_s: float = 3600.0,
    stall_s: float = 30.0,
    stop: Sequence[int] = (),
    live_port: int | None = None,
    ros_args: Sequence[str] = (),
    tf: bool = False,
) -> RunSummary:
    """Each node its own process (start_nodes.NodeGraph); this process watches and summarises.

    The watcher reads the graph's own publishers only (pliobot_msgs_py.ros.senders): the sim's
    state, the controller's rates and the mission's setpoints (to name a stalled node), and
    each node's input summary on /diagnostics. `live_port`: the live view's relay runs in this
    process, on the watcher's executor. `ros_args` go to every node's command line. `tf`: the
    state publisher in a process of its own (pliobot_sim.state_publisher_node). Raises
    DomainInUse when another graph holds this ROS_DOMAIN_ID."""

    domain = domain_id()
    lock = DomainLock(domain, f"pliobot-run --processes {scenario.name}").acquire()
    reclaim_and_report("pliobot-run", domain)
    workdir = make_run_dir()
    context = Context()
    rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    watcher = None
    executor = None
    graph = None
    relay = None
    try:
        watcher = rclpy.create_node(contract.RUN_WATCHER, context=context)
        check_domain(watcher)
        # What the watcher reads is the runner's children's (pliobot_msgs_py.ros.membership), so
        # a node elsewhere that has a graph node's name moves neither its progress nor its end.
        watcher.graph_member = owned_by(os.getpid(), host_of(next(iter(watcher.publishers))))
        params_file = write_params_file(
            node_parameters(scenario, record, gui, watchers=1, tf=tf), workdir / "params.yaml"
        )
        seen = {
            "t_ns": 0,
            "odom": None,
            "done": False,
            "failed": None,
            "ticks": 0,
            "rates_ns": -1,
            "setpoint_ns": -1,
        }
        summaries: dict[str, tuple[dict, dict]] = {}
        foreign_here: dict[str, int] = {}
        duration_ns = round(scenario.duration_s * 1e9)
        ts_ns = round(scenario_sim_config(scenario).control_period_s * NS_PER_S)

        def on_odom(data: bytes):
            # Raw (serialised) messages: this process shares the two cores with the nodes, so
            # it reads the stamp from the CDR bytes and decodes only the last odometry, at the end.
            if seen["odom"] is None:  # wall time counts from the first tick, not process start-up
                seen["first_wall"] = time.monotonic()
            seen["odom"] = data
            seen["t_ns"] = cdr_leading_stamp_ns(data)
            seen["ticks"] += 1
            if seen["t_ns"] >= duration_ns:  # the sim's final state: done even if its
                seen["done"] = True  # "duration reached" diagnostic was missed

        def on_diag(data: bytes):
            msg = deserialize_message(data, contract.DIAGNOSTICS.msg_type)
            for status in msg.status:
                level = status.level[0] if isinstance(status.level, bytes) else status.level
                if status.message == SUMMARY:
                    summaries[status.name] = _parse_summary(status)
                elif status.name == "pliobot_sim" and status.message == "duration reached":
                    seen["done"] = True
                    values = {kv.key: kv.value for kv in status.values}
                    seen["recorder_waits"] = int(values.get("recorder_waits", 0))
                elif status.name == "pliobot_recorder" and level == ERROR:
                    seen["record_error"] = status.message.removeprefix("recording failed: ")
                elif status.name == "pliobot_sim" and level == ERROR:
                    seen["failed"] = status.message

        def stamp_of(key):
            def on_data(data: bytes):
                seen[key] = max(seen[key], cdr_leading_stamp_ns(data))

            return on_data

        def on_foreign(topic):
            def count(source):
                key = f"{source} on {topic.name}"
                foreign_here[key] = foreign_here.get(key, 0) + 1

            return count

        watched = []
        for topic, handler in (
            (contract.ODOM, on_odom),
            (contract.DIAGNOSTICS, on_diag),
            (contract.ACTUATOR_RATES, stamp_of("rates_ns")),
            (contract.YAW_SETPOINT, stamp_of("setpoint_ns")),
            (contract.ACTUATOR_STATES, lambda _: None),
        ):
            # actuator_states: counted by the sim before it starts (node_parameters(watchers=1)),
            # so no tick is missed.
            # taken by the loop below, all waiting at once (a wake-up per message would let the
            # loop fall behind the run: pliobot_msgs_py.ros.senders, wake=False)
            watched.append(
                identified_subscription(
                    watcher,
                    topic,
                    handler,
                    on_foreign(topic),
                    senders=contract.senders_of(topic),
                    wake=False,
                )
            )
        executor = EventsExecutor(context=context)
        executor.add_node(watcher)
        if live_port is not None:
            relay = LiveRelay(context, port=live_port, config=scenario_sim_config(scenario))
            print(
                f"pliobot-run: live view on ws://127.0.0.1:{relay.port} (Foxglove: Open "
                "connection, Foxglove WebSocket)",
                flush=True,
            )
            executor.add_node(relay.node)
        graph = NodeGraph.from_params(
            params_file, record=bool(record), env=dict(os.environ), ros_args=ros_args, tf=tf
        )
        start = time.monotonic()
        sim_exited = False  # with status 0: at its duration, or stopped by a signal
        next_report = 0.1
        last_ns, last_progress = -1, time.monotonic()
        stalled = None
        yaw = scenario.mission.mode in ("yaw_schedule", "yaw_rate")
        graph.start()
        while (
            not (seen["done"] or seen["failed"])
            and time.monotonic() - start < max_wall_s
            and not stop
        ):
            _spin_and_take(executor, watched, WATCH_PERIOD_S)
            ended = graph.failure()
            if ended:
                seen["failed"] = seen["failed"] or ended
                break
            if graph.sim_ended_the_run():
                sim_exited = True
                break
            now = time.monotonic()
            if seen["odom"] is None:  # armed from the start: tick 0 may never come
                if now - start > stall_limit_s(stall_s, 0) + PROCESS_START_ALLOWANCE_S:
                    stalled = (
                        f"pliobot_sim (tick 0 never came: no state within "
                        f"{now - start:.1f} s of the start)"
                    )
                    break
            elif seen["t_ns"] != last_ns:
                last_ns, last_progress = seen["t_ns"], now
            elif now - last_progress > stall_limit_s(stall_s, seen["t_ns"]):
                who = who_stalled_seen(
                    seen["t_ns"] // ts_ns,
                    seen["rates_ns"] // ts_ns,
                    seen["setpoint_ns"] // ts_ns,
                    yaw=yaw,
                    recording=bool(record),
                    stopped=graph.stopped(),
                )
                stalled = f"{who} for {now - last_progress:.1f} s"
                break
            next_report = report_progress(progress, scenario, seen["t_ns"] * 1e-9, next_report)
        wall = time.monotonic() - seen.get("first_wall", start)
        if seen["done"] and not stop:
            # The sim flushes its last tick, then exits by itself; the controller's answer to
            # that final state is waited for too (a SIGINT sent before a loaded controller has
            # published it would lose the recording's last command).
            until = time.monotonic() + FINAL_WAIT_S
            while (
                (graph.processes["pliobot_sim"].poll() is None or seen["rates_ns"] < seen["t_ns"])
                and time.monotonic() < until
                and not stop
            ):
                _spin_and_take(executor, watched, WATCH_PERIOD_S)
    finally:
        if graph is not None:
            graph.stop(
                timeout_s=30.0,
                while_waiting=(lambda: _spin_and_take(executor, watched, 0.02))
                if executor is not None
                else None,
            )
        if executor is not None:
            for _ in range(10):  # the last input summaries
                _spin_and_take(executor, watched, 0.02)
            executor.shutdown()
        if relay is not None:
            relay.node.destroy_node()
            relay.server.stop()
        if watcher is not None:
            watcher.destroy_node()
        rclpy.try_shutdown(context=context)
        shutil.rmtree(workdir, ignore_errors=True)
        lock.release()
    odom = deserialize_message(seen["odom"], contract.ODOM.msg_type) if seen["odom"] else None
    position = (
        (odom.pose.pose.position.x, odom.pose.pose.position.y, odom.pose.pose.position.z)
        if odom
        else (math.nan,) * 3
    )
    yaw_rad = quaternion_to_yaw(odom.pose.pose.orientation) if odom else math.nan
    completed = bool(seen["done"]) and not seen["failed"] and not stalled
    if stalled:
        reason = f"stalled: {stalled}"
    elif stop and not completed:
        reason = f"stopped by {signal.Signals(stop[0]).name}"
    else:
        reason = "ok" if completed else (seen["failed"] or "wall-time limit")
    if not completed and not stalled and not stop and not seen["failed"] and sim_exited:
        # status 0 before its duration: a stop signal sent to the sim alone, not by this runner
        reason = (
            f"pliobot_sim {STOPPED_FROM_OUTSIDE} at t = {seen['t_ns'] * 1e-9:.3f} s, before the "
            f"scenario's {scenario.duration_s:g} s"
        )
    faults = {name: counts for name, (counts, _) in summaries.items()}
    foreign = dict(foreign_here)
    for _, sources in summaries.values():
        for key, n in sources.items():
            foreign[key] = foreign.get(key, 0) + n
    ticks = round(seen["t_ns"] / 1e6)
    recorded = _file_counts(record, message_counts)
    return RunSummary(
        scenario=scenario.name,
        completed=completed,
        reason=reason,
        ticks=ticks,
        sim_time_s=seen["t_ns"] * 1e-9,
        wall_time_s=wall,
        final_position_m=position,
        final_yaw_rad=yaw_rad,
        record=str(record) if record else None,
        published={},
        recorded=recorded,
        faults=faults,
        foreign=foreign,
        missing=missing_messages(expected_counts(scenario, ticks), recorded)
        if record and completed
        else {},
        stalled=stalled,
        signal=stop[0] if stop else None,
        domain_in_use="is in use by another graph" in reason
        or f"exited with status {DOMAIN_IN_USE_STATUS}" in reason,
        record_error=seen.get("record_error"),
        recorder_waits=seen.get("recorder_waits"),
    )


def _file_counts(record, message_counts) -> dict | None:
    """What the recording holds, when the recorder ran in its own process: its file's counts,
    {} without a recording, None (count unknown) if the file is missing or unfinished."""
    if not record:
        return {}
    try:
        return message_counts(record)
    except (OSError, ValueError):
        return None
