"""`pliobot-run SCENARIO [--record FILE.mcap] [--processes] [--live [PORT]] [--domain-id N] [--ros-args ...]`: run a scenario end to end.

By default the four nodes (sim, controller, mission, recorder) share one process and one
`EventsExecutor` (about five times the lockstep rate of `SingleThreadedExecutor` here, see
docs/design.md section 2). With `--processes` each node is its own process, started through
this interpreter by `start_nodes.NodeGraph` from one generated parameter file; this process then
only watches the state and `/diagnostics`, and a node that exits early is named with its status
or signal. The same node classes serve both.

A run is exact or it says why not (docs/design.md section 6): its summary lists the inputs the
nodes refused or ignored (foreign traffic, by node), the waits past a timeout, a recording's
missing messages, and the exit status names the gravest class (`EXIT_STATUSES`). A progress
watchdog (`--stall-s` of wall time without a tick) ends a stalled run naming the node that
stopped answering. SIGINT and SIGTERM stop every node, finish the recording, print the summary
so far and exit 130 / 143. One graph per ROS_DOMAIN_ID: a second is refused at start-up
(start_nodes.DomainLock).

What a ROS user expects of the command (docs/design.md section 2): the ROS_DOMAIN_ID is printed
first (`--domain-id N` chooses it); progress in sim time follows (`Progress`: a bar on a
terminal, a flushed line per tenth when piped); `--ros-args ...` is checked by rcl and given to
every node. `--record` ends with `complete_recording`: /tf, /tf_static and the 3D scene added to
the finished file (pliobot_control.lab.visual_channels, docs/decisions.md#tf-after-the-run).
`--live [PORT]` serves the run on a Foxglove WebSocket on localhost (pliobot_control.lab.live),
a reader only: the result is bit-identical with it (test/lab/test_cli.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import shutil
import signal
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import yaml

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.task import Future

from pliobot_control.controller_node import ControllerNode
from pliobot_control.lab.live import DEFAULT_PORT, LiveRelay, LiveUnavailable
from pliobot_control.lab.visual_channels import add_visual_channels
from pliobot_control.controller_node import default_parameters as controller_defaults
from pliobot_control.lab.start_nodes import (
    DOMAIN_IN_USE_STATUS, DomainInUse, DomainLock, NodeGraph, domain_id,
)
from pliobot_control.mission_node import MissionNode
from pliobot_control.mission_node import default_parameters as mission_defaults
from pliobot_control.scenario import Scenario, ScenarioError, load_scenario, scenario_names
from pliobot_msgs_py import contract
from pliobot_msgs_py.convert import NS_PER_S, quaternion_to_yaw
from pliobot_msgs_py.diagnostics import ERROR, FAULT_KINDS, SUMMARY
from pliobot_msgs_py.mcap_io import cdr_leading_stamp_ns, message_counts
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.quiet import quiet_fds
from pliobot_msgs_py.recorder_node import RecorderNode
from pliobot_msgs_py.ros.senders import HOLD_LIMIT_S, identified_subscription, take_in_arrival_order
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.config import split_configs
from pliobot_sim.sim_node import SimNode

EXIT_STATUSES = {
    0: ("completed", "the run completed exactly: nothing refused or ignored, no timeout, the "
                     "recording complete"),
    1: ("failed", "the simulation diverged, a node died (named with its status or signal), or "
                  "the wall-time limit was reached"),
    2: ("bad input", "a scenario, parameter, output path or command-line error (one line, "
                     "nothing started)"),
    3: ("stalled", "no tick for --stall-s of wall time: the run was ended, naming the node that "
                   "stopped answering"),
    4: ("foreign traffic", "messages from a node that is not the graph's were seen and ignored "
                           "(named by node); the result is unchanged"),
    5: ("recording incomplete", "the recording misses messages, or could not be written"),
    6: ("refused inputs", "the graph's own nodes sent inputs refused or clamped (malformed, out of "
                          "range, duplicate, stale, future, saturated rates)"),
    7: ("timeouts", "a node waited for a peer longer than its timeout (in lockstep the result is "
                    "still exact)"),
    DOMAIN_IN_USE_STATUS: ("domain in use", "another graph runs on this ROS_DOMAIN_ID: refused "
                                            "to start, naming it"),
    130: ("SIGINT", "stopped by SIGINT: every node stopped, the recording finished"),
    143: ("SIGTERM", "stopped by SIGTERM: every node stopped, the recording finished"),
}
"""pliobot-run's exit statuses (README, docs/design.md section 6): where several classes apply,
the lowest non-zero status but 2 wins (a signal first)."""
EXACT_DATA_STATUSES = (0, 4, 7)
"""The statuses whose recording holds the exact run: completed, or completed with foreign traffic
ignored or a wait past a timeout, both of which lockstep keeps out of the result (the report
judges these; a loaded machine makes waits past the timeout)."""
REFUSED_KINDS = ("refused", "duplicate", "stale", "future", "clamped")
WATCH_PERIOD_S = 0.01
"""The --processes runner's watch loop: it takes what its watcher heard at this period (s)."""
RECORDER_WINDOW_TICKS = 50
"""How far the sim may step ahead of what the recorder holds: half the writers' keep-last depth
(contract.TICK_QOS, 100), so a sample is always still held for a recorder that has not
acknowledged it (docs/design.md section 6, recording)."""
FIRST_TICK_ALLOWANCE_S = HOLD_LIMIT_S
"""Extra wall time the stall watchdog grants the first tick: a node holds its first messages
until discovery names their sender (pliobot_msgs_py.ros.senders, at most HOLD_LIMIT_S), which on
a loaded machine takes seconds."""
FINAL_WAIT_S = 10.0
"""Wall time pliobot-run --processes waits, once the sim has reached its duration, for the sim
to exit and for the controller's answer to the final state, before it stops the nodes."""


@dataclasses.dataclass
class RunSummary:
    scenario: str
    completed: bool
    reason: str
    ticks: int
    sim_time_s: float
    wall_time_s: float
    final_position_m: tuple
    final_yaw_rad: float
    record: str | None
    published: dict
    recorded: dict | None  # messages per topic in the recording; None if it could not be read
    faults: dict = dataclasses.field(default_factory=dict)    # node -> {kind: count}
    foreign: dict = dataclasses.field(default_factory=dict)   # "/node on /topic" -> messages
    missing: dict = dataclasses.field(default_factory=dict)   # topic -> messages not recorded
    stalled: str | None = None   # the node that stopped answering, and on what
    signal: int | None = None    # the stop signal, if one ended the run
    domain_in_use: bool = False
    record_error: str | None = None
    recorder_waits: int | None = None   # ticks the sim waited for the recorder (not a fault)
    visual: dict = dataclasses.field(default_factory=dict)   # topic -> messages added after the run

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.nan

    def count(self, *kinds: str) -> int:
        """Faults of `kinds` summed over the nodes."""
        return sum(counts.get(kind, 0) for counts in self.faults.values() for kind in kinds)

    def classes(self) -> list[int]:
        """The exit statuses that apply to this run (EXIT_STATUSES), gravest first."""
        out = []
        if self.signal:
            out.append(128 + self.signal)
        if self.domain_in_use:
            out.append(DOMAIN_IN_USE_STATUS)
        elif self.stalled:
            out.append(3)
        elif not self.completed and not self.signal:
            out.append(1)
        if self.count("foreign") or self.foreign:
            out.append(4)
        if self.missing or self.record_error or (self.record and self.recorded is None):
            out.append(5)
        if self.count(*REFUSED_KINDS):
            out.append(6)
        if self.count("timeouts"):
            out.append(7)
        return out

    @property
    def status(self) -> int:
        """The exit status: the gravest class that applies, 0 when none does."""
        classes = self.classes()
        return classes[0] if classes else 0

    def text(self) -> str:
        x, y, z = self.final_position_m
        status = self.status
        if self.signal:
            head = f"STOPPED by {signal.Signals(self.signal).name}"
        elif not self.completed:
            head = f"FAILED ({self.reason})"
        elif status:
            head = "completed, but " + "; ".join(EXIT_STATUSES[c][0] for c in self.classes())
        else:
            head = "completed"
        lines = [
            f"scenario {self.scenario}: {head}",
            f"  ticks {self.ticks}, sim time {self.sim_time_s:.3f} s, wall time "
            f"{self.wall_time_s:.2f} s, real-time factor {self.real_time_factor:.2f}",
            f"  final position x {x * 100:+.3f} cm, y {y * 100:+.3f} cm, z {z * 1000:.3f} mm; "
            f"yaw {math.degrees(self.final_yaw_rad):+.2f} deg",
        ]
        if self.foreign or self.count("foreign"):
            sources = ", ".join(f"{k} ({n})" for k, n in sorted(self.foreign.items())) or \
                f"{self.count('foreign')} messages"
            lines.append(f"  foreign traffic ignored: {sources}")
        for kinds, label in ((REFUSED_KINDS, "refused inputs"), (("timeouts",), "timeouts")):
            per_node = {node: {k: counts[k] for k in kinds if counts.get(k)}
                        for node, counts in sorted(self.faults.items())}
            per_node = {node: c for node, c in per_node.items() if c}
            if per_node:
                lines.append(f"  {label}: " + "; ".join(
                    f"{node} " + ", ".join(f"{n} {k}" for k, n in c.items())
                    for node, c in per_node.items()))
        if self.record:
            lines.append(f"  recording {self.record} " + (
                f"(not written: {self.record_error})" if self.record_error else
                "(no finished file to count)" if self.recorded is None else
                f"({sum(self.recorded.values())} messages)"))
            if self.visual:
                lines.append("  added after the run: " + ", ".join(
                    f"{topic} {n}" for topic, n in self.visual.items()))
            if self.missing:
                lines.append("  recording incomplete: " + ", ".join(
                    f"{topic} misses {n}" for topic, n in sorted(self.missing.items())))
        if status:
            lines.append(f"  exit status {status} ({EXIT_STATUSES[status][0]})")
        return "\n".join(lines)


def expected_counts(scenario: Scenario, ticks: int) -> dict[str, int]:
    """Messages per per-tick topic a complete recording of `ticks` ticks holds: one per tick
    0..ticks of each (the rates answer every state, the final one too), the setpoints in the
    yaw modes only."""
    yaw = scenario.mission.mode in ("yaw_schedule", "yaw_rate")
    return {t.name: ticks + 1 for t in contract.PER_TICK_TOPICS
            if yaw or t is not contract.YAW_SETPOINT}


def missing_messages(expected: dict[str, int], recorded: dict | None) -> dict[str, int]:
    """{topic: messages missing} of a recording against `expected` (empty when complete)."""
    if recorded is None:
        return {}
    return {topic: n - recorded.get(topic, 0) for topic, n in expected.items()
            if recorded.get(topic, 0) < n}


def check_domain(node) -> None:
    """DomainInUse if a graph node other than this process's is on the domain already (what
    discovery has found by now; start_nodes.DomainLock covers graphs started on this host)."""
    for name, namespace in node.get_node_names_and_namespaces():
        if name in contract.GRAPH_READERS and name != node.get_name():
            raise DomainInUse(f"ROS_DOMAIN_ID {node.context.get_domain_id()} is in use by "
                              f"another graph: found node {namespace.rstrip('/')}/{name}; "
                              "not starting (set ROS_DOMAIN_ID to a free domain)")


def _sim_overrides_validator(overrides):
    known = sim_defaults()
    unknown = sorted(k for k in overrides if k not in known)
    if unknown:
        hints = []
        for key in unknown:  # a bare field name: say which section it lives in
            near = sorted(k for k in known if k.endswith("." + key) and not k.startswith("node."))
            if near:
                hints.append(f"{key!r} is {' or '.join(repr(k) for k in near)} "
                             f"(write it as sim: {{{near[0].split('.')[0]}: {{{key}: ...}}}})")
        raise ParameterError(f"unknown sim parameter(s) {', '.join(unknown)}"
                             + (f"; {'; '.join(hints)}" if hints else "")
                             + "; sim overrides are sections of config/*.yaml, e.g. "
                             "sim: {contact: {static_friction: 0.8}}")
    split_configs({**known, **overrides})


def load(name_or_path) -> Scenario:
    return load_scenario(name_or_path, validate_sim=_sim_overrides_validator)


def node_parameters(scenario: Scenario, record: str | None, gui: bool = False,
                    watchers: int = 0) -> dict[str, dict[str, Any]]:
    """Parameters of each node for this scenario, by node name (flat dotted names).

    `watchers`: extra readers of the per-tick topics (the --processes runner's own watcher,
    which reads the states, the rates and the setpoints): the sim, the controller and the
    mission each wait for them on top of their graph readers, so that a reader counted early
    (the watcher) cannot stand in for one not yet matched (the recorder once missed the
    controller's answer to tick 0)."""

    mission = scenario.mission
    control_mode = {"yaw_schedule": "yaw", "yaw_rate": "yaw"}.get(mission.mode, mission.mode)
    pairs = control_mode == "yaw"
    # /clock readers the sim waits for before tick 0 (the mission must see every tick): the
    # mission's and the recorder's (if any). The use_sim_time nodes set their clocks from the
    # stamps they take (pliobot_msgs_py.ros.sim_time), with no time-source reader of their own.
    clock_readers = 1 + (1 if record else 0)
    controller = {f"controller.{k}": v for k, v in
                  dataclasses.asdict(scenario.controller_config()).items()}
    return {
        "pliobot_sim": {
            "node.duration_s": scenario.duration_s,
            "node.min_state_subscribers": 1 + (1 if record else 0) + watchers,
            "node.min_clock_subscribers": clock_readers,
            "node.gui": gui,
            "node.recorder_window_ticks": RECORDER_WINDOW_TICKS if record else 0,
            **scenario.sim,
        },
        "pliobot_controller": {
            "use_sim_time": True,
            "node.mode": control_mode,
            "node.left_step_m": mission.left_step_m,
            "node.right_step_m": mission.right_step_m,
            "node.pair_setpoints": pairs,
            "node.initial_yaw_setpoint_rad": 0.0,
            "node.closed_path": mission.closed,
            "node.min_rates_subscribers": 1 + (1 if record else 0) + watchers,
            **{f"guidance.{k}": v for k, v in
               dataclasses.asdict(mission.guidance_config()).items()},
            **controller,
            # the legs are one geometry: a scenario's leg overrides reach the controller's
            # inverse kinematics as well as the sim (the core loop shares the sim's kinematics)
            **{k: v for k, v in scenario.sim.items() if k.startswith("leg.")},
        },
        "pliobot_mission": {"use_sim_time": True, "node.scenario": str(scenario.path),
                            "node.min_setpoint_subscribers": 1 + (1 if record else 0)
                            + watchers},
        **({"pliobot_recorder": {"use_sim_time": True, "node.output_path": str(record),
                                 "node.scenario_file": str(scenario.path or ""),
                                 "node.await_topics": ",".join(
                                     t.name for t in contract.PER_TICK_TOPICS
                                     if t is not contract.CLOCK and
                                     (pairs or t is not contract.YAW_SETPOINT))}}
           if record else {}),
    }


def _typed(defaults: dict, values: dict) -> list:
    """rclpy Parameters whose types match the declared defaults (1 -> 1.0 for a float)."""

    out = []
    for name, value in values.items():
        default = defaults.get(name)
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(value, tuple):
            value = list(value)
        out.append(Parameter(name, value=value))
    return out


class SimTime(str):
    """A progress line ("  NAME: sim time T / D s") that also carries its numbers."""

    def __new__(cls, name: str, t_s: float, duration_s: float):
        line = super().__new__(cls, f"  {name}: sim time {t_s:6.2f} / {duration_s:.2f} s")
        line.name, line.t_s, line.duration_s = name, t_s, duration_s
        return line


class Progress:
    """pliobot-run's progress in sim time: on a terminal a bar redrawn in place at every update;
    piped, a plain line per tenth of the run, each flushed at once (a log reads as it runs)."""

    def __init__(self, stream=None, tty: bool | None = None, width: int = 30):
        self.stream = stream if stream is not None else sys.stdout
        self.tty = bool(self.stream.isatty()) if tty is None else tty
        self.continuous = self.tty       # every update, not every tenth
        self.width = width
        self._drawn = False

    def __call__(self, line: str) -> None:
        if self.tty and isinstance(line, SimTime):
            fraction = min(max(line.t_s / line.duration_s, 0.0), 1.0) if line.duration_s > 0 else 1.0
            full = round(fraction * self.width)
            self.stream.write(f"\r  {line.name} [{'#' * full}{'.' * (self.width - full)}] "
                              f"{line.t_s:6.2f} / {line.duration_s:.2f} s sim time")
            self._drawn = True
        else:
            self.stream.write(f"{line}\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line (before the summary)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


def _stall_limit_s(stall_s: float, tick: int) -> float:
    """Wall time without a tick after which the watchdog ends the run: `stall_s`, and for the
    first tick (tick or stamp 0) FIRST_TICK_ALLOWANCE_S more."""
    return stall_s + (FIRST_TICK_ALLOWANCE_S if tick == 0 else 0.0)


def _spin_and_take(executor, watched, timeout_s: float) -> None:
    """One turn of the watch loop: the watcher's executor (timers, discovery), then every
    message its subscriptions hold, in publication order."""
    executor.spin_once(timeout_sec=timeout_s)
    take_in_arrival_order(watched)


def _report_progress(progress, scenario: Scenario, t_s: float, next_report: float) -> float:
    """Call `progress` with a SimTime line when a tenth of the run has passed (or at every call
    for a continuous one, a terminal's bar); returns the next tenth to report."""
    if progress is None:
        return next_report
    fraction = t_s / scenario.duration_s
    if getattr(progress, "continuous", False) or fraction >= next_report:
        progress(SimTime(scenario.name, t_s, scenario.duration_s))
        while next_report <= fraction:
            next_report += 0.1
    return next_report


def scenario_sim_config(scenario: Scenario):
    """The SimConfig the sim builds for `scenario` (config/ with its `sim:` overrides)."""
    return split_configs({**sim_defaults(), **scenario.sim})[1]


def complete_recording(record, scenario: Scenario) -> dict[str, int]:
    """Add /tf, /tf_static and /pliobot/scene to a finished recording of `scenario`
    (pliobot_control.lab.visual_channels, after the run, off the lockstep loop); the sim's
    /robot_description is already in it. Returns the messages added per topic."""
    return add_visual_channels(record, config=scenario_sim_config(scenario))


_STALL_ROLES = {
    "pliobot_mission": "no yaw setpoint for tick {tick}",
    "pliobot_controller": "no command for tick {tick}",
    "pliobot_sim": "tick {tick} answered, not stepped",
    "pliobot_recorder": "tick {tick} held for the recorder",
}
"""What each node the lockstep waits on leaves undone when it stalls at `tick`, in the order a
tick passes through them (the watchdog's text, `who_stalled` and `who_stalled_seen`)."""


def _stalled(name: str, tick: int, why: str = "") -> str:
    """'pliobot_mission (no yaw setpoint for tick 50)', with `why` appended inside the brackets."""
    return f"{name} ({_STALL_ROLES[name].format(tick=tick)}{why})"


def who_stalled(nodes: dict[str, Any]) -> str:
    """In-process: which node the lockstep waits for, and for what (the sim waits for a command;
    the controller may wait for its setpoint; the recorder's handshake may hold the sim)."""
    sim = nodes["pliobot_sim"]
    controller = nodes.get("pliobot_controller")
    tick = sim.state.tick
    stamp = tick * sim.ts_ns
    waiting_for = getattr(sim, "waiting_for_recorder", lambda: None)()
    if waiting_for:
        return waiting_for
    if controller is None:
        return _stalled("pliobot_controller", tick)
    if controller._answered_ns >= stamp:
        return _stalled("pliobot_sim", tick)
    if stamp in controller._odom and stamp in controller._states and controller._needs_setpoint() \
            and stamp not in controller._setpoints:
        return _stalled("pliobot_mission", tick)
    return _stalled("pliobot_controller", tick)


def who_stalled_seen(tick: int, answered_tick: int, setpoint_tick: int, *, yaw: bool,
                     recording: bool, stopped: set[str] = frozenset()) -> str:
    """As processes, from the watcher's side: which node the lockstep waits for at `tick`,
    given the latest tick whose command (`answered_tick`) and yaw setpoint (`setpoint_tick`)
    the watcher has seen.

    A node whose process is stopped (`NodeGraph.stopped()`) and that the lockstep waits on (the
    mission only with a yaw setpoint, the recorder only when recording) is named first, with
    ": its process is stopped": the watcher's topics cannot tell a mission stopped halfway
    through delivering its setpoint (the watcher has it, the controller not) from a stuck
    controller. Otherwise the topics decide: no command for the tick is the controller's,
    unless the setpoint it waits for is missing too; a command and no next tick, the sim's."""
    waited_on = {"pliobot_controller", "pliobot_sim"}
    if yaw:
        waited_on.add("pliobot_mission")
    if recording:
        waited_on.add("pliobot_recorder")
    for name in _STALL_ROLES:
        if name in stopped and name in waited_on:
            return _stalled(name, tick, ": its process is stopped")
    if answered_tick < tick:
        return _stalled("pliobot_mission" if yaw and setpoint_tick < tick
                        else "pliobot_controller", tick)
    return _stalled("pliobot_sim", tick)


def node_faults(nodes: dict[str, Any]) -> tuple[dict, dict]:
    """({node: {kind: count}}, {"/source on /topic": messages}) from the nodes' tallies."""
    faults, foreign = {}, {}
    for name, node in nodes.items():
        tally = getattr(node, "tally", None)
        if tally is None:
            continue
        if name == "pliobot_sim":
            node._sync_clamped()
        faults[name] = dict(tally.counts)
        for source, n in tally.foreign_sources().items():
            foreign[source] = foreign.get(source, 0) + n
    return faults, foreign


def run_in_process(scenario: Scenario, record: str | None = None, gui: bool = False,
                   progress: Callable[[str], None] | None = print,
                   max_wall_s: float = 3600.0, context=None, stall_s: float = 30.0,
                   extra_nodes: Sequence[Callable[[Any], Any]] = (),
                   stop: Sequence[int] = (), live_port: int | None = None,
                   ros_args: Sequence[str] = ()) -> tuple[RunSummary, dict]:
    """All nodes in this process on one EventsExecutor; returns the summary and the nodes.

    `stall_s`: wall time without a tick after which the run is ended as stalled, naming the
    node waited for. `extra_nodes`: factories (context -> node) of nodes to spin beside the
    graph (tests inject traffic with them). `stop`: a list a signal handler appends its signal
    number to; the run then ends at once, the recording finished. `live_port`: serve the run on a
    Foxglove WebSocket on localhost (pliobot_control.lab.live; 0: any free port), its relay on the
    same executor. `ros_args`: `--ros-args ...` given to every node (rclpy's cli_args).
    Raises DomainInUse when another graph holds this ROS_DOMAIN_ID."""

    own_context = context is None
    if own_context:
        context = Context()
        rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    lock = None
    params = node_parameters(scenario, record, gui)
    defaults = {"pliobot_sim": sim_defaults(), "pliobot_controller": controller_defaults(),
                "pliobot_mission": mission_defaults()}
    nodes: dict[str, Any] = {}
    extras: list = []
    relay = None
    executor = EventsExecutor(context=context)
    try:
        lock = DomainLock(context.get_domain_id(), f"pliobot-run {scenario.name}").acquire()
        # Kept until the graph's nodes exist: a context's last node destroyed takes its DDS
        # participant, and what discovery found, with it.
        probe = rclpy.create_node("pliobot_run_probe", context=context)
        extras.append(probe)
        executor.add_node(probe)
        check_domain(probe)
        if live_port is not None:       # before the graph, so it sees the run from tick 0
            relay = LiveRelay(context, port=live_port, config=scenario_sim_config(scenario))
            print(f"pliobot-run: live view on ws://127.0.0.1:{relay.port} (Foxglove: Open "
                  "connection, Foxglove WebSocket)", flush=True)
            extras.append(relay.node)
            executor.add_node(relay.node)
        cli = {"cli_args": list(ros_args)} if ros_args else {}
        classes = {"pliobot_recorder": RecorderNode, "pliobot_controller": ControllerNode,
                   "pliobot_mission": MissionNode, "pliobot_sim": SimNode}
        for name, cls in classes.items():  # the sim last: it starts once its readers match
            if name in params:
                nodes[name] = cls(context=context, parameter_overrides=_typed(
                    defaults.get(name, {}), params[name]), **cli)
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
        while not (sim.done or sim.failed) and time.monotonic() - start < max_wall_s \
                and not stop:
            # The executor's own loop (no Python loop per callback), woken by `wake`.
            spinning["future"] = Future(executor=executor)
            executor.spin_until_future_complete(spinning["future"], timeout_sec=0.5)
            now = time.monotonic()
            if sim.state.tick != last_tick or not sim.started:
                last_tick, last_progress = sim.state.tick, now
            elif now - last_progress > _stall_limit_s(stall_s, last_tick):
                stalled = f"{who_stalled(nodes)} for {now - last_progress:.1f} s"
                break
            next_report = _report_progress(progress, scenario, sim.state.time_s, next_report)
            if progress is not None and not getattr(progress, "continuous", False):
                sim.on_time = (next_report * scenario.duration_s - 1e-12, wake)
        wall = time.monotonic() - start
        recorder = nodes.get("pliobot_recorder")
        if recorder is not None:  # let the last tick's messages reach the recorder
            expected = expected_counts(scenario, sim.state.tick)
            drain_until = time.monotonic() + 5.0
            while time.monotonic() < drain_until and not stop and any(
                    recorder.writer.message_count.get(t, 0) < n for t, n in expected.items()):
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
            reason = "ok" if completed else (sim.failed or f"wall-time limit {max_wall_s} s reached")
        faults, foreign = node_faults(nodes)
        recorded = recorder.message_count if recorder is not None else {}
        summary = RunSummary(
            scenario=scenario.name, completed=completed, reason=reason, ticks=s.tick,
            sim_time_s=s.time_s, wall_time_s=wall,
            final_position_m=tuple(float(v) for v in s.position_m), final_yaw_rad=float(s.yaw_rad),
            record=str(record) if record else None, published=dict(sim.published_count),
            recorded=recorded, faults=faults, foreign=foreign,
            missing=missing_messages(expected_counts(scenario, s.tick), recorded)
            if recorder is not None and completed else {},
            stalled=stalled, signal=stop[0] if stop else None,
            domain_in_use=sim.domain_in_use,
            record_error=getattr(recorder, "error", None), recorder_waits=sim.recorder_waits)
        return summary, nodes
    finally:
        if relay is not None and context.ok():
            relay.drain()                # the run's last ticks, taken since the last timer
        executor.shutdown()
        for node in [*extras, *nodes.values()]:
            node.destroy_node()
        if relay is not None:
            relay.server.stop()
        if lock is not None:
            lock.release()
        if own_context:
            rclpy.try_shutdown(context=context)


def write_params_file(params: dict[str, dict[str, Any]], path: Path) -> Path:
    document = {name: {"ros__parameters": _nest(values)} for name, values in params.items()}
    path.write_text(yaml.safe_dump(document, sort_keys=True))
    return path


def _nest(flat: dict[str, Any]) -> dict:
    tree: dict = {}
    for name, value in flat.items():
        node = tree
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return tree


def _parse_summary(status) -> tuple[dict, dict]:
    """({kind: count}, {"/source on /topic": n}) of a node's SUMMARY diagnostic status."""
    values = {kv.key: kv.value for kv in status.values}
    counts = {kind: int(values.get(kind, 0)) for kind in FAULT_KINDS}
    foreign = {}
    for part in filter(None, values.get("foreign_publishers", "").split("; ")):
        source, _, n = part.rpartition(": ")
        foreign[source] = int(n) if n.isdigit() else 0
    return counts, foreign


def run_processes(scenario: Scenario, record: str | None = None, gui: bool = False,
                  progress: Callable[[str], None] | None = print,
                  max_wall_s: float = 3600.0, stall_s: float = 30.0,
                  stop: Sequence[int] = (), live_port: int | None = None,
                  ros_args: Sequence[str] = ()) -> RunSummary:
    """Each node its own process (start_nodes.NodeGraph); this process watches and summarises.

    The watcher reads the graph's own publishers only (pliobot_msgs_py.ros.senders): the sim's
    state, the controller's rates and the mission's setpoints (to name a stalled node), and
    each node's input summary on /diagnostics. `live_port`: the live view's relay runs in this
    process, on the watcher's executor. `ros_args` go to every node's command line. Raises
    DomainInUse when another graph holds this ROS_DOMAIN_ID."""

    lock = DomainLock(domain_id(), f"pliobot-run --processes {scenario.name}").acquire()
    workdir = Path(tempfile.mkdtemp(prefix="pliobot-run-"))
    context = Context()
    rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    watcher = None
    executor = None
    graph = None
    relay = None
    try:
        watcher = rclpy.create_node(contract.RUN_WATCHER, context=context)
        check_domain(watcher)
        params_file = write_params_file(node_parameters(scenario, record, gui, watchers=1),
                                        workdir / "params.yaml")
        seen = {"t_ns": 0, "odom": None, "done": False, "failed": None, "ticks": 0,
                "rates_ns": -1, "setpoint_ns": -1}
        summaries: dict[str, tuple[dict, dict]] = {}
        foreign_here: dict[str, int] = {}
        duration_ns = round(scenario.duration_s * 1e9)
        ts_ns = round(scenario_sim_config(scenario).sim.control_period_s * NS_PER_S)

        def on_odom(data: bytes):
            # Raw (serialised) messages: this process shares the two cores with the nodes, so
            # it reads the stamp from the CDR bytes and decodes only the last odometry, at the end.
            if seen["odom"] is None:  # wall time counts from the first tick, not process start-up
                seen["first_wall"] = time.monotonic()
            seen["odom"] = data
            seen["t_ns"] = cdr_leading_stamp_ns(data)
            seen["ticks"] += 1
            if seen["t_ns"] >= duration_ns:  # the sim's final state: done even if its
                seen["done"] = True          # "duration reached" diagnostic was missed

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
        for topic, handler in ((contract.ODOM, on_odom), (contract.DIAGNOSTICS, on_diag),
                               (contract.ACTUATOR_RATES, stamp_of("rates_ns")),
                               (contract.YAW_SETPOINT, stamp_of("setpoint_ns")),
                               (contract.ACTUATOR_STATES, lambda _: None)):
            # actuator_states: counted by the sim before it starts (node_parameters(watchers=1)),
            # so no tick is missed.
            # taken by the loop below, all waiting at once (a wake-up per message would let the
            # loop fall behind the run: pliobot_msgs_py.ros.senders, wake=False)
            watched.append(identified_subscription(watcher, topic, handler, on_foreign(topic),
                                                   senders=contract.senders_of(topic), wake=False))
        executor = EventsExecutor(context=context)
        executor.add_node(watcher)
        if live_port is not None:
            relay = LiveRelay(context, port=live_port, config=scenario_sim_config(scenario))
            print(f"pliobot-run: live view on ws://127.0.0.1:{relay.port} (Foxglove: Open "
                  "connection, Foxglove WebSocket)", flush=True)
            executor.add_node(relay.node)
        graph = NodeGraph.from_params(params_file, record=bool(record), env=dict(os.environ),
                                      ros_args=ros_args)
        start = time.monotonic()
        next_report = 0.1
        last_ns, last_progress = -1, time.monotonic()
        stalled = None
        yaw = scenario.mission.mode in ("yaw_schedule", "yaw_rate")
        graph.start()
        while not (seen["done"] or seen["failed"]) and time.monotonic() - start < max_wall_s \
                and not stop:
            _spin_and_take(executor, watched, WATCH_PERIOD_S)
            ended = graph.failure()
            if ended:
                seen["failed"] = seen["failed"] or ended
                break
            if graph.sim_ended_the_run():
                break
            now = time.monotonic()
            if seen["t_ns"] != last_ns or seen["odom"] is None:
                last_ns, last_progress = seen["t_ns"], now
            elif now - last_progress > _stall_limit_s(stall_s, seen["t_ns"]):
                who = who_stalled_seen(seen["t_ns"] // ts_ns, seen["rates_ns"] // ts_ns,
                                       seen["setpoint_ns"] // ts_ns, yaw=yaw,
                                       recording=bool(record), stopped=graph.stopped())
                stalled = f"{who} for {now - last_progress:.1f} s"
                break
            next_report = _report_progress(progress, scenario, seen["t_ns"] * 1e-9, next_report)
        wall = time.monotonic() - seen.get("first_wall", start)
        if seen["done"] and not stop:
            # The sim flushes its last tick, then exits by itself; the controller's answer to
            # that final state is waited for too (a SIGINT sent before a loaded controller has
            # published it would lose the recording's last command).
            until = time.monotonic() + FINAL_WAIT_S
            while (graph.processes["pliobot_sim"].poll() is None
                   or seen["rates_ns"] < seen["t_ns"]) and time.monotonic() < until and not stop:
                _spin_and_take(executor, watched, WATCH_PERIOD_S)
    finally:
        if graph is not None:
            graph.stop(timeout_s=30.0, while_waiting=(lambda: _spin_and_take(executor, watched, 0.02))
                       if executor is not None else None)
        if executor is not None:
            for _ in range(10):                   # the last input summaries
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
    position = (odom.pose.pose.position.x, odom.pose.pose.position.y,
                odom.pose.pose.position.z) if odom else (math.nan,) * 3
    yaw_rad = quaternion_to_yaw(odom.pose.pose.orientation) if odom else math.nan
    completed = bool(seen["done"]) and not seen["failed"] and not stalled
    if stalled:
        reason = f"stalled: {stalled}"
    elif stop and not completed:
        reason = f"stopped by {signal.Signals(stop[0]).name}"
    else:
        reason = "ok" if completed else (seen["failed"] or "wall-time limit")
    faults = {name: counts for name, (counts, _) in summaries.items()}
    foreign = dict(foreign_here)
    for _, sources in summaries.values():
        for key, n in sources.items():
            foreign[key] = foreign.get(key, 0) + n
    ticks = round(seen["t_ns"] / 1e6)
    recorded = _file_counts(record, message_counts)
    return RunSummary(scenario=scenario.name, completed=completed, reason=reason,
                      ticks=ticks, sim_time_s=seen["t_ns"] * 1e-9,
                      wall_time_s=wall, final_position_m=position, final_yaw_rad=yaw_rad,
                      record=str(record) if record else None, published={},
                      recorded=recorded, faults=faults, foreign=foreign,
                      missing=missing_messages(expected_counts(scenario, ticks), recorded)
                      if record and completed else {},
                      stalled=stalled, signal=stop[0] if stop else None,
                      domain_in_use="is in use by another graph" in reason
                      or f"exited with status {DOMAIN_IN_USE_STATUS}" in reason,
                      record_error=seen.get("record_error"),
                      recorder_waits=seen.get("recorder_waits"))


def _file_counts(record, message_counts) -> dict | None:
    """What the recording holds, when the recorder ran in its own process: its file's counts,
    {} without a recording, None (count unknown) if the file is missing or unfinished."""
    if not record:
        return {}
    try:
        return message_counts(record)
    except (OSError, ValueError):
        return None


def check_output_path(record: str) -> None:
    """ParameterError of one line if the recording cannot be written where asked (a directory,
    a parent that is a file or cannot be made, no permission), before anything starts; a test
    file made here is removed."""
    path = Path(record)
    if path.is_dir():
        raise ParameterError(f"--record {record}: is a directory; give a file name (.mcap)")
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise ParameterError(f"--record {record}: {parent} is a file, not a folder")
    existed = path.exists()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "ab"):
            pass
    except OSError as error:
        raise ParameterError(f"--record {record}: cannot write it ({error.strerror or error})") \
            from None
    if not existed:
        path.unlink(missing_ok=True)


DOMAIN_ID_RANGE = (0, 232)
"""The ROS_DOMAIN_IDs --domain-id takes: those whose DDS ports fit on Linux (ROS 2 documentation,
"The ROS_DOMAIN_ID"; 0-101 are the safe choice)."""


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(pliobot-run's own arguments, `--ros-args ...` for the nodes, from that flag on)."""
    argv = list(argv)
    if "--ros-args" not in argv:
        return argv, []
    at = argv.index("--ros-args")
    return argv[:at], argv[at:]


def check_ros_args(ros_args: Sequence[str]) -> None:
    """ParameterError of one line if rcl refuses `ros_args` (parsed by an rclpy init that starts
    no node)."""
    if not ros_args:
        return
    probe = Context()
    try:
        with quiet_fds((2,)):       # rcl logs its own multi-line complaint; ours is one line
            rclpy.init(args=["pliobot-run", *ros_args], context=probe,
                       signal_handler_options=rclpy.SignalHandlerOptions.NO)
    except Exception as error:      # rclpy's RCLError or ValueError, whichever rcl raises
        text = (str(error).strip().splitlines() or [type(error).__name__])[0]
        text = text.removeprefix("failed to initialize rcl: ").split(", at /")[0]
        raise ParameterError(f"--ros-args {' '.join(ros_args[1:])}: refused by rcl ({text})") from None
    finally:
        rclpy.try_shutdown(context=probe)


def main(argv=None) -> int:
    own_args, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="pliobot-run", formatter_class=argparse.RawDescriptionHelpFormatter,
        usage="pliobot-run [-h] SCENARIO [options] [--ros-args ARGS...]",
        description=(
            "Run a scenario end to end: the simulated robot (pliobot-sim), its controller\n"
            "(pliobot-controller) and the scenario's mission (pliobot-mission), with --record the\n"
            "recorder (pliobot-record), in lockstep on one ROS_DOMAIN_ID; then print the run's\n"
            "summary and exit with its status.\n\n"
            "The nodes share this process unless --processes gives each its own. The run prints\n"
            "its ROS_DOMAIN_ID first, for `ros2 topic echo` or Foxglove to join it; --live serves\n"
            "it on a Foxglove WebSocket, --record writes an MCAP file to open in Foxglove."),
        epilog="\n".join([
            "scenarios (config/scenarios/; or the path of a YAML file of your own):",
            textwrap.fill(", ".join(scenario_names()), 96, initial_indent="  ",
                          subsequent_indent="  ", break_on_hyphens=False),
            "", "examples:", "  pliobot-run straight",
            "  pliobot-run square --record out/square.mcap",
            "  pliobot-run path-circle --processes --live", "",
            "--ros-args and what follows go to every node (log levels, remappings, parameters the",
            "run does not set itself).", "",
            "exit statuses (where several apply, the gravest):",
            *(textwrap.fill(f"{code:<4}{name}: {meaning}", 96, initial_indent="  ",
                            subsequent_indent="      ", break_on_hyphens=False)
              for code, (name, meaning)
              in EXIT_STATUSES.items())]))
    parser.add_argument("scenario", help="a name in config/scenarios/ (listed below) or a path "
                        "to a YAML file")
    parser.add_argument("--record", metavar="FILE.mcap", help="record every contract topic, then "
                        "add /tf, /tf_static and the scene to the file")
    parser.add_argument("--processes", action="store_true",
                        help="run each node in a process of its own")
    parser.add_argument("--gui", action="store_true", help="show the pybullet GUI")
    parser.add_argument("--live", metavar="PORT", nargs="?", type=int, const=DEFAULT_PORT,
                        default=None, help="serve the run on a Foxglove WebSocket on localhost "
                        f"(default port {DEFAULT_PORT}; needs the live extra: pip install .[live])")
    parser.add_argument("--domain-id", metavar="N", type=int, default=None,
                        help="the ROS_DOMAIN_ID to run on (default: the environment's, else 0)")
    parser.add_argument("--max-wall-s", metavar="S", type=float, default=3600.0,
                        help="end the run after this much wall time (default 3600)")
    parser.add_argument("--stall-s", metavar="S", type=float, default=30.0,
                        help="end a run that makes no tick for this much wall time, naming the "
                             "node that stopped answering (default 30; the first tick is "
                             f"granted {FIRST_TICK_ALLOWANCE_S:g} s more for discovery)")
    args = parser.parse_args(own_args)
    try:
        scenario = load(args.scenario)
        if args.record:
            check_output_path(args.record)
        if args.gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ParameterError("--gui: there is no display to show pybullet's GUI on "
                                 "(DISPLAY is not set)")
        for name in ("max_wall_s", "stall_s"):
            if not math.isfinite(getattr(args, name)) or getattr(args, name) <= 0:
                raise ParameterError(f"--{name.replace('_', '-')} = {getattr(args, name)!r} "
                                     "must be a positive number of seconds")
        if args.domain_id is not None:
            low, high = DOMAIN_ID_RANGE
            if not low <= args.domain_id <= high:
                raise ParameterError(f"--domain-id = {args.domain_id} must be in {low}..{high}")
            os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
        if args.live is not None and not 0 <= args.live <= 65535:
            raise ParameterError(f"--live = {args.live} must be a TCP port, 0..65535 (0: any free one)")
        check_ros_args(ros_args)
    except (ScenarioError, ParameterError) as error:
        print(f"pliobot-run: {error}", file=sys.stderr)
        return 2
    stop: list[int] = []

    def on_signal(signum, _frame):
        if not stop:
            print(f"pliobot-run: {signal.Signals(signum).name}: stopping every node",
                  file=sys.stderr)
        stop.append(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    progress = Progress()
    try:
        domain = domain_id()
        print(f"pliobot-run: {scenario.name} ({scenario.duration_s:g} s sim time, "
              f"{'one process per node' if args.processes else 'all nodes in one process'}) on "
              f"ROS_DOMAIN_ID {domain} (join it: ROS_DOMAIN_ID={domain} "
              f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')})",
              flush=True)
        if args.processes:
            summary = run_processes(scenario, args.record, args.gui, progress=progress,
                                    max_wall_s=args.max_wall_s, stall_s=args.stall_s, stop=stop,
                                    live_port=args.live, ros_args=ros_args)
        else:
            summary, _ = run_in_process(scenario, args.record, args.gui, progress=progress,
                                        max_wall_s=args.max_wall_s, stall_s=args.stall_s,
                                        stop=stop, live_port=args.live, ros_args=ros_args)
    except DomainInUse as error:
        progress.close()
        print(f"pliobot-run: {error}", file=sys.stderr)
        return DOMAIN_IN_USE_STATUS
    except LiveUnavailable as error:
        progress.close()
        print(f"pliobot-run: --live: {error}", file=sys.stderr)
        return 2
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    progress.close()
    if summary.record and summary.recorded is not None and not summary.record_error:
        try:
            summary.visual = complete_recording(summary.record, scenario)
        except (OSError, ValueError) as error:
            summary.record_error = f"adding /tf and the scene: {error}"
    print(summary.text(), flush=True)
    return summary.status


if __name__ == "__main__":
    sys.exit(main())
