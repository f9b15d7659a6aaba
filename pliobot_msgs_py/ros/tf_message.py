"""`/tf` and `/tf_static` as tf2_msgs/msg/TFMessage, encoded without a tf2_msgs package.

The ROS 2 wheels this project runs on ship no tf2_msgs (docs/design.md section 2). An rclpy
publisher of TFMessage needs its type support, which scripts/build_tf2_msgs.py builds from the
wheels' own generators (`tf_message_class()` imports it, or says how to build it); a recording
or a live view needs none, and carries the message all the same: it is encoded to CDR by the
MCAP ROS 2 library (`mcap_ros2`) from its definition text, `TF_MESSAGE_SCHEMA`, which is
tf2_msgs' TFMessage.msg followed by every dependency (geometry_msgs/TransformStamped and what it
uses, from the installed geometry_msgs and std_msgs definitions) in the `ros2msg` format of
pliobot_msgs_py.schemas. That text is the schema a writer registers for the channel, so Foxglove
and `mcap_ros2` decode it as they decode rosbag2's. `tf_message_cdr_reference` is that library's
encoding; `tf_message_cdr`, the one to use per tick, packs the same bytes directly (held byte for
byte to the reference by test/ros/test_tf_message.py) at a fraction of its cost. rclpy decodes
them to the same tf2_msgs TFMessage it would encode (its bytes differ only in the alignment
padding, which Fast CDR leaves unset), so a TFMessage publisher sends them as they are
(test/sim/test_state_publisher.py).

    # transforms: parent, child, translation, rotation_xyzw
    data = tf_message_cdr(transforms, stamp_ns)
    writer.register_schema(
        name=TF_MESSAGE_TYPE, encoding="ros2msg", data=TF_MESSAGE_SCHEMA.encode()
    )

Each transform is any object with `parent`, `child`, `translation` (x, y, z in m) and
`rotation_xyzw` (a unit quaternion), as pliobot_sim.model.frames.Transform; every one in a
message carries the same stamp. The QoS are tf2_ros' broadcasters': `/tf` reliable, volatile,
keep last 100; `/tf_static` reliable, transient local, keep last 1 (latched).
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Iterable, Sequence

import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pliobot_msgs_py.cdr import ENCAPSULATION
from pliobot_msgs_py.schemas import SEPARATOR, ros2msg_schema

TF_MESSAGE_TYPE = "tf2_msgs/msg/TFMessage"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"

TF_MESSAGE_DEFINITION = "geometry_msgs/TransformStamped[] transforms\n"
"""tf2_msgs/msg/TFMessage.msg (ROS 2 Jazzy's geometry2), its one field."""

_TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
TF_MESSAGE_SCHEMA = (
    TF_MESSAGE_DEFINITION
    + f"{SEPARATOR}\nMSG: {_TRANSFORM_STAMPED}\n"
    + ros2msg_schema(_TRANSFORM_STAMPED)
)
"""The complete `ros2msg` definition of TFMessage: the channel's schema."""

TF_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""tf2_ros' DynamicBroadcasterQoS."""
TF_STATIC_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""tf2_ros' StaticBroadcasterQoS: a late subscriber still gets the fixed frames."""


class MissingTypeSupport(OSError):
    """tf2_msgs is not installed: the one-line message says how to build it."""


BUILD_COMMAND = "python scripts/build_tf2_msgs.py"
"""What builds tf2_msgs into the running environment (scripts/_bootstrap.sh runs it)."""


def tf_message_class() -> type:
    """tf2_msgs.msg.TFMessage with its type support loaded (what an rclpy publisher or a tf2
    listener of /tf needs); MissingTypeSupport if scripts/build_tf2_msgs.py has not built it
    into this environment."""
    try:
        from tf2_msgs.msg import TFMessage

        TFMessage.__class__.__import_type_support__()
    except ImportError as error:
        raise MissingTypeSupport(
            f"{TF_MESSAGE_TYPE} is not installed ({error}); build it with: {BUILD_COMMAND}"
        ) from None
    return TFMessage


@functools.cache
def _encoder():
    # mcap_ros2 here, not at the top: the contract (every node) imports this module's names,
    # and only the reference encoder needs the MCAP library
    from mcap_ros2._dynamic import serialize_dynamic

    return serialize_dynamic(TF_MESSAGE_TYPE, TF_MESSAGE_SCHEMA)[TF_MESSAGE_TYPE]


def stamp(stamp_ns: int) -> dict:
    """builtin_interfaces/Time of a time in ns (sec floors, nanosec in [0, 1e9))."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


UNIT_NORM2_RANGE = (0.999998, 1.000002)
"""The squared norms a transform's quaternion may have: |norm - 1| <= 1e-6."""


def _refusal(parent, child, translation, rotation) -> str | None:
    """Why tf2 would refuse this transform (numbers not finite, or a quaternion not unit to
    1e-6, which a viewer would draw as nonsense), naming it; None if it is sound."""
    numbers = (*translation, *rotation)
    if len(translation) != 3 or len(rotation) != 4 or not all(map(math.isfinite, numbers)):
        return (
            f"transform {parent} -> {child}: translation {tuple(translation)} and rotation "
            f"{tuple(rotation)} must be 3 and 4 finite numbers"
        )
    x, y, z, w = rotation
    norm2 = x * x + y * y + z * z + w * w
    low, high = UNIT_NORM2_RANGE
    if not low <= norm2 <= high:
        return (
            f"transform {parent} -> {child}: rotation {tuple(rotation)} is not a unit "
            f"quaternion (norm {math.sqrt(norm2)!r})"
        )
    return None


def _checked(t) -> tuple[str, str, tuple[float, ...]]:
    """(parent, child, x y z qx qy qz qw) of a transform; ValueError (`_refusal`) if tf2 would
    refuse it."""
    translation, rotation = tuple(map(float, t.translation)), tuple(map(float, t.rotation_xyzw))
    refusal = _refusal(t.parent, t.child, translation, rotation)
    if refusal is not None:
        raise ValueError(refusal)
    return str(t.parent), str(t.child), translation + rotation


def tf_message(transforms: Iterable, stamp_ns: int) -> dict:
    """The TFMessage as nested dicts (every field set), stamped `stamp_ns`."""
    time = stamp(stamp_ns)
    out = []
    for t in transforms:
        parent, child, v = _checked(t)
        out.append(
            {
                "header": {"stamp": time, "frame_id": parent},
                "child_frame_id": child,
                "transform": {
                    "translation": dict(zip("xyz", v[:3])),
                    "rotation": dict(zip("xyzw", v[3:])),
                },
            }
        )
    return {"transforms": out}


def tf_message_cdr_reference(transforms: Iterable, stamp_ns: int) -> bytes:
    """The CDR bytes as mcap_ros2 encodes them from TF_MESSAGE_SCHEMA
    (about 25 us per transform)."""
    return _encoder()(tf_message(transforms, stamp_ns))


def _string_parts(text: str, offset: int) -> tuple[str, tuple, int]:
    """A CDR string at byte `offset` (from the start of the message): its struct format (the
    alignment's pad bytes, the uint32 length with the NUL, the bytes), its two items and the
    offset after it."""
    data = text.encode("utf-8") + b"\0"
    pad = -(offset - 4) % 4
    return f"{pad}xI{len(data)}s", (len(data), data), offset + pad + 4 + len(data)


@functools.lru_cache(maxsize=64)
def _layout(names: tuple[tuple[str, str], ...]) -> tuple[struct.Struct, tuple, tuple]:
    """The little-endian struct of a TFMessage whose transforms have these (parent, child)
    frame names, each transform's constant items (the names' lengths and bytes) and the byte
    offsets of each transform's stamp and numbers: a tick's /tf is then one pack of the stamp
    and the numbers (the names repeat every tick)."""
    formats, constants, offsets, offset = ["<4sI"], [], [], 8
    for parent, child in names:
        pad = -(offset - 4) % 4
        formats.append(f"{pad}xiI")  # header.stamp: sec, nanosec
        stamp_at = offset + pad
        offset += pad + 8
        parent_format, parent_items, offset = _string_parts(parent, offset)
        child_format, child_items, offset = _string_parts(child, offset)
        pad = -(offset - 4) % 8
        formats.append(f"{parent_format}{child_format}{pad}x7d")
        offsets.append((stamp_at, offset + pad))
        offset += pad + 56
        constants.append(parent_items + child_items)
    return struct.Struct("".join(formats)), tuple(constants), tuple(offsets)


@functools.lru_cache(maxsize=64)
def _many_layout(names: tuple[tuple[str, str], ...]) -> tuple[np.ndarray, np.dtype]:
    """A TFMessage of these frame names with every stamp and number zero (its bytes as uint8),
    and the record dtype that overlays one message's stamps and numbers on those bytes."""
    layout, constants, offsets = _layout(names)
    zeros = [ENCAPSULATION, len(names)]
    for items in constants:
        zeros += (0, 0, *items, *(0.0,) * 7)
    fields = {}
    for k, (stamp_at, values_at) in enumerate(offsets):
        fields[f"sec{k}"] = ("<i4", stamp_at)
        fields[f"nanosec{k}"] = ("<u4", stamp_at + 4)
        fields[f"values{k}"] = (("<f8", (7,)), values_at)
    dtype = np.dtype(
        {
            "names": list(fields),
            "formats": [f for f, _ in fields.values()],
            "offsets": [o for _, o in fields.values()],
            "itemsize": layout.size,
        }
    )
    return np.frombuffer(layout.pack(*zeros), dtype=np.uint8), dtype


def tf_message_cdr(transforms: Iterable, stamp_ns: int) -> bytes:
    """The CDR bytes of a TFMessage of `transforms`, stamped `stamp_ns`, as a recording stores them.

    Packed directly (little-endian XCDR1 after the 4-byte encapsulation header, each primitive
    aligned to its size from the end of that header), in one `struct.pack` of a layout kept per
    sequence of frame names: byte for byte what `tf_message_cdr_reference` gives
    (test/ros/test_tf_message.py), at a fraction of its cost.
    """
    items = [_checked(t) for t in transforms]
    layout, constants, _ = _layout(tuple((parent, child) for parent, child, _ in items))
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    args = [ENCAPSULATION, len(items)]
    for (_, _, values), names in zip(items, constants):
        args += (sec, nanosec)
        args += names
        args += values
    return layout.pack(*args)


def tf_messages_cdr(names: Sequence[tuple[str, str]], values, stamps_ns) -> list[bytes]:
    """The CDR bytes of many ticks' TFMessages at once: tick i carries one transform per
    (parent, child) of `names`, with the numbers values[i, k] (x y z qx qy qz qw; `values` of
    shape (N, len(names), 7)), stamped stamps_ns[i]. Each is byte for byte what
    `tf_message_cdr` gives for the same transforms (test/ros/test_tf_message.py): the numbers
    are checked and written for all ticks in a few array operations, and ValueError names the
    first transform tf2 would refuse, as tf_message_cdr does."""
    names = tuple((str(parent), str(child)) for parent, child in names)
    v = np.asarray(values, dtype=float)
    stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
    if v.ndim != 3 or v.shape[1:] != (len(names), 7) or len(v) != len(stamps):
        raise ValueError(
            f"values must have shape (N, {len(names)}, 7) for {len(stamps)} stamps; got {v.shape}"
        )
    x, y, z, w = v[..., 3], v[..., 4], v[..., 5], v[..., 6]
    norm2 = x * x + y * y + z * z + w * w  # as _refusal sums them
    low, high = UNIT_NORM2_RANGE
    bad = ~(np.isfinite(v).all(axis=-1) & (norm2 >= low) & (norm2 <= high))
    if bad.any():
        tick, k = np.argwhere(bad)[0]
        numbers = v[tick, k].tolist()
        raise ValueError(_refusal(*names[k], numbers[:3], numbers[3:]))
    sec, nanosec = np.divmod(stamps, 1_000_000_000)
    if len(sec) and not (-(2**31) <= sec.min() and sec.max() < 2**31):
        raise ValueError(
            f"stamps_ns must be within builtin_interfaces/Time's int32 seconds; got "
            f"{int(stamps.min())} to {int(stamps.max())} ns"
        )
    template, dtype = _many_layout(names)
    buffer = np.tile(template, (len(stamps), 1))
    records = buffer.view(dtype).reshape(-1)
    for k in range(len(names)):
        records[f"sec{k}"] = sec
        records[f"nanosec{k}"] = nanosec
        records[f"values{k}"] = v[:, k]
    size = template.size
    data = buffer.tobytes()
    return [data[i : i + size] for i in range(0, len(data), size)]
