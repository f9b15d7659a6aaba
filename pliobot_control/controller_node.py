"""`pliobot-controller`: the locomotion controller core as a ROS 2 node.

For each sim tick it takes the stamped odometry (yaw) and actuator states of that tick and,
in yaw mode, the mission's setpoint for that tick, calls the core and publishes the eight
rates stamped with the tick's time. The node never reads a clock to compute a command: time
is the stamp of the state it answers, so a lockstep run is deterministic.

Pairing setpoints with ticks: the mission answers every `/clock` tick with one setpoint
(reliable, in order), so the k-th setpoint received belongs to tick k. The node waits for it
(`node.pair_setpoints`) up to `node.setpoint_timeout_s` of wall time, then uses the latest
and reports; that tick's setpoint, if it still comes, is dropped, so later ticks stay paired
with their own. If states stop arriving for `node.state_timeout_s`, it commands zero rates.
It subscribes to the state only once its rates publisher has `node.min_rates_subscribers`
readers (pliobot_msgs_py.ros.readiness) and, in path mode, a path message has come.
"""

from __future__ import annotations

import dataclasses
import math
import struct
import time
from collections import deque

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from pliobot_msgs_py import contract
from pliobot_msgs_py.convert import array_to_joint_state, joint_state_to_array, time_to_ns
from pliobot_msgs_py.diagnostics import ERROR, WARN, diagnostic
from pliobot_msgs_py.params import declared_in, defaults, from_params, param, specs
from pliobot_msgs_py.mcap_io import cdr_odometry_pose
from pliobot_msgs_py.ros.readiness import when_matched
from pliobot_msgs_py.ros.ros_params import declare_from_defaults, parameter_values, validate_changes_with
from pliobot_msgs_py.ros.node_main import run_node

from pliobot_control.controller import ControllerConfig, LocomotionController
from pliobot_control.dispatch import Measurement, Setpoint, command
from pliobot_control.guidance import GuidanceConfig, PathGuidance
from pliobot_sim.model.kinematics import LegGeometry, LegKinematics

NODE_NAME = "pliobot_controller"
CONTROL_MODES = ("yaw", "open_loop", "path")


@dataclasses.dataclass(frozen=True)
@declared_in("nodes", "node", NODE_NAME)
class ControllerNodeConfig:
    """Node-level parameters (config/nodes.yaml, `pliobot_controller.node`)."""

    mode: str = param("What the node follows: the mission's yaw setpoint, open-loop steps, or a "
                      "path.", choices=CONTROL_MODES)
    left_step_m: float = param("Open loop: the step amplitude of the left legs 3 and 4.", -0.01, 0.01)
    right_step_m: float = param("Open loop: the step amplitude of the right legs 1 and 2.",
                                -0.01, 0.01)
    pair_setpoints: bool = param("Answer each tick with the mission's setpoint of that tick, "
                                 "waiting for it (deterministic).")
    setpoint_timeout_s: float = param("The wall time to wait for a tick's setpoint before using "
                                      "the latest.", 0.0, 3600.0, low_open=True)
    state_timeout_s: float = param("The wall time without a state after which the node commands "
                                   "zero rates.", 0.0, 3600.0, low_open=True)
    initial_yaw_setpoint_rad: float = param("The yaw setpoint used until the mission's first "
                                            "arrives.", -math.pi, math.pi)
    closed_path: bool = param("Path mode: the last waypoint connects back to the first.")
    min_rates_subscribers: int = param("Subscribe to the state once the rates publisher has this "
                                       "many readers (sim, recorder).", 0, 100)


SCHEMAS = ((ControllerConfig, "controller"), (GuidanceConfig, "guidance"), (LegGeometry, "leg"),
           (ControllerNodeConfig, "node"))
"""The node's parameters: each declared class and the prefix of its parameters."""


def default_parameters() -> dict:
    """Every parameter this node declares, with the values of config/*.yaml."""
    return {name: value for cls, prefix in SCHEMAS for name, value in defaults(cls, prefix).items()}


def parameter_specs() -> dict:
    """The declaration (sentence, range) of every parameter this node declares."""
    return {name: spec for cls, prefix in SCHEMAS for name, spec in specs(cls, prefix).items()}


def build_configs(params: dict) -> tuple[ControllerNodeConfig, ControllerConfig, GuidanceConfig]:
    def part(cls, prefix):
        return from_params(cls, {k: v for k, v in params.items() if k.startswith(prefix + ".")},
                           prefix)
    return (part(ControllerNodeConfig, "node"), part(ControllerConfig, "controller"),
            part(GuidanceConfig, "guidance"))


class ControllerNode(Node):
    """Answers each sim tick with the eight actuator rates."""

    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        declare_from_defaults(self, default_parameters(), parameter_specs(), read_only=("node", "leg"))
        params = parameter_values(self)
        self.node_config, controller_config, self.guidance_config = build_configs(params)
        self.leg = LegKinematics.from_config({k: v for k, v in params.items()
                                              if k.startswith("leg.")})
        self.core = LocomotionController(controller_config, self.leg)
        self._pending_config: ControllerConfig | None = None
        validate_changes_with(self, build_configs, self._accept_config)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)

        self._odom: dict[int, object] = {}
        self._states: dict[int, object] = {}
        self._setpoints: deque[float] = deque()
        self._setpoint_latest = self.node_config.initial_yaw_setpoint_rad
        self._setpoints_owed = 0  # setpoints of ticks already answered without them (timeouts)
        self._ticks_answered = 0
        self._last_state_wall = None
        self._waiting_since = None
        self._last_stamp = None
        self.guidance: PathGuidance | None = None
        self.guidance_output = None
        self.rejected = 0

        self._rates_pub = self.create_publisher(contract.ACTUATOR_RATES.msg_type,
                                                contract.ACTUATOR_RATES.name,
                                                contract.ACTUATOR_RATES.qos)
        self._diag_pub = self.create_publisher(contract.DIAGNOSTICS.msg_type,
                                               contract.DIAGNOSTICS.name, contract.DIAGNOSTICS.qos)
        # The sim starts when it sees these state subscriptions, so they wait for the rates'
        # readers (sim, recorder; pliobot_msgs_py.ros.readiness) and, in path mode, for a path
        # message (taken or refused): every run then starts from the same first tick.
        self._waiting_for = {"readers"} | ({"path"} if self.node_config.mode == "path" else set())
        when_matched(self, self._rates_pub, self.node_config.min_rates_subscribers,
                     lambda: self._ready("readers"))
        self.create_subscription(contract.YAW_SETPOINT.msg_type, contract.YAW_SETPOINT.name,
                                 self._on_setpoint, contract.YAW_SETPOINT.qos)
        self.create_subscription(contract.PATH.msg_type, contract.PATH.name, self._on_path,
                                 contract.PATH.qos)
        self.create_timer(0.05, self._on_watchdog, clock=self._wall)

    def _accept_config(self, configs) -> None:
        self._pending_config = configs[1]
        self.guidance_config = configs[2]

    # --- inputs ---------------------------------------------------------------------------
    def _on_odom(self, data: bytes) -> None:
        # Raw: the pose is read from the CDR bytes (mcap_io.cdr_odometry_pose), ~2 us instead of
        # ~33 us to decode the whole Odometry on the lockstep loop's critical path.
        try:
            pose = cdr_odometry_pose(data)
        except (ValueError, struct.error) as error:
            self.rejected += 1
            self._report(WARN, f"refused odometry: {error}")
            return
        self._odom[pose.stamp_ns] = pose
        self._try_answer()

    def _on_state(self, msg) -> None:
        self._states[time_to_ns(msg.header.stamp)] = msg
        self._last_state_wall = time.monotonic()
        self._try_answer()

    def _ready(self, condition: str) -> None:
        if condition not in self._waiting_for:
            return
        self._waiting_for.discard(condition)
        if not self._waiting_for:
            self._subscribe_state()

    def _subscribe_state(self) -> None:
        self.create_subscription(contract.ODOM.msg_type, contract.ODOM.name, self._on_odom,
                                 contract.ODOM.qos, raw=True)
        self.create_subscription(contract.ACTUATOR_STATES.msg_type, contract.ACTUATOR_STATES.name,
                                 self._on_state, contract.ACTUATOR_STATES.qos)

    def _on_setpoint(self, msg) -> None:
        if not math.isfinite(msg.data):
            self.rejected += 1
            self._report(WARN, "refused yaw setpoint: field 'data' is not finite",
                         value=msg.data)
            msg = type(msg)(data=self._setpoint_latest)  # keep the tick pairing intact
        if self._setpoints_owed:  # its tick was answered on timeout with the latest setpoint
            self._setpoints_owed -= 1
            return
        self._setpoints.append(float(msg.data))
        self._try_answer()

    def _on_path(self, msg) -> None:
        """A new path replaces the old one; a bad one is refused and the robot holds."""
        try:
            if msg.header.frame_id != contract.WORLD_FRAME:
                raise ValueError(f"field 'header.frame_id' is {msg.header.frame_id!r}, "
                                 f"expected {contract.WORLD_FRAME!r}")
            for i, pose in enumerate(msg.poses):
                if pose.header.frame_id not in ("", contract.WORLD_FRAME):
                    raise ValueError(f"field 'poses[{i}].header.frame_id' is "
                                     f"{pose.header.frame_id!r}, expected {contract.WORLD_FRAME!r}")
            points = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
            self.guidance = PathGuidance(points, self.guidance_config,
                                         closed=self.node_config.closed_path)
        except ValueError as error:
            self.guidance = None
            self.rejected += 1
            self._report(WARN, f"refused path: {error}; holding")
        self._ready("path")

    # --- the tick -------------------------------------------------------------------------
    def _needs_setpoint(self) -> bool:
        return self.node_config.mode == "yaw" and self.node_config.pair_setpoints

    def _try_answer(self, force: bool = False) -> None:
        while True:
            ready = sorted(set(self._odom) & set(self._states))
            if not ready:
                return
            stamp = ready[0]
            if self._needs_setpoint() and not self._setpoints and not force:
                if self._waiting_since is None:
                    self._waiting_since = time.monotonic()
                return
            self._answer(stamp)
            force = False

    def _answer(self, stamp_ns: int) -> None:
        odom = self._odom.pop(stamp_ns)
        state = self._states.pop(stamp_ns)
        for stale in [s for s in self._odom if s < stamp_ns]:
            del self._odom[stale]
        self._waiting_since = None
        if self._setpoints:
            self._setpoint_latest = self._setpoints.popleft()
        elif self._needs_setpoint():  # answered on timeout: drop that tick's setpoint if it comes
            self._setpoints_owed += 1
        if self._pending_config is not None:
            self._swap_config(self._pending_config)
        try:
            positions = joint_state_to_array(state, "position",
                                             topic=contract.ACTUATOR_STATES.name)
            measurement = Measurement.from_pose(stamp_ns, odom.x, odom.y, odom.orientation,
                                                positions)
        except ValueError as error:  # ContractError, or a quaternion with no yaw
            self.rejected += 1
            self._report(WARN, f"refused state: {error}; commanding zero rates")
            self._publish_rates(stamp_ns, [0.0] * 8)
            return
        try:
            answer = command(self.core, measurement, self._setpoint())
        except ValueError as error:  # e.g. a foot target outside the workspace
            self._report(ERROR, f"controller core refused the tick: {error}; zero rates")
            self._publish_rates(stamp_ns, [0.0] * 8)
            return
        self.guidance_output = answer.guidance
        self._publish_rates(stamp_ns, answer.rates_m_per_s)

    def _setpoint(self) -> Setpoint:
        """The tick's setpoint from the input the node's mode reads: the mission's yaw setpoint
        paired with the tick, the open-loop steps of the node's parameters, or the follower of
        the latest valid path (None until one came: the controller holds the neutral stance)."""
        mode = self.node_config.mode
        if mode == "open_loop":
            return Setpoint.open_loop(self.node_config.left_step_m, self.node_config.right_step_m)
        if mode == "path":
            return Setpoint.path(self.guidance)
        return Setpoint.yaw(self._setpoint_latest)

    def _swap_config(self, config: ControllerConfig) -> None:
        """Apply new gains or steps between ticks, keeping the PID's state."""
        self.core.replace_config(config)
        self._pending_config = None

    def _publish_rates(self, stamp_ns: int, rates) -> None:
        msg = array_to_joint_state(velocity=rates)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        self._rates_pub.publish(msg)
        self._ticks_answered += 1
        self._last_stamp = stamp_ns

    def _on_watchdog(self) -> None:
        now = time.monotonic()
        if self._waiting_since is not None and now - self._waiting_since > \
                self.node_config.setpoint_timeout_s:
            self._report(WARN, "no yaw setpoint for this tick; using the latest",
                         setpoint_rad=self._setpoint_latest)
            self._try_answer(force=True)
        if self._last_state_wall is not None and \
                now - self._last_state_wall > self.node_config.state_timeout_s:
            # Once per silence: the sim may simply have finished its run.
            self._report(WARN, "no state from the sim; commanding zero rates",
                         silent_s=round(now - self._last_state_wall, 3))
            if self._last_stamp is not None:
                self._publish_rates(self._last_stamp, [0.0] * 8)
            self._last_state_wall = None

    def _report(self, level: int, message: str, **values) -> None:
        self.get_logger().warning(message + "".join(f" {k}={v}" for k, v in values.items()))
        self._diag_pub.publish(diagnostic(NODE_NAME, level, message, **values))


def main(args=None):
    run_node(ControllerNode, "pliobot-controller", args)
