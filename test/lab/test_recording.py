"""The MCAP reader: a recording written message by message reads back as the same arrays."""

import math

import numpy as np
import pytest

from pliobot_control.lab import metrics, recording

SQUARE = [(0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (0.0, 0.1)]


def _write_run(path, t, x, y, yaw, setpoints=None, path_points=None, diagnostics=()):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry, Path
    from rclpy.serialization import serialize_message

    from pliobot_msgs_py import contract
    from pliobot_msgs_py.convert import (
        array_to_joint_state, seconds_to_time, yaw_setpoint_message, yaw_to_quaternion,
    )
    from pliobot_msgs_py.mcap_io import McapTopicWriter

    with McapTopicWriter(path) as writer:
        for topic in (contract.ODOM, contract.YAW_SETPOINT, contract.ACTUATOR_RATES,
                      contract.FOOT_CONTACTS, contract.PATH, contract.DIAGNOSTICS):
            writer.add_topic(topic.name, topic.type_name)
        if path_points is not None:
            msg = Path()
            msg.header.frame_id = contract.WORLD_FRAME
            for px, py in path_points:
                pose = PoseStamped()
                pose.pose.position.x, pose.pose.position.y = px, py
                msg.poses.append(pose)
            writer.write(contract.PATH.name, serialize_message(msg), 0)
        for i, ti in enumerate(t):
            stamp = seconds_to_time(ti)
            t_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
            odom = Odometry()
            odom.header.stamp, odom.header.frame_id = stamp, contract.WORLD_FRAME
            odom.pose.pose.position.x, odom.pose.pose.position.y = x[i], y[i]
            odom.pose.pose.position.z = 0.004
            odom.pose.pose.orientation = yaw_to_quaternion(yaw[i])
            writer.write(contract.ODOM.name, serialize_message(odom), t_ns)
            if setpoints is not None:
                writer.write(contract.YAW_SETPOINT.name,
                             serialize_message(yaw_setpoint_message(t_ns, setpoints[i])), t_ns)
            rates = array_to_joint_state(velocity=np.arange(8) * 1e-3 + i * 1e-6, stamp=stamp)
            rates.name = list(reversed(rates.name))       # any order: the loader sorts by name
            rates.velocity = list(reversed(rates.velocity))
            writer.write(contract.ACTUATOR_RATES.name, serialize_message(rates), t_ns)
            feet = array_to_joint_state(position=-np.arange(4) * 1e-6 + i * 1e-7,
                                        effort=np.arange(4) * 1e-3 + i * 1e-6, stamp=stamp,
                                        names=contract.FOOT_NAMES)
            feet.name, feet.position, feet.effort = (list(reversed(field)) for field in (
                feet.name, feet.position, feet.effort))   # any order here too
            writer.write(contract.FOOT_CONTACTS.name, serialize_message(feet), t_ns)
        for level in diagnostics:
            array = DiagnosticArray()
            array.status.append(DiagnosticStatus(level=level, name="probe", message="m"))
            writer.write(contract.DIAGNOSTICS.name, serialize_message(array), 0)


def test_load_run_round_trip(tmp_path):
    from diagnostic_msgs.msg import DiagnosticStatus

    t = np.arange(0.0, 0.2, 0.01)
    x, y = 0.01 * t, -0.002 * t
    yaw = np.linspace(-3.0, 3.0, len(t))
    setpoints = np.where(t < 0.1, 0.0, 1.5)
    path = tmp_path / "run.mcap"
    _write_run(path, t, x, y, yaw, setpoints, path_points=SQUARE,
               diagnostics=(DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.WARN))
    run = recording.load_run(path)
    np.testing.assert_allclose(run.t_s, t, atol=1e-9)        # ns stamps
    np.testing.assert_array_equal(run.x_m, x)
    np.testing.assert_array_equal(run.y_m, y)
    np.testing.assert_array_equal(run.z_m, np.full_like(t, 0.004))
    np.testing.assert_allclose(run.yaw_rad, yaw, atol=1e-14)  # through a quaternion and back
    np.testing.assert_allclose(run.setpoint_t_s, t, atol=1e-9)
    np.testing.assert_array_equal(run.yaw_setpoint_rad, setpoints)
    assert run.actuator_rates_m_per_s.shape == (len(t), 8)
    np.testing.assert_allclose(run.actuator_rates_m_per_s[3], np.arange(8) * 1e-3 + 3e-6,
                               rtol=0, atol=1e-18)
    np.testing.assert_array_equal(run.path_xy_m, np.array(SQUARE))
    np.testing.assert_allclose(run.contacts_t_s, t, atol=1e-9)
    np.testing.assert_array_equal(run.foot_normal_force_n[3], np.arange(4) * 1e-3 + 3e-6)
    np.testing.assert_array_equal(run.foot_height_m[3], -np.arange(4) * 1e-6 + 3e-7)
    assert run.diagnostics_by_level == {"OK": 1, "WARN": 2, "ERROR": 0, "STALE": 0}
    schedule = metrics.setpoint_schedule(run.setpoint_t_s, run.yaw_setpoint_rad)
    assert np.ravel(schedule) == pytest.approx([0.0, 0.0, 0.1, math.degrees(1.5)], abs=1e-9)


def test_load_run_without_odometry_is_refused(tmp_path):
    from pliobot_msgs_py import contract
    from pliobot_msgs_py.mcap_io import McapTopicWriter

    path = tmp_path / "empty.mcap"
    with McapTopicWriter(path) as writer:
        writer.add_topic(contract.ODOM.name, contract.ODOM.type_name)
    with pytest.raises(ValueError, match="/pliobot/odom"):
        recording.load_run(path)

