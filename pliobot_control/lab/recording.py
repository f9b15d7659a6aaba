"""Read a run's MCAP recording into `RunData`, the arrays the metrics judge.

    run = load_run("out/square-trot.mcap")
    summary = pliobot_control.lab.judge.summarize(run, "square-trot")

Only what was recorded counts: the sim's odometry, actuator states and foot contacts, the
mission's setpoints (geometry_msgs/Vector3Stamped, timed by their stamp; std_msgs/Float64 in
recordings made before the setpoint was stamped, timed by their log time) and path, the
commanded actuator rates and the diagnostics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pliobot_msgs_py import contract
from pliobot_msgs_py.convert import joint_state_to_array, quaternion_to_yaw, time_to_ns
from pliobot_msgs_py.mcap_io import read_ros2_messages
from pliobot_msgs_py.names import ACTUATOR_NAMES, FOOT_NAMES

from pliobot_control.lab.metrics import tilt_rad
from pliobot_control.lab.run_data import DIAGNOSTIC_LEVELS, RunData

TOPICS = (contract.ODOM.name, contract.YAW_SETPOINT.name, contract.ACTUATOR_RATES.name,
          contract.ACTUATOR_STATES.name, contract.FOOT_CONTACTS.name, contract.PATH.name,
          contract.DIAGNOSTICS.name)
"""The topics `load_run` reads; the others in a recording are skipped."""


def _level_name(level) -> str:
    """A DiagnosticStatus level (int, or bytes as rclpy spells `byte`) -> 'OK', 'WARN', ..."""
    if isinstance(level, (bytes, bytearray)):
        level = level[0]
    level = int(level)
    return DIAGNOSTIC_LEVELS[level] if 0 <= level < len(DIAGNOSTIC_LEVELS) else str(level)


def load_run(path: str | Path) -> RunData:
    """Read a run's MCAP recording into `RunData`; /pliobot/odom must be present.

    Samples are sorted by their stamp (stable), so a recording whose log order differs from
    stamp order still gives monotonic time axes.
    """
    odom, setpoints, rates, rate_stamps, positions, state_stamps = [], [], [], [], [], []
    contact_stamps, normal_forces, heights = [], [], []
    path_xy = np.empty((0, 2))
    levels = {level: 0 for level in DIAGNOSTIC_LEVELS}
    for topic, log_time_ns, msg in read_ros2_messages(path, list(TOPICS)):
        if topic == contract.ODOM.name:
            p = msg.pose.pose.position
            q = msg.pose.pose.orientation
            odom.append((time_to_ns(msg.header.stamp), p.x, p.y, p.z, quaternion_to_yaw(q),
                         tilt_rad(q.x, q.y, q.z, q.w)))
        elif topic == contract.YAW_SETPOINT.name:
            if hasattr(msg, "vector"):       # geometry_msgs/Vector3Stamped: stamped, psi = z
                setpoints.append((time_to_ns(msg.header.stamp), float(msg.vector.z)))
            else:                            # std_msgs/Float64 (older recordings): log time
                setpoints.append((int(log_time_ns), float(msg.data)))
        elif topic == contract.ACTUATOR_RATES.name:
            rate_stamps.append(time_to_ns(msg.header.stamp))
            rates.append(joint_state_to_array(msg, "velocity", topic=topic))
        elif topic == contract.ACTUATOR_STATES.name:
            state_stamps.append(time_to_ns(msg.header.stamp))
            positions.append(joint_state_to_array(msg, "position", topic=topic))
        elif topic == contract.FOOT_CONTACTS.name:
            contact_stamps.append(time_to_ns(msg.header.stamp))
            normal_forces.append(joint_state_to_array(msg, "effort", FOOT_NAMES, topic))
            heights.append(joint_state_to_array(msg, "position", FOOT_NAMES, topic))
        elif topic == contract.PATH.name:
            path_xy = np.array([(pose.pose.position.x, pose.pose.position.y)
                                for pose in msg.poses], dtype=float).reshape(-1, 2)
        elif topic == contract.DIAGNOSTICS.name:
            for status in msg.status:
                name = _level_name(status.level)
                levels[name] = levels.get(name, 0) + 1
    if not odom:
        raise ValueError(f"{path}: no {contract.ODOM.name} messages; cannot judge the run")
    odom_array = np.array(odom, dtype=float)
    odom_array = odom_array[np.argsort(odom_array[:, 0], kind="stable")]
    set_array = np.array(setpoints, dtype=float).reshape(-1, 2)
    set_array = set_array[np.argsort(set_array[:, 0], kind="stable")]
    order = np.argsort(np.array(rate_stamps, dtype=np.int64), kind="stable")
    rate_array = np.array(rates, dtype=float).reshape(-1, len(ACTUATOR_NAMES))[order]
    state_order = np.argsort(np.array(state_stamps, dtype=np.int64), kind="stable")
    contact_order = np.argsort(np.array(contact_stamps, dtype=np.int64), kind="stable")
    feet = len(FOOT_NAMES)
    return RunData(
        t_s=odom_array[:, 0] * 1e-9, x_m=odom_array[:, 1], y_m=odom_array[:, 2],
        z_m=odom_array[:, 3], yaw_rad=odom_array[:, 4], tilt_rad=odom_array[:, 5],
        setpoint_t_s=set_array[:, 0] * 1e-9, yaw_setpoint_rad=set_array[:, 1],
        rates_t_s=np.array(rate_stamps, dtype=float)[order] * 1e-9,
        actuator_rates_m_per_s=rate_array, path_xy_m=path_xy,
        states_t_s=np.array(state_stamps, dtype=float)[state_order] * 1e-9,
        actuator_position_m=np.array(positions, dtype=float).reshape(
            -1, len(ACTUATOR_NAMES))[state_order],
        contacts_t_s=np.array(contact_stamps, dtype=float)[contact_order] * 1e-9,
        foot_normal_force_n=np.array(normal_forces, dtype=float).reshape(-1, feet)[contact_order],
        foot_height_m=np.array(heights, dtype=float).reshape(-1, feet)[contact_order],
        diagnostics_by_level=levels, source=str(path))

