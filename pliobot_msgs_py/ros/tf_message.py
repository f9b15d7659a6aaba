"""`/tf` and `/tf_static` as tf2_msgs/msg/TFMessage, encoded without a tf2_msgs package.

The ROS 2 wheels this project runs on ship no tf2_msgs (docs/design.md section 2), so no rclpy
publisher of TFMessage can exist here. A recording or a live view carries it all the same: the
message is encoded to CDR by the MCAP ROS 2 library (`mcap_ros2`) from its definition text,
`TF_MESSAGE_SCHEMA`, which is tf2_msgs' TFMessage.msg followed by every dependency
(geometry_msgs/TransformStamped and what it uses, from the installed geometry_msgs and std_msgs
definitions) in the `ros2msg` format of pliobot_msgs_py.schemas. That text is the schema a writer
registers for the channel, so Foxglove and `mcap_ros2` decode it as they decode rosbag2's.
`tf_message_cdr_reference` is that library's encoding; `tf_message_cdr`, the one to use per tick,
packs the same bytes directly (held byte for byte to the reference by test/ros/test_tf_message.py)
at a fraction of its cost.

    data = tf_message_cdr(transforms, stamp_ns)     # transforms: parent, child, translation, rotation_xyzw
    writer.register_schema(name=TF_MESSAGE_TYPE, encoding="ros2msg", data=TF_MESSAGE_SCHEMA.encode())

Each transform is any object with `parent`, `child`, `translation` (x, y, z in m) and
`rotation_xyzw` (a unit quaternion), as pliobot_sim.model.frames.Transform; every one in a
message carries the same stamp. The QoS are tf2_ros' broadcasters': `/tf` reliable, volatile,
keep last 100; `/tf_static` reliable, transient local, keep last 1 (latched).
"""

from __future__ import annotations

import functools
import math
import struct
from typing import Iterable

from mcap_ros2._dynamic import serialize_dynamic
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pliobot_msgs_py.schemas import SEPARATOR, ros2msg_schema

TF_MESSAGE_TYPE = "tf2_msgs/msg/TFMessage"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"

TF_MESSAGE_DEFINITION = "geometry_msgs/TransformStamped[] transforms\n"
"""tf2_msgs/msg/TFMessage.msg (ROS 2 Jazzy's geometry2), its one field."""

_TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
TF_MESSAGE_SCHEMA = (TF_MESSAGE_DEFINITION + f"{SEPARATOR}\nMSG: {_TRANSFORM_STAMPED}\n"
                     + ros2msg_schema(_TRANSFORM_STAMPED))
"""The complete `ros2msg` definition of TFMessage: the channel's schema."""

TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
"""tf2_ros' DynamicBroadcasterQoS."""
TF_STATIC_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""tf2_ros' StaticBroadcasterQoS: a late subscriber still gets the fixed frames."""


@functools.lru_cache(maxsize=None)
def _encoder():
    return serialize_dynamic(TF_MESSAGE_TYPE, TF_MESSAGE_SCHEMA)[TF_MESSAGE_TYPE]


def stamp(stamp_ns: int) -> dict:
    """builtin_interfaces/Time of a time in ns (sec floors, nanosec in [0, 1e9))."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def _checked(t) -> tuple[str, str, tuple[float, ...]]:
    """(parent, child, x y z qx qy qz qw) of a transform; ValueError naming it if its numbers are not
    finite or its quaternion is not unit (to 1e-6): tf2 would refuse it, a viewer draw nonsense."""
    translation, rotation = tuple(map(float, t.translation)), tuple(map(float, t.rotation_xyzw))
    values = translation + rotation
    if len(translation) != 3 or len(rotation) != 4 or not math.isfinite(sum(values)):
        raise ValueError(f"transform {t.parent} -> {t.child}: translation {translation} and rotation "
                         f"{rotation} must be 3 and 4 finite numbers")
    x, y, z, w = rotation
    norm2 = x * x + y * y + z * z + w * w
    if not 0.999998 <= norm2 <= 1.000002:      # |norm - 1| <= 1e-6
        raise ValueError(f"transform {t.parent} -> {t.child}: rotation {rotation} is not a unit "
                         f"quaternion (norm {math.sqrt(norm2)!r})")
    return str(t.parent), str(t.child), values


def tf_message(transforms: Iterable, stamp_ns: int) -> dict:
    """The TFMessage as nested dicts (every field set), stamped `stamp_ns`."""
    time = stamp(stamp_ns)
    out = []
    for t in transforms:
        parent, child, v = _checked(t)
        out.append({
            "header": {"stamp": time, "frame_id": parent},
            "child_frame_id": child,
            "transform": {"translation": dict(zip("xyz", v[:3])), "rotation": dict(zip("xyzw", v[3:]))},
        })
    return {"transforms": out}


def tf_message_cdr_reference(transforms: Iterable, stamp_ns: int) -> bytes:
    """The CDR bytes as mcap_ros2 encodes them from TF_MESSAGE_SCHEMA (about 25 us per transform)."""
    return _encoder()(tf_message(transforms, stamp_ns))


def _string_parts(text: str, offset: int) -> tuple[str, tuple, int]:
    """A CDR string at byte `offset` (from the start of the message): its struct format (the
    alignment's pad bytes, the uint32 length with the NUL, the bytes), its two items and the
    offset after it."""
    data = text.encode("utf-8") + b"\0"
    pad = -(offset - 4) % 4
    return f"{pad}xI{len(data)}s", (len(data), data), offset + pad + 4 + len(data)


@functools.lru_cache(maxsize=64)
def _layout(names: tuple[tuple[str, str], ...]) -> tuple[struct.Struct, tuple]:
    """The little-endian struct of a TFMessage whose transforms have these (parent, child)
    frame names, and each transform's constant items (the names' lengths and bytes): a tick's
    /tf is then one pack of the stamp and the numbers (the names repeat every tick)."""
    formats, constants, offset = ["<4sI"], [], 8
    for parent, child in names:
        pad = -(offset - 4) % 4
        formats.append(f"{pad}xiI")                 # header.stamp: sec, nanosec
        offset += pad + 8
        parent_format, parent_items, offset = _string_parts(parent, offset)
        child_format, child_items, offset = _string_parts(child, offset)
        pad = -(offset - 4) % 8
        formats.append(f"{parent_format}{child_format}{pad}x7d")
        offset += pad + 56
        constants.append(parent_items + child_items)
    return struct.Struct("".join(formats)), tuple(constants)


def tf_message_cdr(transforms: Iterable, stamp_ns: int) -> bytes:
    """The CDR bytes of a TFMessage of `transforms`, stamped `stamp_ns`, as a recording stores them.

    Packed directly (little-endian XCDR1 after the 4-byte encapsulation header, each primitive
    aligned to its size from the end of that header), in one `struct.pack` of a layout kept per
    sequence of frame names: byte for byte what `tf_message_cdr_reference` gives
    (test/ros/test_tf_message.py), at a fraction of its cost.
    """
    items = [_checked(t) for t in transforms]
    layout, constants = _layout(tuple((parent, child) for parent, child, _ in items))
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    args = [b"\x00\x01\x00\x00", len(items)]
    for (_, _, values), names in zip(items, constants):
        args += (sec, nanosec)
        args += names
        args += values
    return layout.pack(*args)
