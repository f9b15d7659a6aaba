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

    from pliobot_msgs_py.mcap_io import McapTopicWriter
    from pliobot_msgs_py.ros import contract
    from pliobot_msgs_py.ros.convert import (
        array_to_joint_state,
        seconds_to_time,
        yaw_setpoint_message,
        yaw_to_quaternion,
    )

    with McapTopicWriter(path) as writer:
        for topic in (
            contract.ODOM,
            contract.YAW_SETPOINT,
            contract.ACTUATOR_RATES,
            contract.FOOT_CONTACTS,
            contract.PATH,
            contract.DIAGNOSTICS,
        ):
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
                writer.write(
                    contract.YAW_SETPOINT.name,
                    serialize_message(yaw_setpoint_message(t_ns, setpoints[i])),
                    t_ns,
                )
            rates = array_to_joint_state(velocity=np.arange(8) * 1e-3 + i * 1e-6, stamp=stamp)
            rates.name = list(reversed(rates.name))  # any order: the loader sorts by name
            rates.velocity = list(reversed(rates.velocity))
            writer.write(contract.ACTUATOR_RATES.name, serialize_message(rates), t_ns)
            feet = array_to_joint_state(
                position=-np.arange(4) * 1e-6 + i * 1e-7,
                effort=np.arange(4) * 1e-3 + i * 1e-6,
                stamp=stamp,
                names=contract.FOOT_NAMES,
            )
            feet.name, feet.position, feet.effort = (
                list(reversed(field)) for field in (feet.name, feet.position, feet.effort)
            )  # any order here too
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
    _write_run(
        path,
        t,
        x,
        y,
        yaw,
        setpoints,
        path_points=SQUARE,
        diagnostics=(DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.WARN),
    )
    run = recording.load_run(path)
    np.testing.assert_allclose(run.t_s, t, atol=1e-9)  # ns stamps
    np.testing.assert_array_equal(run.x_m, x)
    np.testing.assert_array_equal(run.y_m, y)
    np.testing.assert_array_equal(run.z_m, np.full_like(t, 0.004))
    np.testing.assert_allclose(run.yaw_rad, yaw, atol=1e-14)  # through a quaternion and back
    np.testing.assert_allclose(run.setpoint_t_s, t, atol=1e-9)
    np.testing.assert_array_equal(run.yaw_setpoint_rad, setpoints)
    assert run.actuator_rates_m_per_s.shape == (len(t), 8)
    np.testing.assert_allclose(
        run.actuator_rates_m_per_s[3], np.arange(8) * 1e-3 + 3e-6, rtol=0, atol=1e-18
    )
    np.testing.assert_array_equal(run.path_xy_m, np.array(SQUARE))
    np.testing.assert_allclose(run.contacts_t_s, t, atol=1e-9)
    np.testing.assert_array_equal(run.foot_normal_force_n[3], np.arange(4) * 1e-3 + 3e-6)
    np.testing.assert_array_equal(run.foot_height_m[3], -np.arange(4) * 1e-6 + 3e-7)
    assert run.diagnostics_by_level == {"OK": 1, "WARN": 2, "ERROR": 0, "STALE": 0}
    schedule = metrics.setpoint_schedule(run.setpoint_t_s, run.yaw_setpoint_rad)
    assert np.ravel(schedule) == pytest.approx([0.0, 0.0, 0.1, math.degrees(1.5)], abs=1e-9)


def test_load_run_without_odometry_is_refused(tmp_path):
    from pliobot_msgs_py.mcap_io import McapTopicWriter
    from pliobot_msgs_py.ros import contract

    path = tmp_path / "empty.mcap"
    with McapTopicWriter(path) as writer:
        writer.add_topic(contract.ODOM.name, contract.ODOM.type_name)
    with pytest.raises(ValueError, match="/pliobot/odom"):
        recording.load_run(path)


def _write_node_layouts(path, ticks, nan_at=None, other_layout_at=None):
    """A recording as the graph's nodes write it (pliobot_msgs_py.cdr's fixed layouts), in the
    recorder's order, ticks a millisecond apart; `nan_at` puts a NaN into that tick's actuator
    positions, `other_layout_at` sends that tick's rates with their names reversed."""
    from rclpy.serialization import serialize_message

    from pliobot_msgs_py.cdr import JointStateCdr, OdometryCdr, Vector3StampedCdr
    from pliobot_msgs_py.mcap_io import McapTopicWriter
    from pliobot_msgs_py.ros import contract
    from pliobot_msgs_py.ros.convert import array_to_joint_state, seconds_to_time

    rng = np.random.default_rng(3)
    odom = OdometryCdr(contract.WORLD_FRAME, contract.BASE_FRAME)
    states = JointStateCdr(contract.ACTUATOR_NAMES)
    rates = JointStateCdr(contract.ACTUATOR_NAMES, ("velocity",))
    feet = JointStateCdr(contract.FOOT_NAMES, ("position", "effort"))
    setpoint = Vector3StampedCdr(contract.WORLD_FRAME)
    with McapTopicWriter(path) as writer:
        for topic in (
            contract.ODOM,
            contract.ACTUATOR_STATES,
            contract.FOOT_CONTACTS,
            contract.ACTUATOR_RATES,
            contract.YAW_SETPOINT,
        ):
            writer.add_topic(topic.name, topic.type_name)
        for k in range(ticks):
            t_ns = k * 1_000_000
            q = rng.standard_normal(4)
            q /= np.linalg.norm(q)
            writer.write(
                contract.ODOM.name,
                odom.encode(t_ns, [*rng.standard_normal(3) * 1e-2, *q], rng.standard_normal(6)),
                t_ns,
            )
            positions = rng.uniform(-1e-4, 1e-4, 8)
            if k == nan_at:
                positions[5] = math.nan
            writer.write(
                contract.ACTUATOR_STATES.name,
                states.encode(t_ns, positions, rng.standard_normal(8), rng.standard_normal(8)),
                t_ns,
            )
            writer.write(
                contract.FOOT_CONTACTS.name,
                feet.encode(t_ns, rng.uniform(0, 1e-4, 4), rng.uniform(0, 1e-2, 4)),
                t_ns,
            )
            velocity = rng.uniform(-0.01, 0.01, 8)
            if k == other_layout_at:
                msg = array_to_joint_state(velocity=velocity, stamp=seconds_to_time(t_ns * 1e-9))
                msg.name, msg.velocity = list(reversed(msg.name)), list(reversed(msg.velocity))
                data = serialize_message(msg)
            else:
                data = rates.encode(t_ns, velocity)
            writer.write(contract.ACTUATOR_RATES.name, data, t_ns)
            writer.write(
                contract.YAW_SETPOINT.name,
                setpoint.encode(t_ns, 0.0, 0.0, rng.uniform(-3, 3)),
                t_ns,
            )


def test_the_fixed_layout_reads_give_the_general_readers_arrays_bit_for_bit(tmp_path):
    """The nodes' own layouts read from their bytes, one of another layout decoded: the same
    RunData as mcap's reader and the general decoder give for every message."""
    import dataclasses

    path = tmp_path / "nodes.mcap"
    _write_node_layouts(path, 3000, other_layout_at=1234)
    fast, reference = recording.load_run(path), recording.load_run(path, decode_all=True)
    for field in dataclasses.fields(fast):
        a, b = getattr(fast, field.name), getattr(reference, field.name)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape, field.name
            assert np.array_equal(a, b), field.name
        elif field.name != "source":
            assert a == b, field.name
    assert len(fast.t_s) == 3000 and fast.actuator_rates_m_per_s.shape == (3000, 8)


def test_a_non_finite_value_is_refused_as_by_the_general_reader(tmp_path):
    path = tmp_path / "nan.mcap"
    _write_node_layouts(path, 50, nan_at=20)
    with pytest.raises(Exception) as fast:
        recording.load_run(path)
    with pytest.raises(Exception) as reference:
        recording.load_run(path, decode_all=True)
    assert type(fast.value) is type(reference.value) and str(fast.value) == str(reference.value)
    assert "not finite" in str(fast.value)
