"""Names of the contract that the pure cores need too (no ROS import): the actuators, feet and
frames, the graph's nodes and its topics' names. pliobot_msgs_py.ros.contract adds each topic's
message type and QoS; code that needs only a name imports it from here.

    from pliobot_msgs_py.names import ODOM_TOPIC, PER_TICK_TOPIC_NAMES
"""

import signal

LEG_COUNT = 4
ACTUATORS_PER_LEG = 2
ACTUATOR_NAMES: tuple[str, ...] = tuple(
    f"leg{leg}_p{p}" for leg in range(1, LEG_COUNT + 1) for p in range(1, ACTUATORS_PER_LEG + 1)
)
"""leg1_p1, leg1_p2, ..., leg4_p2: index 2*(leg-1) + (p-1). Legs: 1 front-right, 2 rear-right,
3 front-left, 4 rear-left (docs/design.md section 3)."""

FOOT_NAMES: tuple[str, ...] = tuple(f"leg{leg}_foot" for leg in range(1, LEG_COUNT + 1))
"""leg1_foot .. leg4_foot: the feet in leg order (/pliobot/foot_contacts)."""

WORLD_FRAME = "world"
BASE_FRAME = "base_link"

GRAPH_NODES = {
    "sim": "pliobot_sim",
    "controller": "pliobot_controller",
    "mission": "pliobot_mission",
    "recorder": "pliobot_recorder",
}
"""The graph's own nodes by role (a Topic's `publisher`): every node takes its inputs from these
nodes alone (docs/design.md section 6, foreign traffic)."""
RUN_WATCHER = "pliobot_run_watcher"
"""The node of `pliobot-run --processes` that watches the run (a reader of the sim's state)."""
GRAPH_READERS = (*GRAPH_NODES.values(), RUN_WATCHER)
"""The nodes whose subscriptions the sim counts before tick 0 (a foreign reader does not)."""
STATE_PUBLISHER = "pliobot_state_publisher"
"""The robot state publisher (`pliobot-state-publisher`, `pliobot-run --tf`): /tf from the sim's
state at a viewer's rate. Outside the lockstep chain, so not one of GRAPH_NODES: the sim does not
wait for it, and nothing in the graph reads what it publishes."""

# The topics' names (docs/design.md section 6); pliobot_msgs_py.ros.contract's Topic of each
# adds its message type, QoS and publisher.
CLOCK_TOPIC = "/clock"
ODOM_TOPIC = "/pliobot/odom"
POSE_TOPIC = "/pliobot/pose"
YAW_TOPIC = "/pliobot/yaw"
ACTUATOR_STATES_TOPIC = "/pliobot/actuator_states"
ACTUATOR_RATES_TOPIC = "/pliobot/actuator_rates"
FOOT_CONTACTS_TOPIC = "/pliobot/foot_contacts"
YAW_SETPOINT_TOPIC = "/pliobot/yaw_setpoint"
PATH_TOPIC = "/pliobot/path"
ROBOT_DESCRIPTION_TOPIC = "/robot_description"
DIAGNOSTICS_TOPIC = "/diagnostics"
RECORDED_TOPIC = "/pliobot/recorded"

PER_TICK_TOPIC_NAMES: tuple[str, ...] = (
    CLOCK_TOPIC,
    ODOM_TOPIC,
    POSE_TOPIC,
    YAW_TOPIC,
    ACTUATOR_STATES_TOPIC,
    FOOT_CONTACTS_TOPIC,
    ACTUATOR_RATES_TOPIC,
    YAW_SETPOINT_TOPIC,
)
"""One message per tick in a lockstep run (the setpoints in the yaw modes only)."""
GRAPH_OWNER_ENV = "PLIOBOT_GRAPH_OWNER_PID"
"""The environment variable a runner sets for the nodes it starts as processes: its process id,
so they know each other as its children (pliobot_msgs_py.ros.membership)."""
STOP_SIGNALS = (signal.SIGHUP, signal.SIGINT, signal.SIGTERM)
"""The signals that stop a node or a run cleanly, a closed terminal's SIGHUP as Ctrl-C's SIGINT
(pliobot-run exits 128 + N)."""

# The names of a recording's MCAP metadata records and channel metadata keys.
OFFERED_QOS_KEY = "offered_qos_profiles"
"""A channel's metadata key of its publishers' QoS, as rosbag2 writes it (the MCAP `ros2`
profile; pliobot_msgs_py.ros.rosbag2_metadata formats the value)."""
TYPE_HASH_KEY = "topic_type_hash"
"""A channel's metadata key of its type's RIHS01 hash, as rosbag2's MCAP plugin writes it."""
ROSBAG2_METADATA_NAME = "rosbag2"
"""The MCAP metadata record rosbag2 writes once per file (key ROS_DISTRO)."""
PLIOBOT_METADATA_NAME = "pliobot"
"""The MCAP metadata record of what made a recording (pliobot_msgs_py.recorder_node): the
scenario, the project's version and commit."""
OUTCOME_METADATA_NAME = "pliobot_outcome"
"""The MCAP metadata record of how the run ended, added by pliobot-run once it is over
(pliobot_control.lab.graph.outcome.outcome_metadata)."""
