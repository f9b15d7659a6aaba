"""`pliobot-state-publisher`: the robot's `/tf` and `/tf_static` on the ROS graph, as
robot_state_publisher publishes a robot's, so RViz2, a tf2 listener or Foxglove on the domain see
the robot move.

It reads the sim's `/pliobot/odom` and `/pliobot/actuator_states` (from the graph's sim only,
pliobot_msgs_py.ros.senders) and publishes tf2_msgs/msg/TFMessage: on `/tf`, world -> base_link
(the tick's odometry pose) and the legs' 32 moving frames (the forward kinematics of the tick's
actuator positions, pliobot_sim.model.frames), one tick per 1/`node.tf_rate_hz` of sim time,
stamped with that tick's sim time; on `/tf_static` (latched), the 8 fixed frames once at
start-up. The pairing by stamp, the sim-time throttle and the encoding are the core's
(pliobot_msgs_py.ros.robot_tf.RobotTfStream); this node only takes the messages and publishes.

It is outside the lockstep chain: not one of the graph's nodes (pliobot_msgs_py.names
.STATE_PUBLISHER), so the sim does not wait for it and no node reads what it publishes; it is
not woken per message but takes what is waiting every TAKE_PERIOD_S of wall time, so a run's
result is bit-identical with it (test/sim/test_state_publisher.py). A viewer that falls behind
misses ticks, never holds the run.

The robot is the run's: the node declares the sim's robot parameters (body, leg, leg_dynamics,
piezo, ... as pliobot_sim.config; `pliobot-run --tf` gives it the scenario's), so its frames are
the simulated robot's. It needs tf2_msgs, which no ROS wheel ships: `python
scripts/build_tf2_msgs.py` builds it into the environment (scripts/_bootstrap.sh runs it);
without it the node exits with status 2 and says so.

    pliobot-state-publisher                                  # beside a graph started by hand
    pliobot-state-publisher --ros-args -p node.tf_rate_hz:=30.0
    pliobot-run square --tf                                  # with a run, in either mode
"""

from __future__ import annotations

import dataclasses

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from pliobot_msgs_py.names import STATE_PUBLISHER
from pliobot_msgs_py.params import declared_in, defaults, from_params, param, specs
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.membership import member_from_environment
from pliobot_msgs_py.ros.node_main import NodeHelp, destroyed_if_init_fails, run_node
from pliobot_msgs_py.ros.robot_tf import RobotTfStream
from pliobot_msgs_py.ros.ros_params import declare_from_defaults, parameter_values
from pliobot_msgs_py.ros.senders import (
    identified_subscription,
    raw_publish,
    take_in_arrival_order,
)
from pliobot_msgs_py.ros.tf_message import tf_message_class
from pliobot_sim import config as sim_config
from pliobot_sim.description import robot_frames

NODE_NAME = STATE_PUBLISHER

TAKE_PERIOD_S = 0.005
"""Wall time between two takes of every waiting odometry and actuator state (in publication
order): the node is not woken per message (about 10 us a message on the lockstep's executor,
docs/decisions.md#graph-tick). At a 1 kHz tick, each take finds a few ticks even at a real-time
factor of 1, well within its readers' depth (senders.READER_DEPTH)."""


@dataclasses.dataclass(frozen=True)
@declared_in("nodes", "node", NODE_NAME)
class StatePublisherNodeConfig:
    """Node-level parameters (config/nodes.yaml, `pliobot_state_publisher.node`)."""

    tf_rate_hz: float = param(
        "How many ticks a second of sim time get their /tf published: a tick is published when "
        "its stamp reaches the next multiple of 1/tf_rate_hz.",
        0.0,
        1_000_000.0,
        low_open=True,
    )


SCHEMAS = (
    *((cls, prefix) for cls, prefix in sim_config.SCHEMAS if prefix != "node"),
    (StatePublisherNodeConfig, "node"),
)
"""The node's parameters: the sim's robot and timing (so its frames are the run's robot), and
its own rate."""


def default_parameters() -> dict:
    """Every parameter this node declares, with the values of config/ (read now)."""
    return {name: value for cls, prefix in SCHEMAS for name, value in defaults(cls, prefix).items()}


def parameter_specs() -> dict:
    """The declaration (sentence, range) of every parameter this node declares."""
    return {name: spec for cls, prefix in SCHEMAS for name, spec in specs(cls, prefix).items()}


@destroyed_if_init_fails
class StatePublisherNode(Node):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        declare_from_defaults(self, default_parameters(), parameter_specs(), read_only=True)
        flat = parameter_values(self)
        self.config = from_params(StatePublisherNodeConfig, parameter_values(self, "node"), "node")
        robot = sim_config.sim_config_from_params(
            {k: v for k, v in flat.items() if not k.startswith("node.")}
        )
        message_type = tf_message_class()  # MissingTypeSupport: how to build it
        self.stream = RobotTfStream(robot_frames(robot), self.config.tf_rate_hz)
        self.foreign: dict[str, int] = {}
        tf_pub = self.create_publisher(message_type, contract.TF.name, contract.TF.qos)
        # the sim it reads is its runner's (pliobot_msgs_py.ros.membership; by name if by hand)
        self.graph_member = member_from_environment(tf_pub)
        static_pub = self.create_publisher(
            message_type, contract.TF_STATIC.name, contract.TF_STATIC.qos
        )
        self._send_tf = raw_publish(tf_pub)
        raw_publish(static_pub)(self.stream.static_cdr())
        self._subs = [
            identified_subscription(
                self,
                topic,
                handler,
                lambda source, topic=topic: self._on_foreign(topic, source),
                senders=contract.senders_of(topic),
                wake=False,
            )
            for topic, handler in (
                (contract.ODOM, self._on_odometry),
                (contract.ACTUATOR_STATES, self._on_actuator_states),
            )
        ]
        self.create_timer(TAKE_PERIOD_S, self._take, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"publishing {contract.TF.name} at {self.config.tf_rate_hz:g} Hz of sim time and "
            f"{contract.TF_STATIC.name} from {contract.ODOM.name} and "
            f"{contract.ACTUATOR_STATES.name} of {contract.GRAPH_NODES['sim']}"
        )

    def _take(self) -> None:
        take_in_arrival_order(self._subs)

    def _on_odometry(self, data: bytes) -> None:
        for _, tf_data in self.stream.offer_odometry(data):
            self._send_tf(tf_data)

    def _on_actuator_states(self, data: bytes) -> None:
        for _, tf_data in self.stream.offer_actuator_states(data):
            self._send_tf(tf_data)

    def _on_foreign(self, topic, source: str) -> None:
        """Another node's message on a topic of the sim's: never drawn; the first one logged."""
        key = f"{source} on {topic.name}"
        if key not in self.foreign:
            self.get_logger().warning(
                f"foreign {topic.name} from {source}: not the graph's "
                f"{contract.senders_of(topic)[0]}; ignored (further ones are counted)"
            )
        self.foreign[key] = self.foreign.get(key, 0) + 1

    def drain(self, executor) -> None:
        """After a stop signal: what already reached this process is published too."""
        self._take()


DESCRIPTION = """\
The robot state publisher: /tf (world -> base_link from the sim's odometry, the legs' frames
from the forward kinematics of its actuator states) at node.tf_rate_hz of sim time, each tick's
frames stamped with its sim time, and /tf_static (the fixed frames, latched), as
robot_state_publisher does; for RViz2, a tf2 listener or Foxglove on the domain. Outside the
lockstep: the sim does not wait for it, and a run's result does not change with it.

Needs tf2_msgs, which no ROS wheel ships: python scripts/build_tf2_msgs.py builds it (the
project's bootstrap runs it).

pliobot-run SCENARIO --tf starts it with the other nodes. By hand, beside a running graph:
  pliobot-state-publisher --ros-args -p node.tf_rate_hz:=30.0"""
"""What `pliobot-state-publisher --help` says the node does (help_text adds topics and
parameters)."""


def main(args=None):
    run_node(
        StatePublisherNode,
        "pliobot-state-publisher",
        NodeHelp(DESCRIPTION, "state_publisher", parameter_specs, default_parameters),
        args,
    )


if __name__ == "__main__":
    main()
