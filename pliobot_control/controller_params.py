"""The controller node's parameters: what it declares, and the configs it builds from them.

    params = {**default_parameters(), **overrides}        # flat `prefix.field` names
    node, controller, guidance = build_configs(params)    # checked against the run's timing
    leg, plant = robot_configs(params)                    # the sim's legs, stroke and period

`SCHEMAS` lists each declared class with the prefix of its parameters (config/*.yaml holds their
values); the robot's (`leg.*`, `piezo.*`, `timing.*`, `ROBOT_PREFIXES`) are the sim's, which the
runner sets from the same run. Pure: no rclpy, so the lab builds a run's parameters without
loading ROS; pliobot_control.controller_node declares them on the node.
"""

from __future__ import annotations

import dataclasses
import math

from pliobot_control.controller import ControllerConfig, PlantLimits
from pliobot_control.guidance import GuidanceConfig
from pliobot_msgs_py.params import declared_in, defaults, from_params, param, specs
from pliobot_msgs_py.timing import TimingParams
from pliobot_sim.model.kinematics import LegGeometry, LegKinematics, stroke_limit_of
from pliobot_sim.model.piezo import PiezoParams

NODE_NAME = "pliobot_controller"
CONTROL_MODES = ("yaw", "open_loop", "path")


@dataclasses.dataclass(frozen=True)
@declared_in("nodes", "node", NODE_NAME)
class ControllerNodeConfig:
    """Node-level parameters (config/nodes.yaml, `pliobot_controller.node`)."""

    mode: str = param(
        "What the node follows: the mission's yaw setpoint, open-loop steps, or a path.",
        choices=CONTROL_MODES,
    )
    left_step_m: float = param(
        "Open loop: the step amplitude of the left legs 3 and 4.", -0.01, 0.01
    )
    right_step_m: float = param(
        "Open loop: the step amplitude of the right legs 1 and 2.", -0.01, 0.01
    )
    pair_setpoints: bool = param(
        "Answer each tick with the mission's setpoint stamped for that "
        "tick, waiting for it (deterministic); off: the latest."
    )
    setpoint_timeout_s: float = param(
        "The wall time a tick may wait for its setpoint before the "
        "wait is reported (it still waits).",
        0.0,
        3600.0,
        low_open=True,
    )
    state_timeout_s: float = param(
        "The wall time without a state after which the silence is reported.",
        0.0,
        3600.0,
        low_open=True,
    )
    initial_yaw_setpoint_rad: float = param(
        "Unpaired: the yaw setpoint used until the mission's first arrives.", -math.pi, math.pi
    )
    closed_path: bool = param("Path mode: the last waypoint connects back to the first.")
    min_rates_subscribers: int = param(
        "Subscribe to the state once the rates publisher has this many readers (sim, recorder).",
        0,
        100,
    )


SCHEMAS = (
    (ControllerConfig, "controller"),
    (GuidanceConfig, "guidance"),
    (LegGeometry, "leg"),
    (PiezoParams, "piezo"),
    (TimingParams, "timing"),
    (ControllerNodeConfig, "node"),
)
"""The node's parameters: each declared class and the prefix of its parameters. The robot's
(`leg.*`, `piezo.*`, `timing.*`) are the sim's, which the runner sets from the same run: the
legs' kinematics, the amplitude limit (a share of the piezo's free stroke) and the control
period follow from them."""

ROBOT_PREFIXES = ("leg", "piezo", "timing")
"""The robot's parameters, read-only: fixed for the run, as in the sim."""


def default_parameters() -> dict:
    """Every parameter this node declares, with the values of config/*.yaml."""
    return {name: value for cls, prefix in SCHEMAS for name, value in defaults(cls, prefix).items()}


def parameter_specs() -> dict:
    """The declaration (sentence, range) of every parameter this node declares."""
    return {name: spec for cls, prefix in SCHEMAS for name, spec in specs(cls, prefix).items()}


def _part(params: dict, cls, prefix: str):
    return from_params(cls, {k: v for k, v in params.items() if k.startswith(prefix + ".")}, prefix)


def robot_configs(params: dict) -> tuple[LegKinematics, PlantLimits]:
    """The legs' kinematics and the plant's limits from the node's `leg.*`, `piezo.*` and
    `timing.*` parameters (the run's, as the sim has them)."""
    piezo_params = _part(params, PiezoParams, "piezo")
    leg = LegKinematics(_part(params, LegGeometry, "leg"), stroke_limit_of(piezo_params))
    return leg, PlantLimits.of(_part(params, TimingParams, "timing"), piezo_params)


def build_configs(params: dict) -> tuple[ControllerNodeConfig, ControllerConfig, GuidanceConfig]:
    """The node's, the controller's and the guidance's configs from flat parameters, checked
    (the gait frequency against the control period of `timing.*`)."""
    controller = _part(params, ControllerConfig, "controller")
    controller.check_frequency(_part(params, TimingParams, "timing").control_period_s)
    return (
        _part(params, ControllerNodeConfig, "node"),
        controller,
        _part(params, GuidanceConfig, "guidance"),
    )
