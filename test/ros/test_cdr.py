"""Reading fields straight from CDR bytes (pliobot_msgs_py.mcap_io) against rclpy's own
serialisation: what the recorder and the controller read without deserialising."""

from __future__ import annotations

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from pliobot_msgs_py.convert import quaternion_to_yaw
from pliobot_msgs_py.mcap_io import cdr_leading_stamp_ns, cdr_odometry_pose


@pytest.mark.parametrize("frame_id, child_frame_id", [
    ("world", "base_link"), ("", ""), ("a", "bb"), ("map_frame_long", "x"), ("abc", "defg"),
])
def test_odometry_pose_matches_rclpy_serialisation(frame_id, child_frame_id):
    """Frame ids of every length mod 4 and 8 shift the pose's alignment; values exact."""
    rng = np.random.default_rng(len(frame_id) * 7 + len(child_frame_id))
    for _ in range(20):
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = frame_id, child_frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(0, 2**31)), int(
            rng.integers(0, 10**9))
        values = rng.normal(size=7).tolist()
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = values[:3]
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = values[3:]
        msg.pose.covariance = rng.normal(size=36)        # what follows must not matter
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
    header_only = data[:4 + 8 + 4 + 1 + 3 + 4 + 1 + 3]   # stamp and two empty frame ids
    with pytest.raises(ValueError, match="ends inside its pose"):
        cdr_odometry_pose(header_only)
