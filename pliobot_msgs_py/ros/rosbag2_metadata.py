"""What rosbag2 puts beside each channel of an MCAP recording, so `ros2 bag play` replays a topic
with the QoS it was published with (a latched path stays latched).

The MCAP `ros2` profile requires one metadata entry per channel, `offered_qos_profiles`: the
publishers' QoS as rosbag2 serialises them (rosbag2_storage's qos.cpp, metadata version 9 and later,
ROS 2 Jazzy): a YAML sequence, one map per publisher, the policies by their rmw names
(`keep_last`, `reliable`, `transient_local`, `automatic`, ...; `unknown` for what discovery does
not tell) and the durations as `sec` / `nsec`. rosbag2's MCAP plugin adds `topic_type_hash`, the
type's RIHS01 hash (REP 2011), and a metadata record `rosbag2` with the ROS distribution.

    writer.add_topic(topic.name, topic.type_name, offered_qos_profiles([topic.qos]))   # mcap_io
    channel_metadata(topic.type_name, [topic.qos])
    # -> {"offered_qos_profiles": ..., "topic_type_hash": ...}

`offered_qos_profiles` takes rclpy QoSProfiles: the contract's (pliobot_msgs_py.ros.contract, what
the publishers declare) or what `Node.get_publishers_info_by_topic` reports of the live publishers
(history unknown, depth 0, infinite durations: what `ros2 bag record` itself would store).
`type_hash` reads the hash the message package ships (share/<pkg>/msg/<Type>.json) and computes
it the same way for tf2_msgs/msg/TFMessage, whose package is not installed here.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import json
import re
from collections.abc import Iterable

from pliobot_msgs_py.names import OFFERED_QOS_KEY, TYPE_HASH_KEY
from pliobot_msgs_py.names import ROSBAG2_METADATA_NAME as ROSBAG2_METADATA_NAME
from pliobot_msgs_py.ros.tf_message import TF_MESSAGE_TYPE
from pliobot_msgs_py.schemas import SchemaError, _share_dirs

QOS_FIELDS = (
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
)
"""The keys of one offered profile, in the order rosbag2 writes them."""


_NESTED_UNBOUNDED_SEQUENCE = 145
"""type_description_interfaces/FieldType: a nested type (1) in an unbounded sequence (+144)."""


def _policy(value) -> str:
    """rmw's name of an rclpy QoS policy enum (HistoryPolicy.KEEP_LAST -> 'keep_last')."""
    return value.name.lower()


def _duration(duration) -> tuple[int, int]:
    return divmod(int(duration.nanoseconds), 1_000_000_000)


def offered_qos_profiles(profiles: Iterable) -> str:
    """The `offered_qos_profiles` string of these rclpy QoSProfiles, as rosbag2 writes it."""
    lines = []
    for p in profiles:
        entry = [
            f"history: {_policy(p.history)}",
            f"depth: {int(p.depth)}",
            f"reliability: {_policy(p.reliability)}",
            f"durability: {_policy(p.durability)}",
        ]
        for name in ("deadline", "lifespan"):
            sec, nsec = _duration(getattr(p, name))
            entry += [f"{name}:", f"  sec: {sec}", f"  nsec: {nsec}"]
        entry.append(f"liveliness: {_policy(p.liveliness)}")
        sec, nsec = _duration(p.liveliness_lease_duration)
        entry += [
            "liveliness_lease_duration:",
            f"  sec: {sec}",
            f"  nsec: {nsec}",
            "avoid_ros_namespace_conventions: "
            f"{'true' if p.avoid_ros_namespace_conventions else 'false'}",
        ]
        lines.append("- " + "\n  ".join(entry))
    return "\n".join(lines)


def _description_file(type_name: str) -> dict:
    package, _, name = type_name.split("/")
    for share in _share_dirs():
        path = share / package / "msg" / f"{name}.json"
        if path.is_file():
            return json.loads(path.read_text(encoding="utf-8"))
    raise SchemaError(f"no {package}/msg/{name}.json under {', '.join(map(str, _share_dirs()))}")


def _strip_defaults(value):
    if isinstance(value, dict):
        return {k: _strip_defaults(v) for k, v in value.items() if k != "default_value"}
    if isinstance(value, list):
        return [_strip_defaults(v) for v in value]
    return value


def rihs01(type_description_msg: dict) -> str:
    """REP 2011's RIHS01 hash of a type_description_interfaces/TypeDescription (as nested dicts):
    SHA-256 of its JSON without the fields' default values."""
    text = json.dumps(
        _strip_defaults(type_description_msg),
        separators=(", ", ": "),
        ensure_ascii=True,
        allow_nan=False,
    )
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def _tf_message_description() -> dict:
    stamped = _description_file("geometry_msgs/msg/TransformStamped")["type_description_msg"]
    referenced = [stamped["type_description"], *stamped["referenced_type_descriptions"]]
    return {
        "type_description": {
            "type_name": TF_MESSAGE_TYPE,
            "fields": [
                {
                    "name": "transforms",
                    "type": {
                        "type_id": _NESTED_UNBOUNDED_SEQUENCE,
                        "capacity": 0,
                        "string_capacity": 0,
                        "nested_type_name": "geometry_msgs/msg/TransformStamped",
                    },
                    "default_value": "",
                }
            ],
        },
        "referenced_type_descriptions": sorted(referenced, key=lambda t: t["type_name"]),
    }


@functools.cache
def type_hash(type_name: str) -> str:
    """The RIHS01 hash of a message type: the one its package ships, or computed for TFMessage."""
    if type_name == TF_MESSAGE_TYPE:
        return rihs01(_tf_message_description())
    for entry in _description_file(type_name)["type_hashes"]:
        if entry["type_name"] == type_name:
            return entry["hash_string"]
    raise SchemaError(f"{type_name}: its description file lists no hash of it")


def channel_metadata(type_name: str, profiles: Iterable) -> dict[str, str]:
    """The channel metadata rosbag2's MCAP plugin writes: offered QoS and the type's hash."""
    return {
        OFFERED_QOS_KEY: offered_qos_profiles(profiles),
        TYPE_HASH_KEY: type_hash(type_name),
    }


@functools.cache
def ros_distro() -> str:
    """The ROS distribution of the installed rclpy wheel (its name, ros-<distro>-rclpy)."""
    for dist in importlib.metadata.distributions():
        match = re.fullmatch(r"ros-([a-z]+)-rclpy", (dist.metadata["Name"] or "").lower())
        if match:
            return match.group(1)
    raise LookupError("no ros-<distro>-rclpy distribution is installed")


def rosbag2_metadata() -> dict[str, str]:
    """The data of the `rosbag2` metadata record (MCAP Metadata, name ROSBAG2_METADATA_NAME)."""
    return {"ROS_DISTRO": ros_distro()}
