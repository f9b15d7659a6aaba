"""Add the visual channels to a finished recording: /tf, /tf_static, /pliobot/scene (and
/robot_description if it lacks the sim's).

    counts = add_visual_channels("out/square-trot.mcap")          # rewrites the file in place
    python -m pliobot_control.lab.visual_channels out/square-trot.mcap \\
        [--out OTHER.mcap] [--picture PNG]

`pliobot-run --record` calls this once the run is over (graph.complete_recording), so every
recording it makes has them; the module's command serves a recording made otherwise (nodes started
by hand) and draws the picture. The graph's nodes publish no TF (a TF publisher in the lockstep
loop would slow every tick; pliobot-state-publisher, `pliobot-run --tf`, publishes it beside the
loop at a viewer's rate); a recording holds what they do publish, from which this derives the
rest after the run, for a recording made either way (in process or as processes): every tick
whose odometry and actuator states are both recorded (paired by stamp,
pliobot_msgs_py.ros.robot_tf.StampPairs) gets a /tf of world -> base_link and the legs' frames
(pliobot_sim.model.frames, encoded by pliobot_msgs_py.ros.tf_message), stamped and logged at the
tick's sim time; /tf_static (and /robot_description, pliobot_sim.description, when the sim's is
missing) once at the first message's time; /pliobot/scene (pliobot_msgs_py.ros.scene) once per
`scene_period_s` with the foot forces of the same tick. Each new channel carries its offered QoS and
type hash as rosbag2 writes them (pliobot_msgs_py.ros.rosbag2_metadata). Every record already in the
file is copied unchanged: its schemas, channels with their metadata, messages, metadata records and
attachments.

`draw_scene(path, png)` draws the last /pliobot/scene of such a recording (matplotlib, two views:
the whole run from above, the robot close up), the picture docs/foxglove/ shows.

`config` is the robot the run simulated (default: config/'s); a scenario that overrides the body
or the legs needs its own (pliobot_sim.config.sim_config_from_params).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from pliobot_msgs_py.cdr import cdr_joint_state, cdr_odometry_pose
from pliobot_msgs_py.mcap_io import iter_raw_messages, message_counts, read_ros2_messages
from pliobot_msgs_py.mcap_target import ADDING_TF, PartialFile, stop_signals_raise, target_problem
from pliobot_msgs_py.mcap_writer import ChunkedMcapWriter
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros import tf_message as tfm
from pliobot_msgs_py.ros.robot_tf import (  # noqa: F401 (tick_tf_cdr: this module's, as was)
    ODOM_SLOT,
    STATE_SLOT,
    StampPairs,
    actuator_positions,
    tick_tf_cdr,
)
from pliobot_msgs_py.ros.rosbag2_metadata import channel_metadata
from pliobot_msgs_py.ros.scene import (
    ROBOT_DESCRIPTION_TOPIC,
    ROBOT_DESCRIPTION_TYPE,
    SCENE_TOPIC,
    SCENE_TYPE,
    SceneGeometry,
    Trail,
    scene_markers_cdr,
)
from pliobot_msgs_py.schemas import ros2msg_schema
from pliobot_sim.config import SimConfig
from pliobot_sim.description import robot_description, robot_frames, scene_dimensions
from pliobot_sim.model.frames import SEGMENTS

VISUAL_TOPICS = (tfm.TF_TOPIC, tfm.TF_STATIC_TOPIC, ROBOT_DESCRIPTION_TOPIC, SCENE_TOPIC)
BATCH_TICKS = 500
"""Ticks whose /tf are computed in one vectorised call (RobotFrames.leg_transform_values,
tf_message.tf_messages_cdr); their /tf is written after the batch, at its own log time (an MCAP
reader orders by log time)."""


def add_visual_channels(
    path,
    out_path=None,
    config: SimConfig | None = None,
    scene_period_s: float = 0.04,
    metadata: dict[str, dict[str, str]] | None = None,
) -> dict[str, int]:
    """Write `path` with the visual channels added to `out_path` (default: `path` itself, replaced
    once complete); returns the messages written on each visual topic. `metadata` ({name: {key:
    value}}) adds MCAP metadata records after the file's own. ValueError names a file that
    already has them or is not a finished MCAP file, or an `out_path` that
    pliobot_msgs_py.mcap_target.target_problem refuses.

    The new file is a temporary beside `out_path` (`NAME.adding-tf-PID.partial`, locked like the
    recorder's), renamed onto it once complete: a run killed meanwhile leaves `out_path` as it
    was, and SIGINT, SIGTERM or SIGHUP during the rewrite remove the temporary and raise
    mcap_target.StoppedBySignal (an OSError). A kill -9 leaves it, named with its pid, and the
    next run given that path removes it (pliobot_msgs_py.mcap_recover.reclaim)."""
    path = Path(path)
    out = Path(out_path) if out_path is not None else path
    c = config if config is not None else SimConfig.from_config()
    frames = robot_frames(c)
    geometry = SceneGeometry(**scene_dimensions(c))
    trail = Trail(spacing_m=geometry.link_width_m)
    scene_period_ns = int(round(scene_period_s * 1e9))
    counts = dict.fromkeys(VISUAL_TOPICS, 0)

    with open(path, "rb") as source:
        reader = make_reader(source)
        summary = reader.get_summary()
        if summary is None:
            raise ValueError(f"{path}: not a finished MCAP file (no summary)")
        recorded = {ch.topic for ch in summary.channels.values()}
        present = recorded & (set(VISUAL_TOPICS) - {ROBOT_DESCRIPTION_TOPIC})
        if present:
            raise ValueError(f"{path}: already has {', '.join(sorted(present))}")
        # the sim publishes the description (latched) and the recorder keeps it: added only to
        # a recording without it
        describe = ROBOT_DESCRIPTION_TOPIC not in recorded
        if not describe:
            del counts[ROBOT_DESCRIPTION_TOPIC]
        header = reader.get_header()
        problem = target_problem(out, [] if out == path else [("the recording read", path)])
        if problem:
            raise ValueError(f"{out}: {problem}")
        with stop_signals_raise(), PartialFile(out, ADDING_TF) as partial:
            writer = ChunkedMcapWriter(partial.stream)
            writer.start(profile=header.profile, library=header.library)
            schema_ids, channel_ids = {}, {}
            for schema_id, schema in summary.schemas.items():
                schema_ids[schema_id] = writer.register_schema(
                    schema.name, schema.encoding, schema.data
                )
            for channel_id, channel in summary.channels.items():
                channel_ids[channel_id] = writer.register_channel(
                    channel.topic,
                    channel.message_encoding,
                    schema_ids.get(channel.schema_id, 0),
                    dict(channel.metadata),
                )
            visual = {}
            for topic, type_name, schema_text, qos in (
                (tfm.TF_TOPIC, tfm.TF_MESSAGE_TYPE, tfm.TF_MESSAGE_SCHEMA, tfm.TF_QOS),
                (
                    tfm.TF_STATIC_TOPIC,
                    tfm.TF_MESSAGE_TYPE,
                    tfm.TF_MESSAGE_SCHEMA,
                    tfm.TF_STATIC_QOS,
                ),
                *(
                    [
                        (
                            ROBOT_DESCRIPTION_TOPIC,
                            ROBOT_DESCRIPTION_TYPE,
                            ros2msg_schema(ROBOT_DESCRIPTION_TYPE),
                            contract.ROBOT_DESCRIPTION.qos,
                        )
                    ]
                    if describe
                    else []
                ),
                (SCENE_TOPIC, SCENE_TYPE, ros2msg_schema(SCENE_TYPE), contract.TICK_QOS),
            ):
                schema = writer.register_schema(type_name, "ros2msg", schema_text.encode())
                visual[topic] = writer.register_channel(
                    topic, "cdr", schema, channel_metadata(type_name, [qos])
                )

            def emit(topic, data, time_ns):
                writer.add_message(
                    visual[topic],
                    log_time=time_ns,
                    publish_time=time_ns,
                    data=data,
                    sequence=counts[topic],
                )
                counts[topic] += 1

            pairs = StampPairs()  # each tick's odometry and actuator states
            feet, path_xy = None, None
            scene_at = {"next_ns": 0}
            paired = []  # ticks awaiting their /tf, computed BATCH_TICKS at a time

            def flush():
                """The buffered ticks' /tf (one vectorised kinematics call) and scenes."""
                if not paired:
                    return
                tf_data = tick_tf_cdr(
                    frames,
                    [p[0] for p in paired],
                    [(p.x, p.y, p.z, p.qx, p.qy, p.qz, p.qw) for _, _, p, *_ in paired],
                    [p[3] for p in paired],
                )
                for (stamp, t, pose, actuators, feet_data, path_now), data in zip(paired, tf_data):
                    position, orientation = (
                        (pose.x, pose.y, pose.z),
                        (pose.qx, pose.qy, pose.qz, pose.qw),
                    )
                    emit(tfm.TF_TOPIC, data, t)
                    trail.add(position)
                    if stamp < scene_at["next_ns"] or feet_data is None:
                        continue
                    forces = list(cdr_joint_state(feet_data).effort)
                    if len(forces) != 4:
                        continue
                    scene_at["next_ns"] = stamp + scene_period_ns
                    points = frames.world_points_m(position, orientation, actuators)
                    emit(
                        SCENE_TOPIC,
                        scene_markers_cdr(
                            stamp,
                            geometry,
                            position,
                            orientation,
                            points[:, SEGMENTS],
                            points[:, 4],
                            frames.foot_orientations_xyzw(orientation, actuators),
                            forces,
                            path_now,
                            trail.points(),
                        ),
                        t,
                    )
                paired.clear()

            first = True
            for message in iter_raw_messages(source, summary):  # mcap's log-time order
                channel, t = message.channel, message.log_time
                if first:
                    emit(
                        tfm.TF_STATIC_TOPIC,
                        tfm.tf_message_cdr(frames.static_transforms(), t),
                        t,
                    )
                    if describe:
                        emit(
                            ROBOT_DESCRIPTION_TOPIC,
                            serialize_message(String(data=robot_description(c))),
                            t,
                        )
                    first = False
                writer.add_message(
                    channel_ids[channel.id],
                    log_time=t,
                    publish_time=message.publish_time,
                    data=message.data,
                    sequence=message.sequence,
                )
                if channel.topic == contract.ODOM.name:
                    pose = cdr_odometry_pose(message.data)
                    got = pairs.offer(ODOM_SLOT, pose.stamp_ns, pose)
                elif channel.topic == contract.ACTUATOR_STATES.name:
                    got = pairs.offer(STATE_SLOT, *actuator_positions(message.data))
                elif channel.topic == contract.FOOT_CONTACTS.name:
                    feet = message.data
                    continue
                elif channel.topic == contract.PATH.name:
                    path_msg = deserialize_message(bytes(message.data), contract.PATH.msg_type)
                    path_xy = [(p.pose.position.x, p.pose.position.y) for p in path_msg.poses]
                    continue
                else:
                    continue
                if got is None:
                    continue
                stamp, pose, actuators = got
                if actuators is None:
                    continue
                paired.append((stamp, t, pose, actuators, feet, path_xy))
                if len(paired) >= BATCH_TICKS:
                    flush()
            flush()
            for record in reader.iter_metadata():
                writer.add_metadata(record.name, dict(record.metadata))
            for name, data in (metadata or {}).items():
                writer.add_metadata(name, data)
            for attachment in reader.iter_attachments():
                writer.add_attachment(
                    attachment.create_time,
                    attachment.log_time,
                    attachment.name,
                    attachment.media_type,
                    attachment.data,
                )
            writer.finish()
            partial.commit()
    return counts


def _marker_geometry(m):
    """(kind, points (n, 3)) of a decoded marker in world: a cube's corners or a line's points."""
    if m.type == 1:  # CUBE
        q = (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w)
        half = np.array([m.scale.x, m.scale.y, m.scale.z]) / 2
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return "cube", np.array([_rotate(q, c) for c in signs * half]) + np.array(
            [m.pose.position.x, m.pose.position.y, m.pose.position.z]
        )
    return "line", np.array([[p.x, p.y, p.z] for p in m.points]).reshape(-1, 3)


def _rotate(q, v):
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


CUBE_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


def draw_scene(path, png, title: str | None = None) -> Path:
    """A picture of the last /pliobot/scene in the recording `path`: the run from above (path,
    trail, robot) and the robot close up in 3D, the soles coloured by contact, the ground's
    forces."""
    import matplotlib.pyplot as plt  # only for the picture
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    last = None
    for _, _, msg in read_ros2_messages(path, [SCENE_TOPIC]):
        last = msg
    if last is None:
        raise ValueError(f"{path}: no {SCENE_TOPIC} (add_visual_channels adds it)")
    fig = plt.figure(figsize=(11, 5))
    top = fig.add_subplot(1, 2, 1)
    close = fig.add_subplot(1, 2, 2, projection="3d")
    centre = None
    for m in last.markers:
        if m.action != 0:
            continue
        kind, pts = _marker_geometry(m)
        color = (m.color.r, m.color.g, m.color.b)
        if m.ns == "body":
            centre = pts.mean(axis=0)
        if m.ns in ("path", "trail"):
            top.plot(
                pts[:, 0] * 100,
                pts[:, 1] * 100,
                color=color,
                lw=1.5,
                label="commanded path" if m.ns == "path" else "travelled",
            )
        if kind == "cube":
            close.add_collection3d(
                Poly3DCollection(
                    [pts[list(f)] * 1000 for f in CUBE_FACES],
                    facecolor=color,
                    edgecolor="k",
                    linewidths=0.3,
                    alpha=0.9,
                )
            )
            if m.ns == "body":
                top.fill(pts[[0, 2, 6, 4], 0] * 100, pts[[0, 2, 6, 4], 1] * 100, color=color)
        elif m.ns == "legs":  # darker than on screen: on white paper
            for a, b in pts.reshape(-1, 2, 3) * 1000:
                close.plot(*zip(a, b), color=tuple(0.45 * v for v in color), lw=2.5)
        elif m.ns == "ground_force":
            a, b = pts * 1000
            close.quiver(*a, *(b - a), color=color, lw=2, arrow_length_ratio=0.25)
    if centre is not None:
        c = centre * 1000
        close.set_xlim(c[0] - 20, c[0] + 20)
        close.set_ylim(c[1] - 20, c[1] + 20)
        close.set_zlim(-5, 35)
        xx, yy = np.meshgrid(
            np.linspace(c[0] - 20, c[0] + 20, 2), np.linspace(c[1] - 20, c[1] + 20, 2)
        )
        close.plot_surface(xx, yy, np.zeros_like(xx), color=(0.85, 0.88, 0.92), alpha=0.5)
    close.set_box_aspect((1, 1, 1))
    close.set_xlabel("x (mm)")
    close.set_ylabel("y (mm)")
    close.set_zlabel("z (mm)")
    close.view_init(elev=22, azim=-58)
    close.set_title(
        "the robot at the end: soles green on the ground, red: its force on them", fontsize=9
    )
    top.set_aspect("equal")
    top.set_xlabel("x (cm)")
    top.set_ylabel("y (cm)")
    top.legend(loc="best", fontsize=8)
    top.set_title("from above, world frame", fontsize=9)
    stamp = last.markers[0].header.stamp
    fig.suptitle(
        title
        or f"{Path(path).name}: /pliobot/scene at sim time "
        f"{stamp.sec + stamp.nanosec * 1e-9:.2f} s",
        fontsize=10,
    )
    fig.tight_layout()
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pliobot_control.lab.visual_channels",
        description="Add /tf, /tf_static, /robot_description and /pliobot/scene "
        "to a finished PLioBot recording.",
    )
    parser.add_argument("recording", type=Path)
    parser.add_argument(
        "--out", type=Path, default=None, help="write here instead of replacing the file"
    )
    parser.add_argument(
        "--picture", type=Path, default=None, help="also draw the last scene to this PNG"
    )
    args = parser.parse_args(argv)
    try:
        if tfm.TF_TOPIC in message_counts(args.recording):  # pliobot-run --record added them
            print(f"{args.recording}: has the visual channels already", flush=True)
            args.out = None
        else:
            counts = add_visual_channels(args.recording, args.out)
            print(", ".join(f"{topic}: {n}" for topic, n in counts.items()), flush=True)
        if args.picture is not None:
            print(f"picture: {draw_scene(args.out or args.recording, args.picture)}", flush=True)
    except (OSError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
