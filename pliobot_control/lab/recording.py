"""Read a run's MCAP recording into `RunData`, the arrays the metrics judge.

    run = load_run("out/square-trot.mcap")
    summary = pliobot_control.lab.judge.summarize(run, "square-trot")

Only what was recorded counts: the sim's odometry, actuator states and foot contacts, the
mission's setpoints (geometry_msgs/Vector3Stamped, timed by their stamp; std_msgs/Float64 in
recordings made before the setpoint was stamped, timed by their log time) and path, the
commanded actuator rates and the diagnostics.

The per-tick messages the graph's nodes write (pliobot_msgs_py.cdr's fixed layouts: frame ids,
names and sequence lengths as the nodes send them, finite values) are read straight from their
CDR bytes, one `unpack_from` each, and the chunks by pliobot_msgs_py.mcap_io.iter_raw_messages;
any other message (another writer's layout, names in another order, a non-finite value) goes
through the general decoder (mcap_ros2). `decode_all=True` reads the file the slow way, mcap's
reader and the general decoder for every message: the two give the same arrays to the last bit
(test_recording), the fast path about six times faster (0.56 s against 3.1 s for a 12 s run's
96,000 messages).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from pliobot_control.lab.metrics import tilt_rad
from pliobot_control.lab.run_data import DIAGNOSTIC_LEVELS, RunData
from pliobot_msgs_py import graph_cdr
from pliobot_msgs_py.cdr import XYZW, all_finite
from pliobot_msgs_py.mcap_io import iter_raw_messages
from pliobot_msgs_py.names import (
    ACTUATOR_NAMES,
    ACTUATOR_RATES_TOPIC,
    ACTUATOR_STATES_TOPIC,
    DIAGNOSTICS_TOPIC,
    FOOT_CONTACTS_TOPIC,
    FOOT_NAMES,
    ODOM_TOPIC,
    PATH_TOPIC,
    YAW_SETPOINT_TOPIC,
)
from pliobot_msgs_py.ros.convert import joint_state_to_array, quaternion_to_yaw, time_to_ns

TOPICS = (
    ODOM_TOPIC,
    YAW_SETPOINT_TOPIC,
    ACTUATOR_RATES_TOPIC,
    ACTUATOR_STATES_TOPIC,
    FOOT_CONTACTS_TOPIC,
    PATH_TOPIC,
    DIAGNOSTICS_TOPIC,
)
"""The topics `load_run` reads; the others in a recording are skipped."""


def _level_name(level) -> str:
    """A DiagnosticStatus level (int, or bytes as rclpy spells `byte`) -> 'OK', 'WARN', ..."""
    if isinstance(level, (bytes, bytearray)):
        level = level[0]
    level = int(level)
    return DIAGNOSTIC_LEVELS[level] if 0 <= level < len(DIAGNOSTIC_LEVELS) else str(level)


def _messages(path, library_reader: bool = False):
    """(topic, log time, CDR bytes, decode) of every message of TOPICS in log-time order (ties
    in file order): mcap_io.iter_raw_messages, or with `library_reader` mcap's own reader.
    `decode()` gives the message decoded (mcap_ros2), one decoder per schema."""
    decoders: dict = {}
    factory = DecoderFactory()

    def decoder_for(channel):
        decoder = decoders.get(channel.schema_id)
        if decoder is None:
            decoder = decoders[channel.schema_id] = factory.decoder_for(
                channel.message_encoding, summary.schemas[channel.schema_id]
            )
        return decoder

    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if library_reader or summary is None:
            messages = (
                (c, m.log_time, m.data)
                for _, c, m in reader.iter_messages(topics=list(TOPICS), log_time_order=True)
            )
        else:
            messages = (
                (m.channel, m.log_time, m.data) for m in iter_raw_messages(stream, summary, TOPICS)
            )
        for channel, log_time, data in messages:

            def decode(channel=channel, data=data):
                return decoder_for(channel)(bytes(data))

            yield channel.topic, log_time, data, decode


def _read_fixed(topic: str, data: bytes):
    """(kind, stamp_ns, values) of a per-tick message in the nodes' own layout with finite
    values, else None (the caller decodes it: the general path, and its errors)."""
    if topic == ODOM_TOPIC:
        kind, got = "odom", graph_cdr.ODOM.read(data)
    elif topic == ACTUATOR_RATES_TOPIC:
        kind, got = "rates", graph_cdr.ACTUATOR_RATES.read(data)
    elif topic == ACTUATOR_STATES_TOPIC:
        kind, got = "states", graph_cdr.ACTUATOR_STATES.read(data)
    elif topic == FOOT_CONTACTS_TOPIC:
        kind, got = "feet", graph_cdr.FOOT_CONTACTS.read(data)
    elif topic == YAW_SETPOINT_TOPIC:
        setpoint = graph_cdr.YAW_SETPOINT.read(data)
        kind, got = "setpoint", None if setpoint is None else (setpoint[0], setpoint[1:])
    else:
        return None
    if got is None or not all_finite(got[1]):
        return None
    return kind, got[0], got[1]


def load_run(path: str | Path, decode_all: bool = False) -> RunData:
    """Read a run's MCAP recording into `RunData`; /pliobot/odom must be present.

    Samples are sorted by their stamp (stable), so a recording whose log order differs from
    stamp order still gives monotonic time axes. `decode_all` reads every message with mcap's
    own reader and decodes it with the general decoder: the reference of the fast path (module
    docstring).
    """
    odom, setpoints, rates, rate_stamps, positions, state_stamps = [], [], [], [], [], []
    contact_stamps, normal_forces, heights = [], [], []
    path_xy = np.empty((0, 2))
    levels = {level: 0 for level in DIAGNOSTIC_LEVELS}
    for topic, log_time_ns, data, decode in _messages(path, library_reader=decode_all):
        if not decode_all:  # the fixed layouts; None: another layout, decode it
            fixed = _read_fixed(topic, data)
            if fixed is not None:
                kind, stamp_ns, values = fixed
                if kind == "odom":
                    px, py, pz, qx, qy, qz, qw = values[:7]
                    odom.append(
                        (
                            stamp_ns,
                            px,
                            py,
                            pz,
                            quaternion_to_yaw(XYZW(qx, qy, qz, qw)),
                            tilt_rad(qx, qy, qz, qw),
                        )
                    )
                elif kind == "setpoint":
                    setpoints.append((stamp_ns, values[2]))
                elif kind == "rates":
                    rate_stamps.append(stamp_ns)
                    rates.append(values)
                elif kind == "states":
                    state_stamps.append(stamp_ns)
                    positions.append(values[:8])
                else:
                    contact_stamps.append(stamp_ns)
                    heights.append(values[:4])
                    normal_forces.append(values[4:])
                continue
        msg = decode()
        if topic == ODOM_TOPIC:
            p = msg.pose.pose.position
            q = msg.pose.pose.orientation
            odom.append(
                (
                    time_to_ns(msg.header.stamp),
                    p.x,
                    p.y,
                    p.z,
                    quaternion_to_yaw(q),
                    tilt_rad(q.x, q.y, q.z, q.w),
                )
            )
        elif topic == YAW_SETPOINT_TOPIC:
            if hasattr(msg, "vector"):  # geometry_msgs/Vector3Stamped: stamped, psi = z
                setpoints.append((time_to_ns(msg.header.stamp), float(msg.vector.z)))
            else:  # std_msgs/Float64 (older recordings): log time
                setpoints.append((int(log_time_ns), float(msg.data)))
        elif topic == ACTUATOR_RATES_TOPIC:
            rate_stamps.append(time_to_ns(msg.header.stamp))
            rates.append(joint_state_to_array(msg, "velocity", topic=topic))
        elif topic == ACTUATOR_STATES_TOPIC:
            state_stamps.append(time_to_ns(msg.header.stamp))
            positions.append(joint_state_to_array(msg, "position", topic=topic))
        elif topic == FOOT_CONTACTS_TOPIC:
            contact_stamps.append(time_to_ns(msg.header.stamp))
            normal_forces.append(joint_state_to_array(msg, "effort", FOOT_NAMES, topic))
            heights.append(joint_state_to_array(msg, "position", FOOT_NAMES, topic))
        elif topic == PATH_TOPIC:
            path_xy = np.array(
                [(pose.pose.position.x, pose.pose.position.y) for pose in msg.poses], dtype=float
            ).reshape(-1, 2)
        elif topic == DIAGNOSTICS_TOPIC:
            for status in msg.status:
                name = _level_name(status.level)
                levels[name] = levels.get(name, 0) + 1
    if not odom:
        raise ValueError(f"{path}: no {ODOM_TOPIC} messages; cannot judge the run")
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
        t_s=odom_array[:, 0] * 1e-9,
        x_m=odom_array[:, 1],
        y_m=odom_array[:, 2],
        z_m=odom_array[:, 3],
        yaw_rad=odom_array[:, 4],
        tilt_rad=odom_array[:, 5],
        setpoint_t_s=set_array[:, 0] * 1e-9,
        yaw_setpoint_rad=set_array[:, 1],
        rates_t_s=np.array(rate_stamps, dtype=float)[order] * 1e-9,
        actuator_rates_m_per_s=rate_array,
        path_xy_m=path_xy,
        states_t_s=np.array(state_stamps, dtype=float)[state_order] * 1e-9,
        actuator_position_m=np.array(positions, dtype=float).reshape(-1, len(ACTUATOR_NAMES))[
            state_order
        ],
        contacts_t_s=np.array(contact_stamps, dtype=float)[contact_order] * 1e-9,
        foot_normal_force_n=np.array(normal_forces, dtype=float).reshape(-1, feet)[contact_order],
        foot_height_m=np.array(heights, dtype=float).reshape(-1, feet)[contact_order],
        diagnostics_by_level=levels,
        source=str(path),
    )
