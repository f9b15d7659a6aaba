"""`pliobot-sim`: the simulator (pliobot_sim.simulator) as a ROS 2 node,
in lockstep with its controller.

Each tick k the node publishes `/clock`, odom, pose, yaw, actuator states and foot contacts
stamped t_k, then waits for the `actuator_rates` command whose header.stamp is t_k, steps the
simulator one control period and publishes tick k+1, so a run's result does not depend on CPU
speed (docs/design.md section 6). `/clock` of t_{k+1} goes out just before the physics step, the
state after it: the mission answers the clock while the simulator computes. A step that diverges
leaves that last clock without a state.

Tick k is stepped only on a valid command stamped t_k. A command stamped for another tick (stale,
a duplicate of the last one applied, future, off the tick grid) or malformed (NaN, wrong or
unknown names: refused, naming the field) changes nothing: it is counted (`tally`,
pliobot_msgs_py.ros.diagnostics), the first of each kind is reported on `/diagnostics`, and the tick
goes on waiting. No wall time ever stands in for a command in lockstep: a wait longer than
`node.command_timeout_s` is reported (a timeout, counted) and the node keeps waiting.
With a recorder (`node.recorder_window_ticks` > 0) the sim also steps at most that many ticks
ahead of the last tick the recorder holds entirely (`/pliobot/recorded`), so no message can be
lost before it is written (pliobot_msgs_py.recorder_node); at its duration it waits for the
recorder to hold the last tick before the process ends. `node.lockstep: false` runs free at
`node.real_time_factor` times real time with the latest command, for latency studies; there, as
ros2_control does with a command older than its timeout, the actuators are held still (zero rates)
once no command has come for `node.command_timeout_s`.

Publishing: `_publish_clock` and `_publish_state` are the only places the node sends the
simulation's outputs. The per-tick messages go out as CDR bytes from the graph's fixed-layout
encoders (pliobot_msgs_py.graph_cdr: one struct pack a message instead of filling an rclpy
message and having rclpy convert it); a command in the controller's own layout is read the
same way, any other layout the contract allows by the general reader (cdr.cdr_joint_state).
"""

from __future__ import annotations

import os
import struct
import time

import numpy as np
from rclpy.duration import Duration

from pliobot_msgs_py import graph_cdr
from pliobot_msgs_py.cdr import all_finite, cdr_joint_state, cdr_leading_stamp_ns
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import ContractError, joint_state_to_array, ns_to_time
from pliobot_msgs_py.ros.diagnostics import ERROR, OK, WARN
from pliobot_msgs_py.ros.graph_node import GraphNode
from pliobot_msgs_py.ros.node_main import NodeHelp, destroyed_if_init_fails, run_node
from pliobot_msgs_py.ros.ros_params import declare_from_defaults, parameter_values
from pliobot_msgs_py.ros.senders import full_name, identified_subscription, raw_publish
from pliobot_msgs_py.units import NS_PER_S
from pliobot_sim.config import NODE_NAME, default_parameters, parameter_specs, split_configs
from pliobot_sim.description import robot_description
from pliobot_sim.simulator import SimDivergedError, Simulator


@destroyed_if_init_fails
class SimNode(GraphNode):
    """Publishes the robot's state every tick and applies the command that answers it."""

    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        # Physics and lockstep settings are fixed for a run: all read-only.
        declare_from_defaults(self, default_parameters(), parameter_specs(), read_only=True)
        self.config, sim_config = split_configs(parameter_values(self))
        if self.config.gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ParameterError(
                "parameter 'node.gui' is true but there is no display to show "
                "pybullet's GUI on (DISPLAY is not set)"
            )
        self.sim = Simulator(sim_config, gui=self.config.gui)
        self.state = self.sim.reset()
        self.ts_ns = round(self.sim.config.control_period_s * NS_PER_S)
        self._last_good = np.zeros(len(contract.ACTUATOR_NAMES))
        self._pubs = {
            t.name: self.create_publisher(t.msg_type, t.name, t.qos)
            for t in (
                contract.CLOCK,
                contract.ODOM,
                contract.POSE,
                contract.YAW,
                contract.ACTUATOR_STATES,
                contract.FOOT_CONTACTS,
            )
        }
        self._pubs[contract.DIAGNOSTICS.name] = self._diag_pub  # the base's (GraphNode)
        # The URDF of the robot this sim simulates, latched (contract.ROBOT_DESCRIPTION): sent
        # once, kept for every late reader (a recorder, a viewer) as robot_state_publisher does.
        self._description_pub = self.create_publisher(
            contract.ROBOT_DESCRIPTION.msg_type,
            contract.ROBOT_DESCRIPTION.name,
            contract.ROBOT_DESCRIPTION.qos,
        )
        self._description_pub.publish(
            contract.ROBOT_DESCRIPTION.msg_type(data=robot_description(self.sim.config))
        )
        self._commands = self.subscribe_own(contract.ACTUATOR_RATES, self._on_command_data)
        self._recorded_tick = -1  # the last tick the recorder holds entirely
        self._held_rates = None  # a valid command waiting for the recorder
        self.recorder_waits = 0  # ticks the sim waited for the recorder (not a fault)
        if self.config.recorder_window_ticks:
            identified_subscription(
                self,
                contract.RECORDED,
                self._on_recorded,
                lambda source: self.tally.add("foreign", contract.RECORDED.name, source),
                senders=contract.senders_of(contract.RECORDED),
            )
        self.started = False
        self.done = False
        self.failed: str | None = None
        self.domain_in_use = False
        self.on_finish = None  # called once when the run ends (duration reached or diverged)
        self.on_time = None  # (t_s, callback): called once when the sim time reaches t_s
        self.exit_status: int | None = None  # set when the run ends (run_node exits with it)
        self.published_count = {name: 0 for name in self._pubs}
        self._send = {name: raw_publish(publisher) for name, publisher in self._pubs.items()}
        self._latest_rates = np.zeros(len(contract.ACTUATOR_NAMES))
        self._latest_wall = None  # free-running: wall time of the latest command
        self._held_still = False
        self._waiting_since = time.monotonic()
        self._wait_reported = False
        self._wall_start = None
        self.get_logger().info(
            f"waiting for {self.config.min_state_subscribers} reader(s) of "
            f"{contract.ACTUATOR_STATES.name} and {self.config.min_clock_subscribers} of "
            f"{contract.CLOCK.name} among the graph's nodes ({', '.join(contract.GRAPH_READERS)})"
        )
        period = self.sim.config.control_period_s / self.config.real_time_factor
        self._timer = self.create_timer(0.01 if self.config.lockstep else period, self._on_timer)

    @property
    def refused_commands(self) -> int:
        return self.tally["refused"]

    @property
    def timeouts(self) -> int:
        return self.tally["timeouts"]

    # --- lockstep ------------------------------------------------------------------------
    def _graph_readers(self, topic) -> int:
        """Subscriptions to `topic` of the graph's nodes (a foreign reader does not count)."""
        return sum(
            info.node_name in contract.GRAPH_READERS
            for info in self.get_subscriptions_info_by_topic(topic.name)
        )

    def _peers_ready(self) -> bool:
        return (
            self._graph_readers(contract.ACTUATOR_STATES) >= self.config.min_state_subscribers
            and self._pubs[contract.ACTUATOR_STATES.name].get_subscription_count()
            >= self.config.min_state_subscribers
            and self._graph_readers(contract.CLOCK) >= self.config.min_clock_subscribers
            and self._pubs[contract.CLOCK.name].get_subscription_count()
            >= self.config.min_clock_subscribers
        )

    def start_wait(self) -> str:
        """What tick 0 waits for: the graph's readers of the states and of /clock, matched of
        needed (the watchdog's words for a run that never started)."""
        return (
            f"{self._graph_readers(contract.ACTUATOR_STATES)} of "
            f"{self.config.min_state_subscribers} reader(s) of {contract.ACTUATOR_STATES.name}, "
            f"{self._graph_readers(contract.CLOCK)} of {self.config.min_clock_subscribers} of "
            f"{contract.CLOCK.name}"
        )

    def _second_graph(self) -> str | None:
        """A graph node's name present twice on this domain (another graph), or None."""
        ours = {full_name(n, self.get_namespace()) for n in contract.GRAPH_NODES.values()}
        seen: dict[str, int] = {}
        for name, namespace in self.get_node_names_and_namespaces():
            key = full_name(name, namespace)
            if key in ours:
                seen[key] = seen.get(key, 0) + 1
        twice = sorted(k for k, n in seen.items() if n > 1)
        return twice[0] if twice else None

    def _on_timer(self) -> None:
        if self.done or self.failed:
            return
        now = time.monotonic()
        if not self.started:
            if self._peers_ready():
                twice = self._second_graph()
                if twice:
                    domain = os.environ.get("ROS_DOMAIN_ID", "0")
                    self.failed = (
                        f"ROS_DOMAIN_ID {domain} is in use by another graph: found a "
                        f"second node {twice}; not starting"
                    )
                    self.domain_in_use = True
                    self.report(ERROR, self.failed)
                    self._finish()
                    return
                self.started = True
                self.freeze_parameters()
                self._wall_start = now
                self.get_logger().info(
                    f"running: tick 0 of {self.config.duration_s:g} s, readers matched"
                )
                self._publish_clock(self.state.tick)
                self._publish_state()
            return
        timeout = self.config.command_timeout_s
        if not self.config.lockstep:
            rates = self._latest_rates
            if self._latest_wall is None or now - self._latest_wall > timeout:
                rates = np.zeros(len(contract.ACTUATOR_NAMES))
                if not self._held_still:  # once per silence
                    self._held_still = True
                    self.tally.add("timeouts", contract.ACTUATOR_RATES.name)
                    self.report(
                        WARN,
                        "no command within the timeout; holding the actuators still",
                        tick=self.state.tick,
                        timeout_s=timeout,
                    )
            self._advance(rates)
            return
        if not self._wait_reported and now - self._waiting_since > timeout:
            self._wait_reported = True  # once per tick: it goes on waiting
            if self._held_rates is not None:
                self.tally.add("timeouts", contract.RECORDED.name)
                self.report(
                    WARN,
                    f"waiting for {self.waiting_for_recorder()}",
                    waited_s=round(now - self._waiting_since, 3),
                )
            else:
                self.tally.add("timeouts", contract.ACTUATOR_RATES.name)
                self.report(
                    WARN,
                    f"waiting for the command of the tick from "
                    f"{contract.GRAPH_NODES['controller']}",
                    tick=self.state.tick,
                    waited_s=round(now - self._waiting_since, 3),
                )

    def _fault(self, kind: str, detail: str, source: str = "") -> None:
        """Count a command that changes nothing; the first of its kind is reported at once."""
        self.count_fault(
            kind,
            contract.ACTUATOR_RATES.name,
            f"{kind} command: {detail}",
            source,
            **self.fault_values(),
        )

    def fault_values(self) -> dict:
        """Each fault report names the tick it came at."""
        return {"tick": self.state.tick}

    def _on_recorded(self, data: bytes) -> None:
        tick = cdr_leading_stamp_ns(data) // self.ts_ns
        if tick > self._recorded_tick:
            self._recorded_tick = tick
            if self._held_rates is not None and self._recorder_allows():
                rates, self._held_rates = self._held_rates, None
                self._advance(rates)

    def _recorder_allows(self) -> bool:
        """Stepping to tick k+1 publishes it: allowed while k+1 is within the window of the
        last tick the recorder holds."""
        window = self.config.recorder_window_ticks
        return not window or self.state.tick + 1 - self._recorded_tick <= window

    def waiting_for_recorder(self) -> str | None:
        """'pliobot_recorder (...)' while a valid command waits for the recorder, else None."""
        if self._held_rates is None:
            return None
        return (
            f"{contract.GRAPH_NODES['recorder']} (recorded up to tick "
            f"{self._recorded_tick}, the sim at tick {self.state.tick})"
        )

    def _on_command_data(self, data: bytes) -> None:
        """Read from its CDR bytes: in the controller's own layout (names in contract order,
        velocities alone) with one unpack (pliobot_msgs_py.cdr), any other by
        cdr.cdr_joint_state; neither is rclpy's decoding."""
        if self.done or self.failed or not self.started:
            return
        fixed = graph_cdr.ACTUATOR_RATES.read(data)
        if fixed is not None and all_finite(fixed[1]):
            self._on_command(None, fixed[0], np.array(fixed[1]))
            return
        try:
            msg = cdr_joint_state(data)
        except (ValueError, struct.error) as error:
            self._fault("refused", f"unreadable JointState ({error})")
            return
        self._on_command(msg, msg.stamp_ns)

    def _on_command(self, msg, stamp_ns: int, rates: np.ndarray | None = None) -> None:
        """A command stamped `stamp_ns`: `msg` (a JointState or its view) is checked against
        the contract once the stamp is right; `rates`, when given, are its velocities in
        ACTUATOR_NAMES order, already checked."""
        if self.done or self.failed or not self.started:
            return
        now_ns = self.state.tick * self.ts_ns
        if self.config.lockstep and stamp_ns != now_ns:
            if stamp_ns < 0 or stamp_ns % self.ts_ns:
                kind = "refused"
            elif stamp_ns == now_ns - self.ts_ns:
                kind = "duplicate"
            else:
                kind = "stale" if stamp_ns < now_ns else "future"
            self._fault(kind, f"stamp {stamp_ns} ns for the tick stamped {now_ns} ns")
            return
        if self._held_rates is not None:  # this tick's command came already
            self._fault("duplicate", f"a second command for the tick stamped {now_ns} ns")
            return
        if rates is None:
            try:
                rates = joint_state_to_array(msg, "velocity", topic=contract.ACTUATOR_RATES.name)
            except ContractError as error:
                self._fault(
                    "refused",
                    str(error).removeprefix(f"{contract.ACTUATOR_RATES.name}: "),
                    source=str(error),
                )
                return
        if self.config.lockstep:
            if not self._recorder_allows():
                self._held_rates = rates  # stepped when the recorder has caught up
                self.recorder_waits += 1
                return
            self._advance(rates)
        else:
            self._latest_rates = rates
            self._latest_wall = time.monotonic()
            self._held_still = False

    def _advance(self, rates: np.ndarray) -> None:
        self._last_good = np.asarray(rates, dtype=float).copy()
        self._publish_clock(self.state.tick + 1)
        try:
            self.state = self.sim.step(self._last_good)
        except SimDivergedError as error:
            self.failed = str(error)
            self.report(ERROR, f"simulation diverged: {error}", tick=self.state.tick)
            self._finish()
            return
        if self.config.duration_s and self.state.time_s >= self.config.duration_s - 1e-12:
            self.done = True
        if self.on_time is not None and self.state.time_s >= self.on_time[0]:
            callback, self.on_time = self.on_time[1], None
            callback()
        self._publish_state()
        if self.done:
            self.report(
                OK,
                "duration reached",
                tick=self.state.tick,
                recorder_waits=self.recorder_waits,
                **self.input_tally().summary(),
            )
            self.publish_summary()
            self._finish()

    def input_tally(self):
        """The tally with the simulator's count of saturated rates (and clipped strokes) added."""
        extra = self.state.clamped_rate_count - self.tally["clamped"]
        if extra > 0:
            self.tally.add("clamped", contract.ACTUATOR_RATES.name, n=extra)
        return self.tally

    def diagnostic_stamp(self):
        """The sim's diagnostics are stamped with its tick's sim time."""
        return ns_to_time(self.state.tick * self.ts_ns)

    def send_diagnostic(self, array) -> None:
        self._publish(contract.DIAGNOSTICS, array)  # counted with the other messages

    def _finish(self) -> None:
        """The run is over: `on_finish` (in-process), and the process's exit status for run_node
        (0 at the duration, 1 diverged, 8 when the domain is in use)."""
        self.exit_status = 0 if self.done else (8 if self.domain_in_use else 1)
        if self.on_finish is not None:
            self.on_finish()

    def flush(self, executor=None, timeout_s: float = 5.0) -> None:
        """Before the process ends: with a recorder, spin until it holds the last tick (the
        controller's answer to it included); then wait until every reader has acknowledged
        every message (each up to `timeout_s`), so the last tick reaches the controller, the
        recorder and the runner."""
        deadline = time.monotonic() + timeout_s
        while (
            self.config.recorder_window_ticks
            and executor is not None
            and self.done
            and self._recorded_tick < self.state.tick
            and time.monotonic() < deadline
        ):
            executor.spin_once(timeout_sec=0.01)
        deadline = time.monotonic() + timeout_s
        for publisher in self._pubs.values():
            left = max(0.0, deadline - time.monotonic())
            publisher.wait_for_all_acked(Duration(seconds=left))

    # --- messages --------------------------------------------------------------------------
    def _publish(self, topic, msg) -> None:
        """`msg`: CDR bytes (the per-tick messages, sent as they are) or a message object."""
        if type(msg) is bytes:
            self._send[topic.name](msg)
        else:
            self._pubs[topic.name].publish(msg)
        self.published_count[topic.name] += 1

    def _publish_clock(self, tick: int) -> None:
        self._publish(contract.CLOCK, graph_cdr.CLOCK.encode(tick * self.ts_ns))

    def _publish_state(self) -> None:
        """Odom, pose, yaw, actuator states and foot contacts of the current tick (its clock went
        out first)."""
        s = self.state
        stamp_ns = s.tick * self.ts_ns
        pose = s.position_m.tolist() + s.orientation_xyzw.tolist()
        self._publish(
            contract.ODOM,
            graph_cdr.ODOM.encode(
                stamp_ns,
                pose,
                s.linear_velocity_m_per_s.tolist() + s.angular_velocity_rad_s.tolist(),
            ),
        )
        self._publish(
            contract.ACTUATOR_STATES,
            graph_cdr.ACTUATOR_STATES.encode(  # the controller's
                stamp_ns,
                s.actuator_position_m.tolist(),
                s.actuator_velocity_m_per_s.tolist(),  # first
                s.actuator_force_n.tolist(),
            ),
        )
        self._publish(contract.POSE, graph_cdr.POSE.encode(stamp_ns, pose))
        self._publish(contract.YAW, graph_cdr.YAW.encode(float(s.yaw_rad)))
        self._publish(
            contract.FOOT_CONTACTS,
            graph_cdr.FOOT_CONTACTS.encode(
                stamp_ns, s.foot_position_m[:, 2].tolist(), s.foot_normal_force_n.tolist()
            ),
        )
        self._waiting_since = time.monotonic()
        self._wait_reported = False

    def destroy_node(self):
        sim = getattr(self, "sim", None)
        if sim is not None:
            sim.close()
        super().destroy_node()


DESCRIPTION = """\
The simulated PLioBot: a pybullet model of the insect-scale piezo quadruped, stepped one control
period at a time. Each tick it publishes the robot's pose, yaw, actuator states and foot contacts,
stamped with the sim time, and /clock, the time every node of the graph runs on.

In lockstep (node.lockstep, the default) it steps only once the controller has answered the last
state, so a run's result does not depend on the machine's speed; it starts once the controller
listens (node.min_state_subscribers) and, with a recorder (node.recorder_window_ticks > 0), stays
within that many ticks of what is recorded. It stops at node.duration_s of sim time (0: when
stopped). A command that is malformed, mistimed or sent by a node outside the graph is ignored,
counted and reported on /diagnostics.

pliobot-run SCENARIO starts it with the controller, the mission and the recorder. By hand:
  pliobot-sim --ros-args -p node.gui:=true -p node.duration_s:=5.0"""
"""What `pliobot-sim --help` says the node does (help_text adds its topics and parameters)."""
EXIT_STATUSES = {
    0: "the run reached node.duration_s, or a stop signal (SIGINT, SIGTERM)",
    1: "the simulation diverged (named on /diagnostics)",
    8: "another graph's node runs on this ROS_DOMAIN_ID: not started",
}
"""The sim's own exit statuses (SimNode.exit_status)."""


def main(args=None):
    run_node(
        SimNode,
        "pliobot-sim",
        NodeHelp(DESCRIPTION, "sim", parameter_specs, default_parameters, EXIT_STATUSES),
        args,
    )
