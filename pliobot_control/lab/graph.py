"""`pliobot-run SCENARIO [--record FILE.mcap] [--processes] [--gui]`: run a scenario end to end.

By default the four nodes (sim, controller, mission, recorder) share one process and one
`EventsExecutor` (about five times the lockstep rate of `SingleThreadedExecutor` here, see
docs/design.md section 2). With `--processes` each node is its own process, started through
this interpreter by `start_nodes.NodeGraph` from one generated parameter file; this process then
only watches `/clock` and `/diagnostics`, and a node that exits early is named with its status
in the summary. The same node classes serve both. Exit status: 0 when the run completed, 1 when
it failed, 2 for a scenario or parameter error.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import yaml

import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.task import Future

from pliobot_control.controller_node import ControllerNode
from pliobot_control.controller_node import default_parameters as controller_defaults
from pliobot_control.lab.start_nodes import NodeGraph
from pliobot_control.mission_node import MissionNode
from pliobot_control.mission_node import default_parameters as mission_defaults
from pliobot_control.scenario import Scenario, ScenarioError, load_scenario
from pliobot_msgs_py import contract
from pliobot_msgs_py.convert import quaternion_to_yaw
from pliobot_msgs_py.diagnostics import ERROR
from pliobot_msgs_py.mcap_io import cdr_leading_stamp_ns, message_counts
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.recorder_node import RecorderNode
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.config import split_configs
from pliobot_sim.sim_node import SimNode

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

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.nan

    def text(self) -> str:
        x, y, z = self.final_position_m
        lines = [
            f"scenario {self.scenario}: {'completed' if self.completed else 'FAILED'}"
            + ("" if self.completed else f" ({self.reason})"),
            f"  ticks {self.ticks}, sim time {self.sim_time_s:.3f} s, wall time "
            f"{self.wall_time_s:.2f} s, real-time factor {self.real_time_factor:.2f}",
            f"  final position x {x * 100:+.3f} cm, y {y * 100:+.3f} cm, z {z * 1000:.3f} mm; "
            f"yaw {math.degrees(self.final_yaw_rad):+.2f} deg",
        ]
        if self.record:
            lines.append(f"  recording {self.record} " + (
                "(no finished file to count)" if self.recorded is None else
                f"({sum(self.recorded.values())} messages)"))
        return "\n".join(lines)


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

    `watchers`: extra readers of actuator_states the sim must wait for (the --processes
    runner's own watcher, which would otherwise miss a short run's end)."""

    mission = scenario.mission
    control_mode = {"yaw_schedule": "yaw", "yaw_rate": "yaw"}.get(mission.mode, mission.mode)
    pairs = control_mode == "yaw"
    # /clock readers the sim waits for before tick 0 (the mission must see every tick): the
    # mission's own subscription, the time-source subscription of each use_sim_time node
    # (controller, mission, and the recorder if any), and the recorder's own.
    time_sources = 3 if record else 2
    clock_readers = 1 + time_sources + (1 if record else 0)
    controller = {f"controller.{k}": v for k, v in
                  dataclasses.asdict(scenario.controller_config()).items()}
    return {
        "pliobot_sim": {
            "node.duration_s": scenario.duration_s,
            "node.min_state_subscribers": 1 + (1 if record else 0) + watchers,
            "node.min_clock_subscribers": clock_readers,
            "node.gui": gui,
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
            "node.min_rates_subscribers": 1 + (1 if record else 0),
            **{f"guidance.{k}": v for k, v in
               dataclasses.asdict(mission.guidance_config()).items()},
            **controller,
            # the legs are one geometry: a scenario's leg overrides reach the controller's
            # inverse kinematics as well as the sim (the core loop shares the sim's kinematics)
            **{k: v for k, v in scenario.sim.items() if k.startswith("leg.")},
        },
        "pliobot_mission": {"use_sim_time": True, "node.scenario": str(scenario.path),
                            "node.min_setpoint_subscribers": 1 + (1 if record else 0)},
        **({"pliobot_recorder": {"use_sim_time": True, "node.output_path": str(record),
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


def run_in_process(scenario: Scenario, record: str | None = None, gui: bool = False,
                   progress: Callable[[str], None] | None = print,
                   max_wall_s: float = 3600.0, context=None) -> tuple[RunSummary, dict]:
    """All nodes in this process on one EventsExecutor; returns the summary and the nodes."""

    own_context = context is None
    if own_context:
        context = Context()
        rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    params = node_parameters(scenario, record, gui)
    defaults = {"pliobot_sim": sim_defaults(), "pliobot_controller": controller_defaults(),
                "pliobot_mission": mission_defaults()}
    nodes: dict[str, Any] = {}
    executor = EventsExecutor(context=context)
    try:
        classes = {"pliobot_recorder": RecorderNode, "pliobot_controller": ControllerNode,
                   "pliobot_mission": MissionNode, "pliobot_sim": SimNode}
        for name, cls in classes.items():  # the sim last: it starts once its readers match
            if name in params:
                nodes[name] = cls(context=context, parameter_overrides=_typed(
                    defaults.get(name, {}), params[name]))
                executor.add_node(nodes[name])
        sim = nodes["pliobot_sim"]
        finished = Future(executor=executor)
        sim.on_finish = lambda: finished.set_result(True)
        start = time.monotonic()
        next_report = 0.1
        while not (sim.done or sim.failed) and time.monotonic() - start < max_wall_s:
            # The executor's own loop until the sim finishes: no Python loop per callback.
            executor.spin_until_future_complete(finished, timeout_sec=0.25)
            fraction = sim.state.time_s / scenario.duration_s
            if progress and fraction >= next_report:
                progress(f"  {scenario.name}: sim time {sim.state.time_s:6.2f} / "
                         f"{scenario.duration_s:.2f} s")
                while next_report <= fraction:
                    next_report += 0.1
        wall = time.monotonic() - start
        recorder = nodes.get("pliobot_recorder")
        if recorder is not None:  # let the last tick's messages reach the recorder
            drain_until = time.monotonic() + 5.0
            while time.monotonic() < drain_until and any(
                    recorder.writer.message_count.get(t, 0) < n
                    for t, n in sim.published_count.items()):
                executor.spin_once(timeout_sec=0.02)
            for _ in range(20):
                executor.spin_once(timeout_sec=0.005)
        s = sim.state
        completed = sim.done and not sim.failed
        reason = "ok" if completed else (sim.failed or f"wall-time limit {max_wall_s} s reached")
        summary = RunSummary(
            scenario=scenario.name, completed=completed, reason=reason, ticks=s.tick,
            sim_time_s=s.time_s, wall_time_s=wall,
            final_position_m=tuple(float(v) for v in s.position_m), final_yaw_rad=float(s.yaw_rad),
            record=str(record) if record else None, published=dict(sim.published_count),
            recorded=recorder.message_count if recorder is not None else {})
        return summary, nodes
    finally:
        executor.shutdown()
        for node in nodes.values():
            node.destroy_node()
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


def run_processes(scenario: Scenario, record: str | None = None, gui: bool = False,
                  progress: Callable[[str], None] | None = print,
                  max_wall_s: float = 3600.0) -> RunSummary:
    """Each node its own process (start_nodes.NodeGraph); this process watches and summarises."""

    workdir = Path(tempfile.mkdtemp(prefix="pliobot-run-"))
    params_file = write_params_file(node_parameters(scenario, record, gui, watchers=1),
                                    workdir / "params.yaml")
    context = Context()
    rclpy.init(context=context, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    watcher = rclpy.create_node("pliobot_run_watcher", context=context)
    seen = {"t_ns": 0, "odom": None, "done": False, "failed": None, "ticks": 0}
    duration_ns = round(scenario.duration_s * 1e9)

    def on_odom(data: bytes):
        # Raw (serialised) messages: this process shares the two cores with the nodes, so it
        # reads the stamp from the CDR bytes and decodes only the last odometry, at the end.
        if seen["odom"] is None:  # wall time counts from the first tick, not process start-up
            seen["first_wall"] = time.monotonic()
        seen["odom"] = data
        seen["t_ns"] = cdr_leading_stamp_ns(data)
        seen["ticks"] += 1
        if seen["t_ns"] >= duration_ns:  # the sim's final state: done even if its
            seen["done"] = True          # "duration reached" diagnostic was missed

    def on_diag(msg):
        for status in msg.status:
            level = status.level[0] if isinstance(status.level, bytes) else status.level
            if status.name == "pliobot_sim" and status.message == "duration reached":
                seen["done"] = True
            elif status.name == "pliobot_sim" and level == ERROR:
                seen["failed"] = status.message

    watcher.create_subscription(contract.ODOM.msg_type, contract.ODOM.name, on_odom,
                                contract.ODOM.qos, raw=True)
    # Counted by the sim before it starts (node_parameters(watchers=1)), so no tick is missed.
    watcher.create_subscription(contract.ACTUATOR_STATES.msg_type, contract.ACTUATOR_STATES.name,
                                lambda _: None, contract.ACTUATOR_STATES.qos, raw=True)
    watcher.create_subscription(contract.DIAGNOSTICS.msg_type, contract.DIAGNOSTICS.name, on_diag,
                                contract.DIAGNOSTICS.qos)
    executor = EventsExecutor(context=context)
    executor.add_node(watcher)
    graph = NodeGraph.from_params(params_file, record=bool(record), env=dict(os.environ))
    start = time.monotonic()
    next_report = 0.1
    try:
        graph.start()
        while not (seen["done"] or seen["failed"]) and time.monotonic() - start < max_wall_s:
            executor.spin_once(timeout_sec=0.05)
            ended = graph.failure()
            if ended:
                seen["failed"] = seen["failed"] or ended
                break
            fraction = seen["t_ns"] * 1e-9 / scenario.duration_s
            if progress and fraction >= next_report:
                progress(f"  {scenario.name}: sim time {seen['t_ns'] * 1e-9:6.2f} / "
                         f"{scenario.duration_s:.2f} s")
                while next_report <= fraction:
                    next_report += 0.1
        wall = time.monotonic() - seen.get("first_wall", start)
        drain_until = time.monotonic() + 1.0
        while time.monotonic() < drain_until:
            executor.spin_once(timeout_sec=0.05)
    finally:
        graph.stop(timeout_s=30.0)
        executor.shutdown()
        watcher.destroy_node()
        rclpy.try_shutdown(context=context)
        shutil.rmtree(workdir, ignore_errors=True)
    odom = deserialize_message(seen["odom"], contract.ODOM.msg_type) if seen["odom"] else None
    position = (odom.pose.pose.position.x, odom.pose.pose.position.y,
                odom.pose.pose.position.z) if odom else (math.nan,) * 3
    yaw = quaternion_to_yaw(odom.pose.pose.orientation) if odom else math.nan
    completed = bool(seen["done"]) and not seen["failed"]
    return RunSummary(scenario=scenario.name, completed=completed,
                      reason="ok" if completed else (seen["failed"] or "wall-time limit"),
                      ticks=round(seen["t_ns"] / 1e6), sim_time_s=seen["t_ns"] * 1e-9,
                      wall_time_s=wall, final_position_m=position, final_yaw_rad=yaw,
                      record=str(record) if record else None, published={},
                      recorded=_file_counts(record, message_counts))


def _file_counts(record, message_counts) -> dict | None:
    """What the recording holds, when the recorder ran in its own process: its file's counts,
    {} without a recording, None (count unknown) if the file is missing or unfinished."""
    if not record:
        return {}
    try:
        return message_counts(record)
    except (OSError, ValueError):
        return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="pliobot-run", description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="a name in config/scenarios/ or a path to a YAML file")
    parser.add_argument("--record", metavar="FILE.mcap", help="record every contract topic")
    parser.add_argument("--processes", action="store_true", help="each node its own process")
    parser.add_argument("--gui", action="store_true", help="show the pybullet GUI")
    parser.add_argument("--max-wall-s", type=float, default=3600.0)
    args = parser.parse_args(argv)
    try:
        scenario = load(args.scenario)
    except (ScenarioError, ParameterError) as error:
        print(f"pliobot-run: {error}", file=sys.stderr)
        return 2
    print(f"pliobot-run: {scenario.name} ({scenario.duration_s:g} s sim time, "
          f"{'one process per node' if args.processes else 'all nodes in one process'})")
    if args.processes:
        summary = run_processes(scenario, args.record, args.gui, max_wall_s=args.max_wall_s)
    else:
        summary, _ = run_in_process(scenario, args.record, args.gui, max_wall_s=args.max_wall_s)
    print(summary.text())
    return 0 if summary.completed else 1


if __name__ == "__main__":
    sys.exit(main())
