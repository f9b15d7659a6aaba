"""Every contract type through real rclpy in-process, and through an MCAP file and back."""

import math
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import Odometry, Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from pliobot_msgs_py.mcap_io import McapTopicWriter, read_ros2_messages
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import (
    ContractError,
    array_to_joint_state,
    joint_state_to_array,
    yaw_setpoint_from_message,
    yaw_setpoint_message,
    yaw_to_quaternion,
)


def _sample(topic: contract.Topic):
    """A message of the topic's type with distinctive, non-default content."""
    stamp = Time(sec=12, nanosec=345_000_000)
    t = topic.msg_type
    if t is Clock:
        return Clock(clock=stamp)
    if t is Odometry:
        msg = Odometry()
        msg.header.stamp, msg.header.frame_id = stamp, contract.WORLD_FRAME
        msg.child_frame_id = contract.BASE_FRAME
        msg.pose.pose.position.x, msg.pose.pose.position.y = 0.0123, -0.0045
        msg.pose.pose.orientation = yaw_to_quaternion(0.7)
        msg.twist.twist.linear.x = 0.08
        return msg
    if t is PoseStamped:
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = stamp, contract.WORLD_FRAME
        msg.pose.position.z = 0.004
        msg.pose.orientation = yaw_to_quaternion(-1.2)
        return msg
    if t is Float64:
        return Float64(data=math.pi / 3)
    if t is String:
        return String(data='<?xml version="1.0"?>\n<robot name="sample"/>')
    if t is Vector3Stamped:
        return yaw_setpoint_message(12_345_000_000, -math.pi / 5)
    if t.__name__ == "JointState":
        return array_to_joint_state(
            np.linspace(-1e-4, 1e-4, 8), np.linspace(0, 7e-3, 8), np.linspace(0.1, 0.8, 8), stamp
        )
    if t is Path:
        msg = Path()
        msg.header.frame_id = contract.WORLD_FRAME
        for x in (0.0, 0.05, 0.1):
            pose = PoseStamped()
            pose.header.frame_id = contract.WORLD_FRAME
            pose.pose.position.x = x
            msg.poses.append(pose)
        return msg
    if t is DiagnosticArray:
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        msg.status.append(
            DiagnosticStatus(
                level=DiagnosticStatus.WARN,
                name="pliobot_sim",
                message="refused command",
                values=[KeyValue(key="field", value="velocity")],
            )
        )
        return msg
    raise AssertionError(f"no sample for {t}")


def test_every_contract_topic_publishes_and_receives(ros_context):
    import rclpy

    node = rclpy.create_node("contract_probe", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    received: dict[str, object] = {}
    publishers = {}
    for topic in contract.TOPICS:
        node.create_subscription(
            topic.msg_type,
            topic.name,
            lambda msg, name=topic.name: received.setdefault(name, msg),
            topic.qos,
        )
        publishers[topic.name] = node.create_publisher(topic.msg_type, topic.name, topic.qos)
    samples = {topic.name: _sample(topic) for topic in contract.TOPICS}
    deadline = time.monotonic() + 10.0
    while len(received) < len(samples) and time.monotonic() < deadline:
        for name, pub in publishers.items():
            if name not in received:
                pub.publish(samples[name])
        executor.spin_once(timeout_sec=0.02)
    executor.shutdown()
    node.destroy_node()
    assert sorted(received) == sorted(samples)
    for name, msg in samples.items():
        assert received[name] == msg, name


def test_type_names_are_ros2_resource_names():
    assert contract.ODOM.type_name == "nav_msgs/msg/Odometry"
    assert contract.ACTUATOR_RATES.type_name == "sensor_msgs/msg/JointState"
    assert contract.CLOCK.type_name == "rosgraph_msgs/msg/Clock"


def test_mcap_with_contract_schemas_decodes_through_mcap_ros2(tmp_path):
    path = tmp_path / "contract.mcap"
    samples = {topic.name: _sample(topic) for topic in contract.TOPICS}
    with McapTopicWriter(path) as writer:
        for i, topic in enumerate(contract.TOPICS):
            writer.add_topic(topic.name, topic.type_name)
            writer.write(topic.name, serialize_message(samples[topic.name]), log_time_ns=1000 + i)
    decoded = {topic: msg for topic, _, msg in read_ros2_messages(path)}
    assert sorted(decoded) == sorted(samples)
    odom = decoded[contract.ODOM.name]
    assert odom.child_frame_id == "base_link"
    assert odom.pose.pose.position.x == pytest.approx(0.0123, abs=0)
    assert odom.pose.pose.orientation.z == pytest.approx(math.sin(0.35), abs=1e-15)
    rates = decoded[contract.ACTUATOR_RATES.name]
    assert list(rates.name) == list(contract.ACTUATOR_NAMES)
    np.testing.assert_array_equal(
        rates.velocity, joint_state_to_array(samples[contract.ACTUATOR_RATES.name])
    )
    assert decoded[contract.CLOCK.name].clock.nanosec == 345_000_000
    assert decoded[contract.PATH.name].poses[2].pose.position.x == 0.1
    diag = decoded[contract.DIAGNOSTICS.name].status[0]
    assert diag.values[0].key == "field" and diag.message == "refused command"
    assert decoded[contract.YAW.name].data == math.pi / 3
    setpoint = decoded[contract.YAW_SETPOINT.name]
    assert (setpoint.header.stamp.sec, setpoint.header.stamp.nanosec, setpoint.vector.z) == (
        12,
        345_000_000,
        -math.pi / 5,
    )


@pytest.mark.parametrize(
    "field, value, fragment",
    [
        ("frame", "map", "field 'header.frame_id' is 'map'"),
        ("x", 0.1, "a rotation about z alone"),
        ("z", math.nan, "field 'vector.z' is nan, not finite"),
        ("z", math.inf, "field 'vector.z' is inf, not finite"),
        ("z", 1e9, "field 'vector.z' = 1000000000.0 rad is outside [-pi, pi]"),
        ("z", math.pi + 1e-12, "is outside [-pi, pi]"),
    ],
)
def test_a_yaw_setpoint_is_a_stamped_rotation_about_z_within_pi(field, value, fragment):
    """The stamped setpoint's checks: frame world, (0, 0, psi), psi finite in [-pi, pi]."""
    assert yaw_setpoint_from_message(yaw_setpoint_message(7_000_000, math.pi)) == (
        7_000_000,
        math.pi,
    )
    msg = yaw_setpoint_message(7_000_000, 0.5)
    if field == "frame":
        msg.header.frame_id = value
    else:
        setattr(msg.vector, field, value)
    with pytest.raises(
        ContractError,
        match=fragment.replace("[", r"\[")
        .replace("]", r"\]")
        .replace("(", r"\(")
        .replace(")", r"\)"),
    ):
        yaw_setpoint_from_message(msg)
