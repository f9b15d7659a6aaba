"""`pliobot-sim`: the simulator (pliobot_sim.simulator) as a ROS 2 node, in lockstep with its controller.

Each tick k the node publishes `/clock`, odom, pose, yaw, actuator states and foot contacts
stamped t_k, then waits for the `actuator_rates` command whose header.stamp is t_k, steps the
simulator one control period and publishes tick k+1, so a run's result does not depend on CPU
speed (docs/design.md section 6). `/clock` of t_{k+1} goes out just before the physics step, the
state after it: the mission answers the clock while the simulator computes. A step that diverges
leaves that last clock without a state. If no answer arrives within `node.command_timeout_s` of
wall time, the node holds the actuators still (zero rates) for that tick and says so on
`/diagnostics`; a bad command (NaN, wrong or unknown names) is refused with a diagnostic naming
the field, and the tick runs on the last good command. `node.lockstep: false` runs free at
`node.real_time_factor` times real time with the latest command, for latency studies.
"""

from __future__ import annotations

import time

import numpy as np
from rclpy.node import Node

from pliobot_msgs_py import contract
from pliobot_msgs_py.convert import (
    ContractError, array_to_joint_state, joint_state_to_array, ns_to_time, time_to_ns,
)
from pliobot_msgs_py.diagnostics import ERROR, OK, WARN, diagnostic
from pliobot_msgs_py.ros.ros_params import declare_from_defaults, parameter_values
from pliobot_msgs_py.ros.node_main import run_node
from pliobot_sim.config import NODE_NAME, default_parameters, parameter_specs, split_configs
from pliobot_sim.simulator import SimDivergedError, Simulator

NS_PER_S = 1_000_000_000


class SimNode(Node):
    """Publishes the robot's state every tick and applies the command that answers it."""

    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        # Physics and lockstep settings are fixed for a run: all read-only.
        declare_from_defaults(self, default_parameters(), parameter_specs(), read_only=True)
        self.config, sim_config = split_configs(parameter_values(self))
        self.sim = Simulator(sim_config, gui=self.config.gui)
        self.state = self.sim.reset()
        self.ts_ns = round(self.sim.config.sim.control_period_s * NS_PER_S)
        self._last_good = np.zeros(len(contract.ACTUATOR_NAMES))
        self._make_messages()
        self._pubs = {t.name: self.create_publisher(t.msg_type, t.name, t.qos) for t in (
            contract.CLOCK, contract.ODOM, contract.POSE, contract.YAW,
            contract.ACTUATOR_STATES, contract.FOOT_CONTACTS, contract.DIAGNOSTICS)}
        self.create_subscription(contract.ACTUATOR_RATES.msg_type, contract.ACTUATOR_RATES.name,
                                 self._on_command, contract.ACTUATOR_RATES.qos)
        self.started = False
        self.done = False
        self.failed: str | None = None
        self.on_finish = None  # called once when the run ends (duration reached or diverged)
        self.published_count = {name: 0 for name in self._pubs}
        self.refused_commands = 0
        self.timeouts = 0
        self._latest_rates = np.zeros(len(contract.ACTUATOR_NAMES))
        self._waiting_since = time.monotonic()
        self._wall_start = None
        period = self.sim.config.sim.control_period_s / self.config.real_time_factor
        self._timer = self.create_timer(0.01 if self.config.lockstep else period, self._on_timer)

    # --- lockstep ------------------------------------------------------------------------
    def _peers_ready(self) -> bool:
        return (self.count_subscribers(contract.ACTUATOR_STATES.name)
                >= self.config.min_state_subscribers
                and self.count_subscribers(contract.CLOCK.name) >= self.config.min_clock_subscribers)

    def _on_timer(self) -> None:
        if self.done or self.failed:
            return
        if not self.started:
            if self._peers_ready():
                self.started = True
                self._wall_start = time.monotonic()
                self._publish_clock(self.state.tick)
                self._publish_state()
            return
        if not self.config.lockstep:
            self._advance(self._latest_rates)
            return
        if time.monotonic() - self._waiting_since > self.config.command_timeout_s:
            self.timeouts += 1
            self._report(WARN, "no command for this tick; holding the actuators still",
                         tick=self.state.tick, timeout_s=self.config.command_timeout_s)
            self._advance(np.zeros(len(contract.ACTUATOR_NAMES)))

    def _on_command(self, msg) -> None:
        if self.done or self.failed or not self.started:
            return
        stamp_ns = time_to_ns(msg.header.stamp)
        now_ns = self.state.tick * self.ts_ns
        try:
            rates = joint_state_to_array(msg, "velocity", topic=contract.ACTUATOR_RATES.name)
        except ContractError as error:
            self.refused_commands += 1
            self._report(WARN, f"refused command: {error}", tick=self.state.tick,
                         using="last good command")
            rates = None
        if self.config.lockstep:
            if stamp_ns != now_ns:
                if rates is not None:  # a late answer to an earlier tick: ignore it
                    self._report(WARN, "command stamp does not answer the current tick",
                                 stamp_ns=stamp_ns, expected_ns=now_ns)
                return
            self._advance(self._last_good if rates is None else rates)
        elif rates is not None:
            self._latest_rates = rates

    def _advance(self, rates: np.ndarray) -> None:
        self._last_good = np.asarray(rates, dtype=float).copy()
        self._publish_clock(self.state.tick + 1)
        try:
            self.state = self.sim.step(self._last_good)
        except SimDivergedError as error:
            self.failed = str(error)
            self._report(ERROR, f"simulation diverged: {error}", tick=self.state.tick)
            self._finish()
            return
        if self.config.duration_s and self.state.time_s >= self.config.duration_s - 1e-12:
            self.done = True
        self._publish_state()
        if self.done:
            self._report(OK, "duration reached", tick=self.state.tick,
                         clamped_rates=self.state.clamped_rate_count,
                         refused_commands=self.refused_commands, timeouts=self.timeouts)
            self._finish()

    def _finish(self) -> None:
        if self.on_finish is not None:
            self.on_finish()

    # --- messages --------------------------------------------------------------------------
    def _publish(self, topic, msg) -> None:
        self._pubs[topic.name].publish(msg)
        self.published_count[topic.name] += 1

    def _make_messages(self) -> None:
        """The per-tick messages, built once and refilled every tick (publish serialises them
        at once, so reuse is safe); this keeps message construction off the per-tick path."""
        self._clock_msg = contract.CLOCK.msg_type()
        self._odom_msg = odom = contract.ODOM.msg_type()
        odom.header.frame_id = contract.WORLD_FRAME
        odom.child_frame_id = contract.BASE_FRAME
        self._pose_msg = contract.POSE.msg_type()
        self._pose_msg.header.frame_id = contract.WORLD_FRAME
        self._yaw_msg = contract.YAW.msg_type()
        self._states_msg = array_to_joint_state(np.zeros(8), np.zeros(8), np.zeros(8))
        feet = len(contract.FOOT_NAMES)
        self._feet_msg = array_to_joint_state(np.zeros(feet), None, np.zeros(feet),
                                              names=contract.FOOT_NAMES)

    def _publish_clock(self, tick: int) -> None:
        stamp = self._clock_msg.clock
        stamp.sec, stamp.nanosec = divmod(tick * self.ts_ns, NS_PER_S)
        self._publish(contract.CLOCK, self._clock_msg)

    def _publish_state(self) -> None:
        """Odom, pose, yaw, actuator states and foot contacts of the current tick (its clock went
        out first)."""
        s = self.state
        sec, nanosec = divmod(s.tick * self.ts_ns, NS_PER_S)
        odom, pose, states, feet = self._odom_msg, self._pose_msg, self._states_msg, self._feet_msg
        for stamp in (odom.header.stamp, pose.header.stamp, states.header.stamp, feet.header.stamp):
            stamp.sec, stamp.nanosec = sec, nanosec
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        p.x, p.y, p.z = s.position_m.tolist()
        q.x, q.y, q.z, q.w = s.orientation_xyzw.tolist()
        lin, ang = odom.twist.twist.linear, odom.twist.twist.angular
        lin.x, lin.y, lin.z = s.linear_velocity_m_s.tolist()
        ang.x, ang.y, ang.z = s.angular_velocity_rad_s.tolist()
        self._publish(contract.ODOM, odom)
        states.position = s.actuator_position_m.tolist()
        states.velocity = s.actuator_velocity_m_s.tolist()
        states.effort = s.actuator_force_n.tolist()
        self._publish(contract.ACTUATOR_STATES, states)  # the controller's inputs first
        pose.pose = odom.pose.pose
        self._publish(contract.POSE, pose)
        self._yaw_msg.data = float(s.yaw_rad)
        self._publish(contract.YAW, self._yaw_msg)
        feet.position = s.foot_position_m[:, 2].tolist()
        feet.effort = s.foot_normal_force_n.tolist()
        self._publish(contract.FOOT_CONTACTS, feet)
        self._waiting_since = time.monotonic()

    def _report(self, level: int, message: str, **values) -> None:
        text = message + "".join(f" {k}={v}" for k, v in values.items())
        # One call site per severity: rclpy refuses a call site whose severity changes
        # ("Logger severity cannot be changed between calls"), which ended a run that had
        # warned before its final "duration reached".
        if level == ERROR:
            self.get_logger().error(text)
        elif level == WARN:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)
        self._publish(contract.DIAGNOSTICS, diagnostic(
            NODE_NAME, level, message, ns_to_time(self.state.tick * self.ts_ns), **values))

    def destroy_node(self):
        self.sim.close()
        super().destroy_node()


def main(args=None):
    run_node(SimNode, "pliobot-sim", args)
