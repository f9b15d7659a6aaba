"""Reading fields straight from CDR bytes (pliobot_msgs_py.cdr) against rclpy's own
serialisation: what the recorder and the controller read without deserialising."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from pliobot_msgs_py.cdr import (
    cdr_joint_state,
    cdr_leading_stamp_ns,
    cdr_odometry_pose,
    cdr_vector3_stamped,
)
from pliobot_msgs_py.ros.convert import quaternion_to_yaw


@pytest.mark.parametrize(
    "frame_id, child_frame_id",
    [
        ("world", "base_link"),
        ("", ""),
        ("a", "bb"),
        ("map_frame_long", "x"),
        ("abc", "defg"),
    ],
)
def test_odometry_pose_matches_rclpy_serialisation(frame_id, child_frame_id):
    """Frame ids of every length mod 4 and 8 shift the pose's alignment; values exact."""
    rng = np.random.default_rng(len(frame_id) * 7 + len(child_frame_id))
    for _ in range(20):
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = (
            int(rng.integers(0, 2**31)),
            int(rng.integers(0, 10**9)),
        )
        values = rng.normal(size=7).tolist()
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = values[:3]
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = values[3:]
        msg.pose.covariance = rng.normal(size=36)  # what follows must not matter
        data = serialize_message(msg)
        pose = cdr_odometry_pose(data)
        assert (pose.x, pose.y, pose.z, pose.qx, pose.qy, pose.qz, pose.qw) == tuple(values)
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        assert pose.stamp_ns == stamp_ns == cdr_leading_stamp_ns(data)
        assert quaternion_to_yaw(pose.orientation) == quaternion_to_yaw(p.orientation)


def test_truncated_odometry_is_refused_naming_the_problem():
    data = serialize_message(Odometry())
    with pytest.raises(ValueError, match="too short"):
        cdr_odometry_pose(data[:12])
    header_only = data[: 4 + 8 + 4 + 1 + 3 + 4 + 1 + 3]  # stamp and two empty frame ids
    with pytest.raises(ValueError, match="ends inside its pose"):
        cdr_odometry_pose(header_only)


@pytest.mark.parametrize("frame_id", ["", "w", "wo", "wor", "world", "a_longer_frame"])
def test_joint_state_and_vector3_stamped_match_rclpy_serialisation(frame_id):
    """Frame ids and names of every length mod 4 and 8 shift the alignment; sequences of
    different lengths (the sim reads 8 velocities, a malformed command 7); values exact."""
    from geometry_msgs.msg import Vector3Stamped
    from sensor_msgs.msg import JointState

    rng = np.random.default_rng(len(frame_id))
    for n_names, n_pos, n_vel, n_eff in ((8, 8, 8, 8), (8, 0, 8, 0), (3, 2, 7, 1), (0, 0, 0, 0)):
        msg = JointState()
        msg.header.frame_id = frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = (
            int(rng.integers(0, 2**31)),
            int(rng.integers(0, 10**9)),
        )
        msg.name = ["n" * int(rng.integers(1, 9)) + str(i) for i in range(n_names)]
        msg.position, msg.velocity, msg.effort = (
            rng.normal(size=k).tolist() for k in (n_pos, n_vel, n_eff)
        )
        view = cdr_joint_state(serialize_message(msg))
        assert view.stamp_ns == msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        assert (view.frame_id, view.name) == (frame_id, list(msg.name))
        assert (view.position, view.velocity, view.effort) == (
            list(msg.position),
            list(msg.velocity),
            list(msg.effort),
        )
        setpoint = Vector3Stamped()
        setpoint.header.frame_id = frame_id
        setpoint.header.stamp = msg.header.stamp
        setpoint.vector.x, setpoint.vector.y, setpoint.vector.z = rng.normal(size=3).tolist()
        assert cdr_vector3_stamped(serialize_message(setpoint)) == (
            view.stamp_ns,
            frame_id,
            setpoint.vector.x,
            setpoint.vector.y,
            setpoint.vector.z,
        )
    data = serialize_message(JointState(name=["a"], velocity=[1.0]))
    for cut in (3, 10, 30, 44):  # inside: the header, the stamp, the name, the velocity
        with pytest.raises((ValueError, struct.error)):
            cdr_joint_state(data[:cut])
