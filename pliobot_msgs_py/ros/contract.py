"""The topic contract of docs/design.md section 6: each topic's message type and QoS, in one place,
over the names of pliobot_msgs_py.names (the base, which the ROS-free code reads them from).

Every node and every test imports its topics from here, so a rename or a QoS change is one
edit. Lockstep needs every state and every command delivered, so the per-tick topics are
RELIABLE with a queue deep enough to absorb a scheduling hiccup; the path is TRANSIENT_LOCAL
so a controller that starts late still receives the mission's path.
"""

from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import Odometry, Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from pliobot_msgs_py.names import (  # noqa: F401 (the contract's names, for the nodes)
    ACTUATOR_NAMES,
    ACTUATOR_RATES_TOPIC,
    ACTUATOR_STATES_TOPIC,
    BASE_FRAME,
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    FOOT_CONTACTS_TOPIC,
    FOOT_NAMES,
    GRAPH_NODES,
    GRAPH_READERS,
    ODOM_TOPIC,
    PATH_TOPIC,
    PER_TICK_TOPIC_NAMES,
    POSE_TOPIC,
    RECORDED_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    RUN_WATCHER,
    STATE_PUBLISHER,
    WORLD_FRAME,
    YAW_SETPOINT_TOPIC,
    YAW_TOPIC,
)
from pliobot_msgs_py.ros.tf_message import (
    TF_MESSAGE_TYPE,
    TF_QOS,
    TF_STATIC_QOS,
    TF_STATIC_TOPIC,
    TF_TOPIC,
)

TICK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Per-tick state and command streams: nothing may be dropped in lockstep."""

LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""A setpoint that a late subscriber must still receive (the path)."""

SETPOINT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=TICK_QOS.depth,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""The per-tick yaw setpoints: latched like the path (a late subscriber still gets the most recent
ones, up to the depth, the latest last), and kept as deep as the tick streams. Why the depth:
discovery is not symmetric, so the mission's writer can count a reader as matched
(pliobot_msgs_py.ros.readiness) before that reader knows the writer; what the writer sent meanwhile
is dropped, and the reader asks for it again once matched. Only what the writer still holds can be
resent: at depth 1 a recorder in its own process lost the run's first setpoint in 2 of 25 runs
(test_graph's processes-recording test)."""


@dataclass(frozen=True)
class Topic:
    name: str
    msg_type: type | None
    qos: QoSProfile
    publisher: str
    note: str = ""
    ros_type: str = ""
    """The type's ROS name where `msg_type` is None: a type no wheel ships (tf2_msgs), whose
    class only its node imports (tf_message.tf_message_class)."""

    @property
    def type_name(self) -> str:
        """ROS 2 type name as in an MCAP schema, e.g. 'nav_msgs/msg/Odometry'."""
        if self.msg_type is None:
            return self.ros_type
        module = self.msg_type.__module__.split(".")[0]
        return f"{module}/msg/{self.msg_type.__name__}"


CLOCK = Topic(
    CLOCK_TOPIC,
    Clock,
    TICK_QOS,
    "sim",
    "sim time; every node runs with use_sim_time, its clock set from the sim's stamps",
)
ODOM = Topic(ODOM_TOPIC, Odometry, TICK_QOS, "sim", "frame world, child base_link, SI")
POSE = Topic(POSE_TOPIC, PoseStamped, TICK_QOS, "sim", "same pose as odom")
YAW = Topic(YAW_TOPIC, Float64, TICK_QOS, "sim", "rad, [-pi, pi]")
ACTUATOR_STATES = Topic(
    ACTUATOR_STATES_TOPIC,
    JointState,
    TICK_QOS,
    "sim",
    "8 names; position m, velocity m/s, effort N",
)
ACTUATOR_RATES = Topic(
    ACTUATOR_RATES_TOPIC,
    JointState,
    TICK_QOS,
    "controller",
    "8 names (any order), velocity m/s; header.stamp = sim time of the state it answers",
)
FOOT_CONTACTS = Topic(
    FOOT_CONTACTS_TOPIC,
    JointState,
    TICK_QOS,
    "sim",
    "4 names (FOOT_NAMES); position = sole centre height above the ground m, effort = the "
    "ground's normal force on the foot N (0: not touching), both at the tick's instant (the "
    "last physics sub-step). Beyond the paper (docs/design.md section 6): the gaits' support "
    "pattern (is the robot on two feet, one, or in the air?) judged from a recording",
)
YAW_SETPOINT = Topic(
    YAW_SETPOINT_TOPIC,
    Vector3Stamped,
    SETPOINT_QOS,
    "mission",
    "psi_ref of one tick: header.stamp = the sim time of the tick it is for, header.frame_id = "
    "world, vector = (0, 0, psi_ref) rad, the setpoint as a rotation vector about world z, "
    "psi_ref in pliobot_msgs_py.limits.YAW_SETPOINT_RANGE_RAD",
)
PATH = Topic(PATH_TOPIC, Path, LATCHED_QOS, "mission", "waypoints, frame world")
ROBOT_DESCRIPTION = Topic(
    ROBOT_DESCRIPTION_TOPIC,
    String,
    LATCHED_QOS,
    "sim",
    "the robot's URDF (pliobot_sim.description), published once at start-up and latched, as "
    "robot_state_publisher does; a recording and a late viewer still get it",
)
DIAGNOSTICS = Topic(
    DIAGNOSTICS_TOPIC,
    DiagnosticArray,
    TICK_QOS,
    "all",
    "health: rejected inputs, timeouts, divergence",
)

RECORDED = Topic(
    RECORDED_TOPIC,
    Clock,
    LATCHED_QOS,
    "recorder",
    "the recorder's handshake: clock = the sim time of the last tick of which it holds every "
    "per-tick message; the sim steps at most node.recorder_window_ticks ahead of it",
)
"""Not recorded itself (it is not one of TOPICS): the recorder-to-sim half of the handshake that
makes a recording lossless (docs/design.md section 6, recording)."""

TF = Topic(
    TF_TOPIC,
    None,
    TF_QOS,
    "state_publisher",
    "world -> base_link (the odometry's pose) and the legs' 32 moving frames (the forward "
    "kinematics of the actuator states, pliobot_sim.model.frames), stamped with the tick's sim "
    "time, at node.tf_rate_hz of sim time; as robot_state_publisher does",
    TF_MESSAGE_TYPE,
)
TF_STATIC = Topic(
    TF_STATIC_TOPIC,
    None,
    TF_STATIC_QOS,
    "state_publisher",
    "the 8 fixed frames (base_link -> each leg's mount, lower leg -> foot), once at start-up, "
    "latched",
    TF_MESSAGE_TYPE,
)
VIEWER_TOPICS: tuple[Topic, ...] = (TF, TF_STATIC)
"""What the state publisher (names.STATE_PUBLISHER) publishes for a viewer or a tf2 listener:
not the graph's (no node of it reads them), not recorded (a recording derives its own /tf after
the run, pliobot_control.lab.visual_channels)."""

TOPICS: tuple[Topic, ...] = (
    CLOCK,
    ODOM,
    POSE,
    YAW,
    ACTUATOR_STATES,
    FOOT_CONTACTS,
    ACTUATOR_RATES,
    YAW_SETPOINT,
    PATH,
    ROBOT_DESCRIPTION,
    DIAGNOSTICS,
)
TOPICS_BY_NAME = {topic.name: topic for topic in TOPICS}


def senders_of(topic: Topic) -> tuple[str, ...]:
    """The graph's nodes that publish `topic`: the only ones its readers obey (every node for
    /diagnostics)."""
    if topic.publisher == "all":
        return tuple(GRAPH_NODES.values())
    return (GRAPH_NODES[topic.publisher],)


PER_TICK_TOPICS: tuple[Topic, ...] = tuple(TOPICS_BY_NAME[name] for name in PER_TICK_TOPIC_NAMES)
"""One message per tick in a lockstep run (the setpoints in the yaw modes only)."""

READS: dict[str, tuple[Topic, ...]] = {
    "sim": (ACTUATOR_RATES, RECORDED),
    "controller": (ODOM, ACTUATOR_STATES, YAW_SETPOINT, PATH),
    "mission": (CLOCK,),
    "recorder": TOPICS,
    "state_publisher": (ODOM, ACTUATOR_STATES),
}
"""The topics each of the graph's nodes subscribes to, by role (a Topic's `publisher` names who
writes it): the sim reads /pliobot/recorded only with a recorder to wait for, the recorder the
topics of its `node.topics` (by default every one of TOPICS)."""


def published_by(role: str) -> tuple[Topic, ...]:
    """The topics the node of `role` ("sim", "controller", "mission", "recorder",
    "state_publisher") publishes (/diagnostics: every one of the graph's nodes)."""
    return tuple(
        topic
        for topic in (*TOPICS, RECORDED, *VIEWER_TOPICS)
        if topic.publisher == role or (topic.publisher == "all" and role in GRAPH_NODES)
    )
