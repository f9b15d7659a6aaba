"""`pliobot-mission`: plays a scenario file in sim time.

On every `/clock` tick it publishes the yaw setpoint of that tick, stamped with the tick's sim time
(yaw_schedule, yaw_rate modes; geometry_msgs/Vector3Stamped, docs/design.md section 6: the
controller pairs each state with the setpoint of the same stamp), publishes the path once (latched)
in path mode, and reports on `/diagnostics` when the scenario's duration is reached. It
subscribes to `/clock` only once its setpoint publisher has matched `node.min_setpoint_subscribers`
readers (controller, recorder), so the sim, which waits for that subscription, starts with every
setpoint reaching the recorder (pliobot_msgs_py.ros.readiness). The setpoints go out as CDR
bytes from a fixed-layout encoder (pliobot_msgs_py.cdr), the same message as
convert.yaw_setpoint_message's.
"""

from __future__ import annotations

import dataclasses
import math

from geometry_msgs.msg import PoseStamped

from pliobot_control.mission import MissionCore
from pliobot_control.scenario import load_scenario
from pliobot_msgs_py import graph_cdr
from pliobot_msgs_py.cdr import cdr_leading_stamp_ns
from pliobot_msgs_py.params import declared_in, defaults, from_params, param, specs
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import ns_to_time, time_to_ns, yaw_to_quaternion
from pliobot_msgs_py.ros.diagnostics import OK
from pliobot_msgs_py.ros.graph_node import GraphNode
from pliobot_msgs_py.ros.node_main import NodeHelp, destroyed_if_init_fails, run_node
from pliobot_msgs_py.ros.readiness import when_matched
from pliobot_msgs_py.ros.ros_params import declare_from_defaults, parameter_values
from pliobot_msgs_py.ros.senders import raw_publish
from pliobot_msgs_py.ros.sim_time import StampClock

NODE_NAME = "pliobot_mission"
COMPLETE = "scenario complete"


def path_message(points: list[tuple[float, float]]):
    """nav_msgs/Path in `world` through `points` (MissionCore.path_m),
    headings along the segments."""
    msg = contract.PATH.msg_type()
    msg.header.frame_id = contract.WORLD_FRAME
    for i, (x, y) in enumerate(points):
        pose = PoseStamped()
        pose.header.frame_id = contract.WORLD_FRAME
        pose.pose.position.x, pose.pose.position.y = x, y
        j = min(i + 1, len(points) - 1)
        k = j - 1 if j > 0 else 0
        heading = (
            math.atan2(points[j][1] - points[k][1], points[j][0] - points[k][0])
            if len(points) > 1
            else 0.0
        )
        pose.pose.orientation = yaw_to_quaternion(heading)
        msg.poses.append(pose)
    return msg


@dataclasses.dataclass(frozen=True)
@declared_in("nodes", "node", NODE_NAME)
class MissionNodeConfig:
    """Node-level parameters of pliobot-mission."""

    scenario: str = param(
        "The scenario to run: a name in config/scenarios/ or a path to a YAML file."
    )
    min_setpoint_subscribers: int = param(
        "Answer /clock once the setpoint publisher has this many readers (controller, recorder).",
        0,
        100,
    )


def default_parameters() -> dict:
    """Every parameter this node declares, with the values of config/nodes.yaml."""
    return defaults(MissionNodeConfig, "node")


@destroyed_if_init_fails
class MissionNode(GraphNode):
    def __init__(self, **node_kwargs):
        super().__init__(NODE_NAME, **node_kwargs)
        declare_from_defaults(
            self, default_parameters(), specs(MissionNodeConfig, "node"), read_only=True
        )
        self.config = from_params(MissionNodeConfig, parameter_values(self, "node"), "node")
        min_readers = self.config.min_setpoint_subscribers
        self.scenario = load_scenario(self.config.scenario)
        self.core = MissionCore(self.scenario.mission, self.scenario.duration_s)
        self.sim_time = StampClock(self)  # the node's clock: the stamps of its sim's /clock
        self.done = False
        self.setpoints_published = 0
        self._yaw_pub = self.create_publisher(
            contract.YAW_SETPOINT.msg_type, contract.YAW_SETPOINT.name, contract.YAW_SETPOINT.qos
        )
        self._send_yaw = raw_publish(self._yaw_pub)
        self._path_pub = self.create_publisher(
            contract.PATH.msg_type, contract.PATH.name, contract.PATH.qos
        )
        self.get_logger().info(
            f"waiting for {min_readers} reader(s) of {contract.YAW_SETPOINT.name} "
            f"({contract.GRAPH_NODES['controller']}, {contract.GRAPH_NODES['recorder']} if "
            f"recording), then {contract.CLOCK.name} from {contract.GRAPH_NODES['sim']}"
        )
        self._running_logged = False
        when_matched(
            self,
            self._yaw_pub,
            min_readers,
            lambda: self.subscribe_own(
                contract.CLOCK, lambda data: self._on_tick(cdr_leading_stamp_ns(data))
            ),
        )
        if self.scenario.mission.mode == "path":
            self._path_pub.publish(path_message(self.core.path_m()))

    def _on_clock(self, msg) -> None:
        """A decoded /clock message (tests, tools); the node reads the stamp from the bytes."""
        self._on_tick(time_to_ns(msg.clock))

    def _on_tick(self, stamp_ns: int) -> None:
        self.sim_time.advance(stamp_ns)
        t_s = stamp_ns * 1e-9
        if not self._running_logged:
            self._running_logged = True
            self.freeze_parameters()
            self.get_logger().info(
                f"running: {self.scenario.name}, first {contract.CLOCK.name} at t = {t_s:.3f} s"
            )
        if self.core.publishes_yaw:
            self._send_yaw(
                graph_cdr.YAW_SETPOINT.encode(  # (0, 0, psi_ref) in `world`
                    stamp_ns, 0.0, 0.0, float(self.core.setpoint_at(stamp_ns).yaw_rad)
                )
            )
            self.setpoints_published += 1
        if not self.done and self.core.done(t_s):
            self.done = True
            self.get_logger().info(f"{COMPLETE}: {self.scenario.name} at t = {t_s:.3f} s")
            self.publish_diagnostic(
                OK, COMPLETE, ns_to_time(stamp_ns), scenario=self.scenario.name, t_s=f"{t_s:.3f}"
            )


DESCRIPTION = """\
The mission: plays a scenario (node.scenario: a name in config/scenarios/ or a YAML file of your
own) in sim time.

On every /clock tick of the sim it publishes the yaw setpoint for that tick (yaw_schedule and
yaw_rate missions), stamped with the tick's sim time; a path mission publishes its waypoints once,
latched, for a controller in path mode. At the scenario's duration it reports on /diagnostics
that the scenario is complete.

pliobot-run SCENARIO starts it with the sim, the controller and the recorder. By hand:
  pliobot-mission --ros-args -p node.scenario:=square"""
"""What `pliobot-mission --help` says the node does (help_text adds topics and parameters)."""


def main(args=None):
    run_node(
        MissionNode,
        "pliobot-mission",
        NodeHelp(
            DESCRIPTION, "mission", lambda: specs(MissionNodeConfig, "node"), default_parameters
        ),
        args,
    )
