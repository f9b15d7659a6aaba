"""A scenario as the graph's node parameters: `load` it, then `node_parameters` by node name.

    scenario = load("square")                       # config/scenarios/square.yaml, checked
    params = node_parameters(scenario, record="run.mcap")
    write_params_file(params, Path("params.yaml"))  # one --params-file for every node process

The in-process runner gives each node these values as rclpy Parameters (in_process.py); the
processes runner writes them to one ROS parameter file. `scenario_sim_config` is the
SimConfig the sim node builds from the same values.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from pliobot_control.scenario import Scenario, load_scenario
from pliobot_msgs_py.names import (
    CLOCK_TOPIC,
    PER_TICK_TOPIC_NAMES,
    STATE_PUBLISHER,
    YAW_SETPOINT_TOPIC,
)
from pliobot_msgs_py.params import ParameterError
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.config import split_configs

RECORDER_WINDOW_TICKS = 50
"""How far the sim may step ahead of what the recorder holds: half the writers' keep-last depth
(pliobot_msgs_py.ros.contract.TICK_QOS, 100), so a sample is always still held for a recorder that
has not acknowledged it (docs/design.md section 6, recording)."""


RUNNER_PREFIX = "node."
"""The sim's parameters that are the runner's, never a scenario's: lockstep, readiness (the
subscriber counts), the recorder handshake (its window), the duration, the GUI, the timeouts.
They carry the run's guarantees, so a scenario's `sim: {node: ...}` is refused."""


def _sim_overrides_validator(overrides):
    known = sim_defaults()
    runners = sorted(k for k in overrides if k.startswith(RUNNER_PREFIX))
    if runners:
        raise ParameterError(
            f"scenario sim: {', '.join(runners)}: the run's guarantees (lockstep, readiness, the "
            "recorder handshake, the duration) come from the runner, not a scenario; remove "
            "the sim: {node: ...} section (the duration is the scenario's duration_s)"
        )
    unknown = sorted(k for k in overrides if k not in known)
    if unknown:
        hints = []
        for key in unknown:  # a bare field name: say which section it lives in
            near = sorted(k for k in known if k.endswith("." + key) and not k.startswith("node."))
            if near:
                hints.append(
                    f"{key!r} is {' or '.join(repr(k) for k in near)} "
                    f"(write it as sim: {{{near[0].split('.')[0]}: {{{key}: ...}}}})"
                )
        raise ParameterError(
            f"unknown sim parameter(s) {', '.join(unknown)}"
            + (f"; {'; '.join(hints)}" if hints else "")
            + "; sim overrides are sections of config/*.yaml, e.g. "
            "sim: {contact: {static_friction: 0.8}}"
        )
    split_configs({**known, **overrides})


def load(name_or_path) -> Scenario:
    """The scenario `name_or_path` (pliobot_control.scenario), its `sim:` overrides checked
    against the sim node's parameters (an unknown one named, with the section it belongs to)."""
    return load_scenario(name_or_path, validate_sim=_sim_overrides_validator)


def node_parameters(
    scenario: Scenario,
    record: str | None,
    gui: bool = False,
    watchers: int = 0,
    tf: bool = False,
) -> dict[str, dict[str, Any]]:
    """Parameters of each node for this scenario, by node name (flat dotted names); with `tf`,
    the state publisher's too (the run's robot and timing, as the sim's).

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
    controller = _as_parameters(scenario.controller_config(), "controller")
    run = scenario_sim_config(scenario)  # the run's robot: the files with the scenario's sim:
    timing = _as_parameters(run.timing, "timing")
    return {
        "pliobot_sim": {
            **{k: v for k, v in scenario.sim.items() if not k.startswith(RUNNER_PREFIX)},
            "node.duration_s": scenario.duration_s,
            "node.min_state_subscribers": 1 + (1 if record else 0) + watchers,
            "node.min_clock_subscribers": clock_readers,
            "node.gui": gui,
            "node.recorder_window_ticks": RECORDER_WINDOW_TICKS if record else 0,
            **timing,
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
            **_as_parameters(mission.guidance_config(), "guidance"),
            **controller,
            # one robot: the run's legs, piezo and timing reach the controller's kinematics, its
            # amplitude limit and its period as they reach the sim (the core loop shares them)
            **_as_parameters(run.kinematics.geometry, "leg"),
            **_as_parameters(run.piezo, "piezo"),
            **timing,
        },
        "pliobot_mission": {
            "use_sim_time": True,
            "node.scenario": str(scenario.path),
            "node.min_setpoint_subscribers": 1 + (1 if record else 0) + watchers,
        },
        **(
            {
                "pliobot_recorder": {
                    "use_sim_time": True,
                    **timing,
                    "node.output_path": str(record),
                    "node.scenario_file": str(scenario.path or ""),
                    "node.await_topics": ",".join(
                        name
                        for name in PER_TICK_TOPIC_NAMES
                        if name != CLOCK_TOPIC and (pairs or name != YAW_SETPOINT_TOPIC)
                    ),
                }
            }
            if record
            else {}
        ),
        **(
            {
                STATE_PUBLISHER: {
                    **{k: v for k, v in scenario.sim.items() if not k.startswith("node.")},
                    **timing,
                }
            }
            if tf
            else {}
        ),
    }


def _as_parameters(config, prefix: str) -> dict[str, Any]:
    """A declared config's fields as flat node parameters under `prefix`."""
    return {f"{prefix}.{k}": v for k, v in dataclasses.asdict(config).items()}


def write_params_file(params: dict[str, dict[str, Any]], path: Path) -> Path:
    """`params` (node_parameters) as a ROS parameter file at `path`, nested by dotted name."""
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


def scenario_sim_config(scenario: Scenario):
    """The SimConfig the sim builds for `scenario` (config/ with its `sim:` overrides)."""
    return split_configs({**sim_defaults(), **scenario.sim})[1]
