"""The fixed-layout CDR encoders and readers (pliobot_msgs_py.cdr) against rclpy's own
serialisation, an independent implementation of the same encoding: every encoder's bytes
deserialise (rclpy, and mcap_ros2 from a recording) to the message built with rclpy's types
from the same values, and every reader gives back exactly the values of the bytes rclpy writes,
or None for any other layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from pliobot_msgs_py.cdr import (
    ClockCdr,
    Float64Cdr,
    JointStateCdr,
    OdometryCdr,
    PoseStampedCdr,
    Vector3StampedCdr,
    all_finite,
)
from pliobot_msgs_py.mcap_io import McapTopicWriter, read_ros2_messages
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import yaw_setpoint_message

NS = 1_000_000_000
FRAMES = ["", "w", "wo", "wor", "worl", "world", "base_link", "a_longer_frame_id"]
"""Lengths of every remainder mod 4 and 8: each shifts the alignment of what follows."""


def _stamps(rng, n=5):
    return [0, 1, NS - 1, NS, 3 * NS + 7] + [
        int(rng.integers(0, 2**31)) * NS + int(rng.integers(0, NS)) for _ in range(n)
    ]


def _set_stamp(header, stamp_ns):
    header.stamp.sec, header.stamp.nanosec = divmod(stamp_ns, NS)


def _values(rng, n):
    """Random doubles of every magnitude, with signed zeros and a subnormal."""
    values = (rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, size=n)).tolist()
    values[0] = -0.0
    if n > 1:
        values[1] = 5e-324
    return values


def test_clock_and_float64():
    rng = np.random.default_rng(1)
    for stamp in _stamps(rng):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(stamp, NS)
        data = ClockCdr().encode(stamp)
        assert deserialize_message(data, Clock) == msg
        assert data == serialize_message(msg)  # no padding: every byte equal
    for value in _values(rng, 20) + [math.pi, -math.inf, math.inf]:
        decoded = deserialize_message(Float64Cdr().encode(value), Float64)
        assert decoded.data == value and math.copysign(1, decoded.data) == math.copysign(1, value)
        assert Float64Cdr().encode(value) == serialize_message(Float64(data=value))


@pytest.mark.parametrize("frame_id", FRAMES)
@pytest.mark.parametrize("child_frame_id", ["", "abc", "base_link", "abcdefg"])
def test_odometry_and_pose_stamped(frame_id, child_frame_id):
    rng = np.random.default_rng(len(frame_id) * 10 + len(child_frame_id))
    odom_cdr, pose_cdr = OdometryCdr(frame_id, child_frame_id), PoseStampedCdr(frame_id)
    for stamp in _stamps(rng):
        pose, twist = _values(rng, 7), _values(rng, 6)
        msg = Odometry()
        _set_stamp(msg.header, stamp)
        msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = pose
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = twist
        data = odom_cdr.encode(stamp, pose, twist)
        assert deserialize_message(data, Odometry) == msg
        assert len(data) == len(serialize_message(msg))
        assert odom_cdr.read(serialize_message(msg)) == (stamp, tuple(pose) + tuple(twist))
        msg.pose.covariance[7] = 1e-6  # another layout: not this one's zeros
        assert odom_cdr.read(serialize_message(msg)) is None
        assert OdometryCdr(frame_id + "x", child_frame_id).read(data) is None
        stamped = PoseStamped()
        stamped.header = msg.header
        stamped.pose = msg.pose.pose
        data = pose_cdr.encode(stamp, pose)
        assert deserialize_message(data, PoseStamped) == stamped
        assert len(data) == len(serialize_message(stamped))


@pytest.mark.parametrize("frame_id", FRAMES)
def test_vector3_stamped_encodes_and_reads(frame_id):
    rng = np.random.default_rng(len(frame_id))
    layout = Vector3StampedCdr(frame_id)
    for stamp in _stamps(rng):
        x, y, z = _values(rng, 3)
        msg = Vector3Stamped()
        _set_stamp(msg.header, stamp)
        msg.header.frame_id = frame_id
        msg.vector.x, msg.vector.y, msg.vector.z = x, y, z
        assert deserialize_message(layout.encode(stamp, x, y, z), Vector3Stamped) == msg
        assert layout.read(serialize_message(msg)) == (stamp, x, y, z)
        assert layout.read(layout.encode(stamp, x, y, z)) == (stamp, x, y, z)
    other = Vector3Stamped()
    other.header.frame_id = frame_id + "x"
    assert layout.read(serialize_message(other)) is None


def test_the_missions_setpoint_is_the_message_of_yaw_setpoint_message():
    layout = Vector3StampedCdr(contract.WORLD_FRAME)
    for stamp, yaw in ((0, 0.0), (1_000_000, -math.pi), (12_345_000_000, math.pi / 5)):
        assert deserialize_message(
            layout.encode(stamp, 0.0, 0.0, yaw), Vector3Stamped
        ) == yaw_setpoint_message(stamp, yaw)


JOINT_CASES = [
    (contract.ACTUATOR_NAMES, ("position", "velocity", "effort")),  # the sim's states
    (contract.ACTUATOR_NAMES, ("velocity",)),  # the controller's rates
    (contract.FOOT_NAMES, ("position", "effort")),  # the sim's foot contacts
    (("a",), ("effort",)),
    (("ab", "abc", "abcd", "abcde"), ("position",)),
    (("x" * 9,), ("position", "velocity")),
]


@pytest.mark.parametrize("frame_id", ["", "w", "world", "abcdefg"])
@pytest.mark.parametrize("names, fields", JOINT_CASES)
def test_joint_state_encodes_and_reads(names, fields, frame_id):
    rng = np.random.default_rng(len(names) * 7 + len(fields) + len(frame_id))
    layout = JointStateCdr(names, fields, frame_id=frame_id)
    for stamp in _stamps(rng):
        groups = [_values(rng, len(names)) for _ in fields]
        msg = JointState(name=list(names))
        _set_stamp(msg.header, stamp)
        msg.header.frame_id = frame_id
        for field, values in zip(fields, groups):
            setattr(msg, field, values)
        data = layout.encode(stamp, *groups)
        assert deserialize_message(data, JointState) == msg
        concatenated = tuple(v for values in groups for v in values)
        assert layout.read(data) == (stamp, concatenated)
        assert layout.read(serialize_message(msg)) == (stamp, concatenated)


def test_a_joint_state_of_another_layout_is_not_read():
    """Any other order, name, frame, field or length, or cut bytes: None (the nodes then read
    it with the general reader, cdr.cdr_joint_state, which accepts any order)."""
    layout = JointStateCdr(contract.ACTUATOR_NAMES, ("velocity",))
    names = list(contract.ACTUATOR_NAMES)
    good = JointState(name=names, velocity=[0.5] * 8)
    assert layout.read(serialize_message(good)) == (0, (0.5,) * 8)
    others = [
        JointState(name=names[::-1], velocity=[0.5] * 8),
        JointState(name=names[:-1] + ["leg4_p3"], velocity=[0.5] * 8),
        JointState(name=names, velocity=[0.5] * 7),
        JointState(name=names, position=[0.5] * 8, velocity=[0.5] * 8),
        JointState(name=names, velocity=[0.5] * 8, effort=[1.0] * 8),
        JointState(name=names[:7], velocity=[0.5] * 7),
    ]
    framed = JointState(name=names, velocity=[0.5] * 8)
    framed.header.frame_id = "world"
    others.append(framed)
    for msg in others:
        assert layout.read(serialize_message(msg)) is None, msg
    data = layout.encode(0, [0.5] * 8)
    for cut in (0, 3, 12, 100, len(data) - 1):
        assert layout.read(data[:cut]) is None
    big_endian = b"\x00\x00" + data[2:]
    assert layout.read(big_endian) is None


def test_encoders_refuse_wrong_lengths_and_negative_stamps():
    layout = JointStateCdr(contract.ACTUATOR_NAMES, ("velocity",))
    with pytest.raises(ValueError, match="7 values for a group of 8"):
        layout.encode(0, [0.0] * 7)
    with pytest.raises(ValueError, match="2 groups of values for a layout of 1"):
        layout.encode(0, [0.0] * 8, [0.0] * 8)
    with pytest.raises(ValueError, match="negative"):
        ClockCdr().encode(-1)
    with pytest.raises(ValueError, match="unknown JointState field"):
        JointStateCdr(contract.ACTUATOR_NAMES, ("speed",))


def test_all_finite():
    assert all_finite([0.0, -1e308, 1e308, 5e-324]) and all_finite([])
    for bad in (math.nan, math.inf, -math.inf):
        assert not all_finite([1.0, bad, 2.0])
    assert not all_finite([math.inf, -math.inf])


def test_a_recording_of_the_encoders_bytes_decodes_with_mcap_ros2(tmp_path):
    """What the nodes now publish, written as the recorder writes it, read back by mcap_ros2's
    decoder (what Foxglove follows) as the messages rclpy would have sent."""
    stamp = 2 * NS + 3_000_000
    pose, twist = [1.0, 2.0, 3.0, 0.0, 0.0, 0.6, 0.8], [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    states = [
        np.linspace(-1e-4, 1e-4, 8).tolist(),
        np.linspace(0, 7e-3, 8).tolist(),
        np.linspace(1, 2, 8).tolist(),
    ]
    feet = [[1e-5, 2e-5, 0.0, -1e-6], [0.0, 3e-3, 2.5e-3, 0.0]]
    states_cdr = JointStateCdr(contract.ACTUATOR_NAMES)
    feet_cdr = JointStateCdr(contract.FOOT_NAMES, ("position", "effort"))
    rates_cdr = JointStateCdr(contract.ACTUATOR_NAMES, ("velocity",))
    encoded = [  # (topic, bytes)
        (contract.CLOCK, ClockCdr().encode(stamp)),
        (
            contract.ODOM,
            OdometryCdr(contract.WORLD_FRAME, contract.BASE_FRAME).encode(stamp, pose, twist),
        ),
        (contract.POSE, PoseStampedCdr(contract.WORLD_FRAME).encode(stamp, pose)),
        (contract.YAW, Float64Cdr().encode(-2.5)),
        (contract.ACTUATOR_STATES, states_cdr.encode(stamp, *states)),
        (contract.FOOT_CONTACTS, feet_cdr.encode(stamp, *feet)),
        (contract.ACTUATOR_RATES, rates_cdr.encode(stamp, states[1])),
        (
            contract.YAW_SETPOINT,
            Vector3StampedCdr(contract.WORLD_FRAME).encode(stamp, 0.0, 0.0, 0.5),
        ),
    ]
    encoded = {topic.name: data for topic, data in encoded}
    path = tmp_path / "fixed.mcap"
    with McapTopicWriter(path) as writer:
        for name, data in encoded.items():
            writer.add_topic(name, contract.TOPICS_BY_NAME[name].type_name)
            writer.write(name, data, stamp)
    decoded = {topic: message for topic, _, message in read_ros2_messages(path)}
    assert set(decoded) == set(encoded)
    for name, data in encoded.items():
        _same(
            decoded[name], deserialize_message(data, contract.TOPICS_BY_NAME[name].msg_type), name
        )
    odom = decoded[contract.ODOM.name]
    assert (odom.header.frame_id, odom.child_frame_id) == ("world", "base_link")
    assert odom.header.stamp.sec == 2 and odom.header.stamp.nanosec == 3_000_000
    assert list(decoded[contract.ACTUATOR_STATES.name].name) == list(contract.ACTUATOR_NAMES)
    assert list(decoded[contract.FOOT_CONTACTS.name].effort) == feet[1]
    assert list(decoded[contract.FOOT_CONTACTS.name].velocity) == []
    assert decoded[contract.YAW_SETPOINT.name].vector.z == 0.5


def _same(got, expected, where: str) -> None:
    """An mcap_ros2 message (plain attributes) equals an rclpy one, field by field, exactly."""
    for field in expected.get_fields_and_field_types():
        want, have = getattr(expected, field), getattr(got, field)
        if hasattr(want, "get_fields_and_field_types"):
            _same(have, want, f"{where}.{field}")
        elif isinstance(want, (list, tuple)) or hasattr(want, "tolist"):
            want = want.tolist() if hasattr(want, "tolist") else list(want)
            assert len(have) == len(want), f"{where}.{field}"
            for a, b in zip(have, want):
                if hasattr(b, "get_fields_and_field_types"):
                    _same(a, b, f"{where}.{field}[]")
                else:
                    assert a == b, f"{where}.{field}"
        else:
            assert have == want, f"{where}.{field}: {have!r} != {want!r}"
