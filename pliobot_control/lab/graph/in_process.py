"""The graph in this process: the four nodes on one EventsExecutor (`pliobot-run` by default).

    summary, nodes = run_in_process(load("square"), record="run.mcap", progress=None)

About five times the lockstep rate of a SingleThreadedExecutor here (docs/design.md section 2).
The runner reads the nodes' state and tallies directly: its summary counts what each node
refused or ignored, and its watchdog names the node a stalled tick waits for.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.task import Future

from pliobot_control.controller_node import ControllerNode
from pliobot_control.controller_params import default_parameters as controller_defaults
from pliobot_control.lab.graph.domain import check_domain
from pliobot_control.lab.graph.node_params import node_parameters, scenario_sim_config
from pliobot_control.lab.graph.outcome import RunSummary, expected_counts, missing_messages
from pliobot_control.lab.graph.watchdog import report_progress, stall_limit_s, who_stalled
from pliobot_control.lab.leftovers import reclaim_and_report
from pliobot_control.lab.live import LiveRelay
from pliobot_control.lab.start_nodes import DomainLock
from pliobot_control.mission_node import MissionNode
from pliobot_control.mission_node import default_parameters as mission_defaults
from pliobot_control.scenario import Scenario
from pliobot_msgs_py.names import STATE_PUBLISHER
from pliobot_msgs_py.recorder_node import RecorderNode
from pliobot_msgs_py.ros.graph_node import GraphNode
from pliobot_msgs_py.ros.membership import same_participant
from pliobot_msgs_py.ros.ros_params import typed_parameters
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.sim_node import SimNode
from pliobot_sim.state_publisher_node import StatePublisherNode
from pliobot_sim.state_publisher_node import default_parameters as state_publisher_defaults


def node_faults(nodes: dict[str, Any]) -> tuple[dict, dict]:
    """({node: {kind: count}}, {"/source on /topic": messages}) from the nodes' tallies."""
    faults, foreign = {}, {}
    for name, node in nodes.items():
        if not isinstance(node, GraphNode):
            continue
        tally = node.input_tally()
        faults[name] = dict(tally.counts)
        for source, n in tally.foreign_sources().items():
            foreign[source] = foreign.get(source, 0) + n
    return faults, foreign


def run_in_process(
    scenario: Scenario,
    record: str | None = None,
    gui: bool = False,
    progress: Callable[[str], None] | None = print,
    max_wall_s: float = 3600.0,
    context=None,
    stall_s: float = 30.0,
    extra_nodes: Sequence[Callable[[Any], Any]] = (),
    stop: Sequence[int] = (),
    live_port: int | None = None,
    ros_args: Sequence[str] = (),
    tf: bool = False,
) -> tuple[RunSummary, dict]:
    """All nodes in this process on one EventsExecutor; returns the summary and the nodes.

    `stall_s`: wall time without a tick after which the run is ended as stalled, naming the
    node waited for. `extra_nodes`: factories (context -> node) of nodes to spin beside the
    graph (tests inject traffic with them). `stop`: a list a signal handler appends its signal
    number to; the run then ends at once, the recording finished. `live_port`: serve the run on a
    Foxglove WebSocket on localhost (pliobot_control.lab.live; 0: any free port), its relay on the
    same executor. `ros_args`: `--ros-args ...` given to every node (rclpy's cli_args). `tf`:
    the state publisher (pliobot_sim.state_publisher_node) beside the graph, on the same
    executor; it waits for no one and no node reads it.
    Raises DomainInUse when another graph holds this ROS_DOMAIN_ID."""

    own_context = context is None
    if own_context:
        context = Context()
        rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    lock = None
    params = node_parameters(scenario, record, gui, tf=tf)
    defaults = {
        STATE_PUBLISHER: state_publisher_defaults(),
        "pliobot_sim": sim_defaults(),
        "pliobot_controller": controller_defaults(),
        "pliobot_mission": mission_defaults(),
    }
    nodes: dict[str, Any] = {}
    extras: list = []
    relay = None
    executor = EventsExecutor(context=context)
    try:
        lock = DomainLock(context.get_domain_id(), f"pliobot-run {scenario.name}").acquire()
        reclaim_and_report("pliobot-run", context.get_domain_id())
        # Kept until the graph's nodes exist: a context's last node destroyed takes its DDS
        # participant, and what discovery found, with it.
        probe = rclpy.create_node("pliobot_run_probe", context=context)
        extras.append(probe)
        executor.add_node(probe)
        check_domain(probe)
        # The run's own nodes: the publishers of this context's participant, whatever a node
        # elsewhere on the domain is called (pliobot_msgs_py.ros.membership; every rclpy node
        # has its /parameter_events publisher).
        own = same_participant(next(iter(probe.publishers)))
        if live_port is not None:  # before the graph, so it sees the run from tick 0
            relay = LiveRelay(context, port=live_port, config=scenario_sim_config(scenario))
            print(
                f"pliobot-run: live view on ws://127.0.0.1:{relay.port} (Foxglove: Open "
                "connection, Foxglove WebSocket)",
                flush=True,
            )
            extras.append(relay.node)
            executor.add_node(relay.node)
        cli = {"cli_args": list(ros_args)} if ros_args else {}
        classes = {
            STATE_PUBLISHER: StatePublisherNode,
            "pliobot_recorder": RecorderNode,
            "pliobot_controller": ControllerNode,
            "pliobot_mission": MissionNode,
            "pliobot_sim": SimNode,
        }
        for name, cls in classes.items():  # the sim last: it starts once its readers match
            if name in params:
                nodes[name] = cls(
                    context=context,
                    parameter_overrides=typed_parameters(defaults.get(name, {}), params[name]),
                    **cli,
                )
                nodes[name].graph_member = own
                executor.add_node(nodes[name])
        for make in extra_nodes:
            extras.append(make(context))
            executor.add_node(extras[-1])
        sim = nodes["pliobot_sim"]
        # The executor's own loop runs until a future completes, and its time-out is only looked
        # at when its event queue runs dry, which a busy lockstep never lets it: so a wall
        # timer of the runner's completes the spin's future every 0.25 s (the watchdog, the
        # progress lines, a stop signal), and the sim's end completes it at once, as does each
        # tenth of the run when progress is printed line by line (a fast run's tenths would
        # otherwise fall between two timer wakes).
        spinning = {"future": None}

        def wake():
            future = spinning["future"]
            if future is not None and not future.done():
                future.set_result(True)

        probe.create_timer(0.25, wake, clock=Clock(clock_type=ClockType.STEADY_TIME))
        sim.on_finish = wake
        start = time.monotonic()
        next_report = 0.1
        if progress is not None and not getattr(progress, "continuous", False):
            sim.on_time = (next_report * scenario.duration_s - 1e-12, wake)
        last_tick, last_progress = -1, time.monotonic()
        stalled = None
        while not (sim.done or sim.failed) and time.monotonic() - start < max_wall_s and not stop:
            # The executor's own loop (no Python loop per callback), woken by `wake`.
            spinning["future"] = Future(executor=executor)
            executor.spin_until_future_complete(spinning["future"], timeout_sec=0.5)
            now = time.monotonic()
            if sim.state.tick != last_tick:  # armed from the start: tick 0 may never come
                last_tick, last_progress = sim.state.tick, now
            elif now - last_progress > stall_limit_s(stall_s, last_tick):
                stalled = f"{who_stalled(nodes)} for {now - last_progress:.1f} s"
                break
            next_report = report_progress(progress, scenario, sim.state.time_s, next_report)
            if progress is not None and not getattr(progress, "continuous", False):
                sim.on_time = (next_report * scenario.duration_s - 1e-12, wake)
        wall = time.monotonic() - start
        recorder = nodes.get("pliobot_recorder")
        if recorder is not None:  # let the last tick's messages reach the recorder
            expected = expected_counts(scenario, sim.state.tick)
            drain_until = time.monotonic() + 5.0
            while (
                time.monotonic() < drain_until
                and not stop
                and any(recorder.writer.message_count.get(t, 0) < n for t, n in expected.items())
            ):
                executor.spin_once(timeout_sec=0.02)
            for _ in range(20):
                executor.spin_once(timeout_sec=0.005)
        s = sim.state
        completed = sim.done and not sim.failed
        if stalled:
            reason = f"stalled: {stalled}"
        elif stop:
            reason = f"stopped by {signal.Signals(stop[0]).name}"
        else:
            reason = (
                "ok" if completed else (sim.failed or f"wall-time limit {max_wall_s} s reached")
            )
        faults, foreign = node_faults(nodes)
        recorded = recorder.message_count if recorder is not None else {}
        summary = RunSummary(
            scenario=scenario.name,
            completed=completed,
            reason=reason,
            ticks=s.tick,
            sim_time_s=s.time_s,
            wall_time_s=wall,
            final_position_m=tuple(float(v) for v in s.position_m),
            final_yaw_rad=float(s.yaw_rad),
            record=str(record) if record else None,
            published=dict(sim.published_count),
            recorded=recorded,
            faults=faults,
            foreign=foreign,
            missing=missing_messages(expected_counts(scenario, s.tick), recorded)
            if recorder is not None and completed
            else {},
            stalled=stalled,
            signal=stop[0] if stop else None,
            domain_in_use=sim.domain_in_use,
            record_error=getattr(recorder, "error", None),
            recorder_waits=sim.recorder_waits,
        )
        return summary, nodes
    finally:
        if relay is not None and context.ok():
            relay.drain()  # the run's last ticks, taken since the last timer
        executor.shutdown()
        for node in [*extras, *nodes.values()]:
            node.destroy_node()
        if relay is not None:
            relay.server.stop()
        if lock is not None:
            lock.release()
        if own_context:
            rclpy.try_shutdown(context=context)
