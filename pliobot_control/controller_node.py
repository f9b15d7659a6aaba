"""`pliobot-controller`: the locomotion controller core as a ROS 2 node.

For each sim tick it takes the stamped odometry (yaw) and actuator states of that tick and,
in yaw mode, the mission's setpoint for that tick, calls the core and publishes the eight
rates stamped with the tick's time. The node never reads a clock to compute a command: time
is the stamp of the state it answers, so a lockstep run is deterministic.

Pairing by stamp (docs/design.md section 6): the state of tick k (odometry and actuator states
stamped t_k) is answered with the setpoint stamped t_k (`node.pair_setpoints`), never with
another; the node waits for it as long as it takes and reports a wait longer than
`node.setpoint_timeout_s` of wall time (a timeout, counted), but no wall time ever stands in
for a setpoint. An input whose stamp is off the tick grid, was already answered (stale), is
taken twice (duplicate) or lies more than `WINDOW_TICKS` ahead (future), or whose content is
malformed (refused), changes nothing: it is counted (`tally`, pliobot_msgs_py.ros.diagnostics) and
the first of each kind is reported on `/diagnostics`. A silence of the states for
`node.state_timeout_s` is reported once (the sim may simply have finished). It subscribes to the
state only once its rates publisher has `node.min_rates_subscribers` readers
(pliobot_msgs_py.ros.readiness) and, in path mode, a path message has come.

Per tick it reads its inputs from their CDR bytes, in the sim's and the mission's own layouts
with one unpack each (pliobot_msgs_py.graph_cdr; any other layout the contract allows through
pliobot_msgs_py.cdr's general readers), and sends the rates in the graph's own layout. Its
parameters and the configs built from them are pliobot_control.controller_params'.
"""

from __future__ import annotations

import struct
import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.serialization import deserialize_message

from pliobot_control.controller import ControllerConfig, LocomotionController
from pliobot_control.controller_params import (
    NODE_NAME,
    ROBOT_PREFIXES,
    build_configs,
    default_parameters,
    parameter_specs,
    robot_configs,
)
from pliobot_control.dispatch import Measurement, Setpoint, command
from pliobot_control.guidance import PathGuidance
from pliobot_control.stamp_join import ODOM, SETPOINT, STATE, StampJoin
from pliobot_msgs_py import graph_cdr
from pliobot_msgs_py.cdr import (
    all_finite,
    cdr_joint_state,
    cdr_odometry_pose,
    cdr_path_pose_count,
    cdr_vector3_stamped,
)
from pliobot_msgs_py.limits import MAX_PATH_POSES
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import (
    ContractError,
    checked_yaw_setpoint,
    joint_state_to_array,
    yaw_setpoint_from_message,
)
from pliobot_msgs_py.ros.diagnostics import ERROR, OK, WARN
from pliobot_msgs_py.ros.graph_node import GraphNode
from pliobot_msgs_py.ros.node_main import NodeHelp, destroyed_if_init_fails, run_node
from pliobot_msgs_py.ros.readiness import when_matched
from pliobot_msgs_py.ros.ros_params import (
    declare_from_defaults,
    parameter_values,
    validate_changes_with,
)
from pliobot_msgs_py.ros.senders import raw_publish
from pliobot_msgs_py.ros.sim_time import StampClock
from pliobot_msgs_py.units import NS_PER_S

WINDOW_TICKS = contract.TICK_QOS.depth
"""How far ahead of the last tick answered an input may be stamped (ticks); beyond is `future`.
As deep as the topics' queues: more pending inputs than that cannot be held anyway."""


@destroyed_if_init_fails
class ControllerNode(GraphNode):
    """Answers each sim tick with the eight actuator rates."""

    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        declare_from_defaults(
            self, default_parameters(), parameter_specs(), read_only=("node",) + ROBOT_PREFIXES
        )
        params = parameter_values(self)
        self.node_config, controller_config, self.guidance_config = build_configs(params)
        self.leg, self.plant = robot_configs(params)
        self.core = LocomotionController(controller_config, self.leg, self.plant)
        self._pending_config: ControllerConfig | None = None
        validate_changes_with(self, build_configs, self._accept_config)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.sim_time = StampClock(self)  # the node's clock: the stamps of its sim's odometry
        self.ts_ns = round(self.plant.control_period_s * NS_PER_S)

        # Inputs waiting for their tick, by stamp (ns); each bounded by WINDOW_TICKS.
        self.join = StampJoin(self.ts_ns, WINDOW_TICKS, paired=self._needs_setpoint())
        self._setpoint_latest = (-1, self.node_config.initial_yaw_setpoint_rad)  # unpaired mode
        self._ticks_answered = 0
        self._last_state_wall = None
        self._waiting = None  # [stamp, since, reported] while a tick awaits its setpoint
        self.guidance: PathGuidance | None = None
        self.guidance_output = None
        self._inputs = {}  # topic name -> its IdentifiedSubscription

        self._rates_pub = self.create_publisher(
            contract.ACTUATOR_RATES.msg_type,
            contract.ACTUATOR_RATES.name,
            contract.ACTUATOR_RATES.qos,
        )
        self._send_rates = raw_publish(self._rates_pub)
        # The sim starts when it sees these state subscriptions, so they wait for the rates'
        # readers (sim, recorder; pliobot_msgs_py.ros.readiness) and, in path mode, for a path
        # message (taken or refused): every run then starts from the same first tick.
        self._waiting_for = {"readers"} | ({"path"} if self.node_config.mode == "path" else set())
        self.get_logger().info(
            f"waiting for {self.node_config.min_rates_subscribers} reader(s) of "
            f"{contract.ACTUATOR_RATES.name} ({contract.GRAPH_NODES['sim']}, "
            f"{contract.GRAPH_NODES['recorder']} if recording)"
            + (
                f" and the {contract.PATH.name} of {contract.GRAPH_NODES['mission']}"
                if "path" in self._waiting_for
                else ""
            )
            + f", then the state of {contract.GRAPH_NODES['sim']}"
        )
        self._running_logged = False
        when_matched(
            self,
            self._rates_pub,
            self.node_config.min_rates_subscribers,
            lambda: self._ready("readers"),
        )
        self._subscribe(contract.YAW_SETPOINT, self._on_setpoint_data)
        self._subscribe(contract.PATH, self._on_path_data)
        self.create_timer(0.05, self._on_watchdog, clock=self._wall)

    def _subscribe(self, topic, on_own) -> None:
        """An input from the graph's own publisher of `topic` (pliobot_msgs_py.ros.senders):
        any other publisher's messages are counted as foreign and never read."""
        self._inputs[topic.name] = self.subscribe_own(topic, on_own)

    @property
    def rejected(self) -> int:
        """Inputs refused for their content (malformed, out of range)."""
        return self.tally["refused"]

    def _accept_config(self, configs) -> None:
        self._pending_config = configs[1]
        self.guidance_config = configs[2]

    # --- inputs ---------------------------------------------------------------------------
    def _fault(self, kind: str, topic: str, detail: str, source: str = "") -> None:
        """Count an input that changes nothing; the first of its kind is reported at once."""
        self.count_fault(kind, topic, f"{kind} {topic}: {detail}", source)

    def _on_odom(self, data: bytes) -> None:
        # Raw: the pose is read from the CDR bytes (cdr.cdr_odometry_pose), ~2 us instead of
        # ~33 us to decode the whole Odometry on the lockstep loop's critical path.
        try:
            pose = cdr_odometry_pose(data)
        except (ValueError, struct.error) as error:
            self._fault("refused", contract.ODOM.name, f"unreadable odometry ({error})")
            return
        fault = self.join.offer(ODOM, pose.stamp_ns, pose)
        if fault:
            self._fault(fault, contract.ODOM.name, f"stamp {pose.stamp_ns} ns")
            return
        self.sim_time.advance(pose.stamp_ns)
        self._try_answer()

    def _on_state_data(self, data: bytes) -> None:
        """Read from its CDR bytes, as the odometry is: the sim's own layout in one unpack
        (pliobot_msgs_py.cdr), kept as the positions in ACTUATOR_NAMES order once they are
        finite; any other layout through cdr.cdr_joint_state, checked when answered."""
        fixed = graph_cdr.ACTUATOR_STATES.read(data)
        if fixed is not None:
            positions = fixed[1][: len(contract.ACTUATOR_NAMES)]
            if all_finite(positions):
                self._on_state(np.array(positions), fixed[0])
                return
        try:
            msg = cdr_joint_state(data)
        except (ValueError, struct.error) as error:
            self._fault("refused", contract.ACTUATOR_STATES.name, f"unreadable ({error})")
            return
        self._on_state(msg, msg.stamp_ns)

    def _on_state(self, msg, stamp_ns: int) -> None:
        """The state stamped `stamp_ns`: a JointState (or its view), or its positions already
        read and checked (an array)."""
        fault = self.join.offer(STATE, stamp_ns, msg)
        if fault:
            self._fault(fault, contract.ACTUATOR_STATES.name, f"stamp {stamp_ns} ns")
            return
        self._last_state_wall = time.monotonic()
        if not self._running_logged:
            self._running_logged = True
            self.freeze_parameters()
            self.get_logger().info(
                f"running: first state from {contract.GRAPH_NODES['sim']} "
                f"(t = {stamp_ns * 1e-9:.3f} s)"
            )
        self._try_answer()

    def _ready(self, condition: str) -> None:
        if condition not in self._waiting_for:
            return
        self._waiting_for.discard(condition)
        if not self._waiting_for:
            self._subscribe_state()

    def _subscribe_state(self) -> None:
        self._subscribe(contract.ODOM, self._on_odom)
        self._subscribe(contract.ACTUATOR_STATES, self._on_state_data)

    def _on_setpoint_data(self, data: bytes) -> None:
        topic = contract.YAW_SETPOINT.name
        fixed = graph_cdr.YAW_SETPOINT.read(data)
        try:
            if fixed is not None:  # the mission's layout: frame `world`
                stamp_ns, yaw = checked_yaw_setpoint(
                    fixed[0], contract.WORLD_FRAME, *fixed[1:], topic=topic
                )
            else:
                stamp_ns, yaw = checked_yaw_setpoint(*cdr_vector3_stamped(data), topic=topic)
        except (ValueError, struct.error) as error:  # ContractError, or unreadable bytes
            self._fault("refused", topic, str(error).removeprefix(f"{topic}: "))
            return
        self._take_setpoint(stamp_ns, yaw)

    def _on_setpoint(self, msg) -> None:
        """A decoded setpoint message (tests, tools); the node reads the bytes."""
        topic = contract.YAW_SETPOINT.name
        try:
            stamp_ns, yaw = yaw_setpoint_from_message(msg, topic)
        except ContractError as error:
            self._fault("refused", topic, str(error).removeprefix(f"{topic}: "))
            return
        self._take_setpoint(stamp_ns, yaw)

    def _take_setpoint(self, stamp_ns: int, yaw: float) -> None:
        topic = contract.YAW_SETPOINT.name
        if not self._needs_setpoint():  # unpaired: the latest by stamp
            if stamp_ns > self._setpoint_latest[0]:
                self._setpoint_latest = (stamp_ns, yaw)
            return
        fault = self.join.offer(SETPOINT, stamp_ns, yaw)
        if fault:
            self._fault(fault, topic, f"stamp {stamp_ns} ns")
            return
        self._try_answer()

    def _on_path_data(self, data: bytes) -> None:
        """A path longer than MAX_PATH_POSES is refused from its length alone, undecoded."""
        try:
            count = cdr_path_pose_count(data)
        except (ValueError, struct.error) as error:
            self._refuse_path(f"unreadable ({error})")
            return
        if count > MAX_PATH_POSES:
            self._refuse_path(f"{count} poses, more than the {MAX_PATH_POSES} a path may have")
            return
        self._on_path(deserialize_message(data, contract.PATH.msg_type))

    def _refuse_path(self, reason: str) -> None:
        """A bad path changes nothing: the last good one (if any) is still followed."""
        self.tally.add("refused", contract.PATH.name)
        kept = "keeping the last good path" if self.guidance is not None else "no path yet: holding"
        self.report(WARN, f"refused path: {reason}; {kept}")
        self._ready("path")

    def _on_path(self, msg) -> None:
        """A new valid path replaces the old one; a bad one is refused and the last good one
        kept (none yet: the robot holds)."""
        try:
            if msg.header.frame_id != contract.WORLD_FRAME:
                raise ValueError(
                    f"field 'header.frame_id' is {msg.header.frame_id!r}, "
                    f"expected {contract.WORLD_FRAME!r}"
                )
            for i, pose in enumerate(msg.poses):
                if pose.header.frame_id not in ("", contract.WORLD_FRAME):
                    raise ValueError(
                        f"field 'poses[{i}].header.frame_id' is "
                        f"{pose.header.frame_id!r}, expected {contract.WORLD_FRAME!r}"
                    )
            points = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
            guidance = PathGuidance(
                points, self.guidance_config, closed=self.node_config.closed_path
            )
        except ValueError as error:
            self._refuse_path(str(error))
            return
        self.guidance = guidance
        self._ready("path")

    # --- the tick -------------------------------------------------------------------------
    def _needs_setpoint(self) -> bool:
        return self.node_config.mode == "yaw" and self.node_config.pair_setpoints

    def _try_answer(self) -> None:
        """Answer every tick whose inputs are all in (pliobot_control.stamp_join), earliest
        first; then note since when a measured tick waits for its setpoint."""
        while (tick := self.join.pop_ready()) is not None:
            setpoint = (
                Setpoint.yaw(tick.setpoint, tick.stamp_ns) if self.join.paired else self._setpoint()
            )
            self._answer(tick.stamp_ns, tick.odom, tick.state, setpoint, tick.dropped)
        stamp = self.join.awaiting_setpoint()
        if stamp is not None and (self._waiting is None or self._waiting[0] != stamp):
            self._waiting = [stamp, time.monotonic(), False]

    def _answer(self, stamp_ns: int, odom, state, setpoint: Setpoint, dropped: int) -> None:
        if self._waiting is not None:
            if self._waiting[2]:
                self.report(
                    OK,
                    "the yaw setpoint of the tick came; answered",
                    stamp_ns=stamp_ns,
                    waited_s=round(time.monotonic() - self._waiting[1], 3),
                )
            self._waiting = None
        if dropped:  # older inputs: never used
            self.tally.add("stale", "pending inputs", n=dropped)
        if self._pending_config is not None:
            self._swap_config(self._pending_config)
        try:
            positions = (
                state
                if isinstance(state, np.ndarray)
                else joint_state_to_array(state, "position", topic=contract.ACTUATOR_STATES.name)
            )
            measurement = Measurement.from_pose(
                stamp_ns, odom.x, odom.y, odom.orientation, positions
            )
        except ValueError as error:  # ContractError, or a quaternion with no yaw
            self._fault("refused", contract.ACTUATOR_STATES.name, f"state of the tick: {error}")
            return
        try:
            answer = command(self.core, measurement, setpoint)
        except ValueError as error:  # e.g. a foot target outside the workspace
            self.tally.add("refused", "controller core")
            self.report(ERROR, f"controller core refused the tick: {error}; zero rates")
            self._publish_rates(stamp_ns, [0.0] * 8)
            return
        self.guidance_output = answer.guidance
        self._publish_rates(stamp_ns, answer.rates_m_per_s)

    def _setpoint(self) -> Setpoint:
        """The tick's setpoint where it is not paired by stamp: the open-loop steps of the node's
        parameters, the follower of the latest valid path (None until one came: the controller
        holds the neutral stance), or the latest yaw setpoint (unpaired)."""
        mode = self.node_config.mode
        if mode == "open_loop":
            return Setpoint.open_loop(self.node_config.left_step_m, self.node_config.right_step_m)
        if mode == "path":
            return Setpoint.path(self.guidance)
        return Setpoint.yaw(self._setpoint_latest[1])

    def _swap_config(self, config: ControllerConfig) -> None:
        """Apply new gains or steps between ticks, keeping the PID's state."""
        self.core.replace_config(config)
        self._pending_config = None

    def _publish_rates(self, stamp_ns: int, rates) -> None:
        """The eight rates (ACTUATOR_NAMES order) stamped `stamp_ns`, as CDR bytes."""
        values = rates.tolist() if isinstance(rates, np.ndarray) else [float(v) for v in rates]
        self._send_rates(graph_cdr.ACTUATOR_RATES.encode(stamp_ns, values))
        self._ticks_answered += 1

    def _on_watchdog(self) -> None:
        now = time.monotonic()
        waiting = self._waiting
        if (
            waiting is not None
            and not waiting[2]
            and now - waiting[1] > self.node_config.setpoint_timeout_s
        ):
            waiting[2] = True
            self.tally.add("timeouts", contract.YAW_SETPOINT.name)
            self.report(
                WARN,
                f"waiting for the yaw setpoint of the tick from {contract.GRAPH_NODES['mission']}",
                stamp_ns=waiting[0],
                waited_s=round(now - waiting[1], 3),
            )
        if (
            self._last_state_wall is not None
            and now - self._last_state_wall > self.node_config.state_timeout_s
        ):
            # Once per silence, not a fault: the sim may simply have finished its run.
            self.get_logger().info(f"no state from the sim for {now - self._last_state_wall:.3f} s")
            self._last_state_wall = None


DESCRIPTION = """\
The locomotion controller: the paper's gait, foot trajectory and yaw PID, turning the robot's state
into the rates of its eight piezo actuators.

It answers each tick's odometry and actuator states from the sim with the rates for that tick,
stamped with the tick's sim time: in yaw mode (node.mode) steering to the mission's yaw setpoint
of the same tick, in path mode following the mission's waypoints, in open_loop mode stepping with
node.left_step_m and node.right_step_m. It never reads a clock, so a lockstep run is
deterministic. An input that is malformed, mistimed or sent by a node outside the graph is
ignored, counted and reported on /diagnostics. The controller.* and guidance.* parameters can
change while it runs; the others are fixed at start-up.

pliobot-run SCENARIO starts it with the sim, the mission and the recorder. By hand:
  pliobot-controller --ros-args -p node.mode:=open_loop -p node.left_step_m:=0.002
  ros2 param set /pliobot_controller controller.kp_m_per_deg 0.0002   # before tick 0 only
Parameters are read-only once tick 0 has run: a later set is refused with the reason."""
"""What `pliobot-controller --help` says the node does (help_text adds topics and parameters)."""


def main(args=None):
    run_node(
        ControllerNode,
        "pliobot-controller",
        NodeHelp(DESCRIPTION, "controller", parameter_specs, default_parameters),
        args,
    )
