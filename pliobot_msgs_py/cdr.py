"""CDR: the per-tick messages encoded to, and read from, their serialised bytes, one message at
a time (pliobot_msgs_py.mcap_io reads and writes the MCAP files that hold them).

    odom = OdometryCdr(WORLD_FRAME, BASE_FRAME)
    publisher.publish(odom.encode(stamp_ns, position + orientation, linear + angular))
    rates = JointStateCdr(ACTUATOR_NAMES, ("velocity",))
    stamp_ns, values = rates.read(data)          # None: not this exact layout
    state = cdr_joint_state(data)                # any layout the contract allows

The lockstep loop sends eight messages a tick (docs/design.md section 6). Filling a generated
rclpy message field by field and having rclpy convert it costs tens of microseconds a message;
these messages have a fixed layout (fixed frame ids, fixed joint names, fixed sequence lengths),
so each encoder lays the message out once and then packs a tick's numbers with one
`struct.Struct.pack` call, giving the `bytes` that rclpy's `Publisher.publish` sends as they are
(rclpy 7.1: `publish_raw`). `read` is the reverse for a reader: one `unpack_from` that also
checks every constant part (encapsulation, frame id, names, sequence lengths), so a message of
any other layout returns None and the caller falls back to the general readers below
(`cdr_joint_state`, `cdr_odometry_pose`, `cdr_vector3_stamped`, `cdr_path_pose_count`,
`cdr_leading_stamp_ns`), which read the fields of every message the contract allows.

The encoding is XCDR1 little-endian (encapsulation `00 01 00 00`, what rclpy itself writes):
after the 4-byte encapsulation header, every primitive is aligned to its size; a string is a
uint32 length counting its NUL, its UTF-8 bytes and the NUL; a sequence is a uint32 count and
its elements. Padding is written as zero bytes and never read. test/ros/test_cdr_fixed.py holds
every encoder to rclpy's own deserialisation and every reader to rclpy's serialisation. No ROS
import here (the base layer).
"""

from __future__ import annotations

import math
import struct
from collections import namedtuple
from collections.abc import Sequence
from dataclasses import dataclass

from pliobot_msgs_py.units import NS_PER_S

ENCAPSULATION = b"\x00\x01\x00\x00"
"""CDR_LE, no options: the header rclpy's serialisation writes."""
ORIGIN = len(ENCAPSULATION)
"""Alignment is counted from the end of the encapsulation header."""
JOINT_FIELDS = ("position", "velocity", "effort")


class _Layout:
    """A message laid out field by field: constant bytes (encapsulation, strings, counts,
    constant numbers), padding and variable parts (a stamp, groups of float64), compiled into
    one little-endian `struct.Struct` whose items are, in order, each constant part (an `Ns`
    item), the stamp's two integers and each group's values."""

    def __init__(self):
        self._format = ["<"]
        self._pending = bytearray(ENCAPSULATION)
        self.size = len(self._pending)  # bytes so far
        self.constants: list[bytes] = []  # the constant parts, in order
        self.constant_items: list[int] = []  # where each is among the struct's items
        self.groups: list[slice] = []  # where each group of float64 is among them
        self.stamp_item: int | None = None
        self._items = 0

    def _pad(self, alignment: int) -> None:
        """Padding: an `x` item, written as zero bytes by pack and skipped by unpack (rclpy
        leaves whatever its buffer held there)."""
        count = -(self.size - ORIGIN) % alignment
        if count:
            self._flush()
            self._format.append(f"{count}x")
            self.size += count

    def _const(self, data: bytes) -> None:
        self._pending += data
        self.size += len(data)

    def _flush(self) -> None:
        if self._pending:
            self._format.append(f"{len(self._pending)}s")
            self.constants.append(bytes(self._pending))
            self.constant_items.append(self._items)
            self._items += 1
            self._pending = bytearray()

    def stamp(self) -> None:
        """builtin_interfaces/Time: int32 sec, uint32 nanosec (variable)."""
        self._pad(4)
        self._flush()
        self._format.append("iI")
        self.stamp_item = self._items
        self._items += 2
        self.size += 8

    def uint32(self, value: int) -> None:
        self._pad(4)
        self._const(struct.pack("<I", value))

    def string(self, text: str) -> None:
        encoded = text.encode("utf-8") + b"\x00"
        self.uint32(len(encoded))
        self._const(encoded)

    def doubles(self, count: int) -> None:
        """`count` float64 (variable; none for 0)."""
        if count:
            self._pad(8)
            self._flush()
            self._format.append(f"{count}d")
            self.groups.append(slice(self._items, self._items + count))
            self._items += count
            self.size += 8 * count

    def zeros(self, count: int) -> None:
        """`count` float64 that are always 0.0 (a covariance the contract leaves unset)."""
        self._pad(8)
        self._const(bytes(8 * count))

    def double_sequence(self, count: int) -> None:
        self.uint32(count)
        self.doubles(count)

    def compile(self) -> struct.Struct:
        self._flush()
        compiled = struct.Struct("".join(self._format))
        assert compiled.size == self.size, (compiled.size, self.size)
        return compiled


def _split(stamp_ns: int) -> tuple[int, int]:
    if stamp_ns < 0:
        raise ValueError(f"stamp {stamp_ns} ns is negative")
    return divmod(stamp_ns, NS_PER_S)


class _Fixed:
    """A compiled layout: `_pack` fills a copy of its argument template (the constants in their
    places) with a stamp and the groups of float64; `_read` unpacks, checks every constant and
    returns (stamp_ns or None, the groups' values concatenated), or None for another layout."""

    def __init__(self, layout: _Layout):
        self._struct = layout.compile()
        self.size = self._struct.size
        self._checks = tuple(zip(layout.constant_items, layout.constants))
        self._groups = tuple(layout.groups)
        self._stamp = layout.stamp_item
        self._template = [None] * len(self._struct.unpack(bytes(self.size)))
        for item, constant in self._checks:
            self._template[item] = constant

    def _pack(self, stamp_ns: int | None, *groups: Sequence[float]) -> bytes:
        if len(groups) != len(self._groups):
            raise ValueError(f"{len(groups)} groups of values for a layout of {len(self._groups)}")
        args = self._template.copy()
        if self._stamp is not None:
            args[self._stamp : self._stamp + 2] = _split(stamp_ns)
        for where, values in zip(self._groups, groups):
            if len(values) != where.stop - where.start:
                raise ValueError(f"{len(values)} values for a group of {where.stop - where.start}")
            args[where] = values
        return self._struct.pack(*args)

    def _read(self, data: bytes):
        # Longer is fine: rclpy sizes a message with empty float64 sequences as if each were
        # aligned to 8, and sends those trailing bytes (never read, as by any CDR reader);
        # every count is one of the constants checked, so no content can hide there.
        if len(data) < self.size:
            return None
        items = self._struct.unpack_from(data)
        for item, constant in self._checks:
            if items[item] != constant:
                return None
        if len(self._groups) == 1:
            values = items[self._groups[0]]
        else:
            values = tuple(v for where in self._groups for v in items[where])
        stamp = (
            None if self._stamp is None else items[self._stamp] * NS_PER_S + items[self._stamp + 1]
        )
        return stamp, values


class ClockCdr(_Fixed):
    """rosgraph_msgs/Clock: the clock's Time alone."""

    def __init__(self):
        layout = _Layout()
        layout.stamp()
        super().__init__(layout)

    def encode(self, stamp_ns: int) -> bytes:
        return self._pack(stamp_ns)


class Float64Cdr(_Fixed):
    """std_msgs/Float64."""

    def __init__(self):
        layout = _Layout()
        layout.doubles(1)
        super().__init__(layout)

    def encode(self, value: float) -> bytes:
        return self._pack(None, (value,))


class OdometryCdr(_Fixed):
    """nav_msgs/Odometry with fixed frame ids; pose (position x y z, orientation x y z w) and
    twist (linear x y z, angular x y z) variable; both covariances zero (unset)."""

    def __init__(self, frame_id: str, child_frame_id: str):
        layout = _Layout()
        layout.stamp()
        layout.string(frame_id)
        layout.string(child_frame_id)
        layout.doubles(7)  # pose.pose
        layout.zeros(36)  # pose.covariance
        layout.doubles(6)  # twist.twist
        layout.zeros(36)  # twist.covariance
        super().__init__(layout)

    def encode(self, stamp_ns: int, pose: Sequence[float], twist: Sequence[float]) -> bytes:
        """`pose`: position then orientation (7); `twist`: linear then angular (6)."""
        return self._pack(stamp_ns, pose, twist)

    def read(self, data: bytes) -> tuple[int, tuple[float, ...]] | None:
        """(stamp_ns, pose then twist: 13 values) of a message of exactly this layout (frame
        ids, zero covariances), else None. The values are not checked."""
        return self._read(data)


class PoseStampedCdr(_Fixed):
    """geometry_msgs/PoseStamped with a fixed frame id; position, orientation variable."""

    def __init__(self, frame_id: str):
        layout = _Layout()
        layout.stamp()
        layout.string(frame_id)
        layout.doubles(7)
        super().__init__(layout)

    def encode(self, stamp_ns: int, pose: Sequence[float]) -> bytes:
        """`pose`: position then orientation (7)."""
        return self._pack(stamp_ns, pose)


class Vector3StampedCdr(_Fixed):
    """geometry_msgs/Vector3Stamped with a fixed frame id (the yaw setpoint)."""

    def __init__(self, frame_id: str):
        layout = _Layout()
        layout.stamp()
        layout.string(frame_id)
        layout.doubles(3)
        super().__init__(layout)

    def encode(self, stamp_ns: int, x: float, y: float, z: float) -> bytes:
        return self._pack(stamp_ns, (x, y, z))

    def read(self, data: bytes) -> tuple[int, float, float, float] | None:
        """(stamp_ns, x, y, z) of a message of exactly this layout (frame id included), else
        None."""
        fixed = self._read(data)
        return None if fixed is None else (fixed[0], *fixed[1])


class JointStateCdr(_Fixed):
    """sensor_msgs/JointState with a fixed frame id (empty by default), fixed names, and of
    position, velocity, effort the `fields` given (each as many values as names; the others
    empty sequences)."""

    def __init__(
        self, names: Sequence[str], fields: Sequence[str] = JOINT_FIELDS, frame_id: str = ""
    ):
        unknown = [f for f in fields if f not in JOINT_FIELDS]
        if unknown:
            raise ValueError(f"unknown JointState field(s) {unknown}; expected {JOINT_FIELDS}")
        if not names:
            raise ValueError("a fixed JointState layout needs at least one name")
        self.names = tuple(names)
        self.fields = tuple(f for f in JOINT_FIELDS if f in fields)
        layout = _Layout()
        layout.stamp()
        layout.string(frame_id)
        layout.uint32(len(self.names))
        for name in self.names:
            layout.string(name)
        for field in JOINT_FIELDS:
            layout.double_sequence(len(self.names) if field in self.fields else 0)
        super().__init__(layout)

    def encode(self, stamp_ns: int, *values: Sequence[float]) -> bytes:
        """One sequence of len(names) values per field of `fields`, in the order position,
        velocity, effort."""
        return self._pack(stamp_ns, *values)

    def read(self, data: bytes) -> tuple[int, tuple[float, ...]] | None:
        """(stamp_ns, the values of `fields` concatenated) of a message of exactly this layout
        (frame id, names in this order, these sequence lengths), else None. The values are not
        checked."""
        return self._read(data)


def all_finite(values: Sequence[float]) -> bool:
    """Whether every value is finite (one sum: NaN or an infinity anywhere makes it non-finite,
    and a finite sum has no NaN or infinity; an overflow to infinity errs towards False)."""
    return math.isfinite(sum(values))


# --- Any layout: single messages' fields read from their bytes -------------------------------

STAMP_FIRST_TYPES = frozenset(
    {
        "rosgraph_msgs/msg/Clock",  # Time clock
        "nav_msgs/msg/Odometry",
        "geometry_msgs/msg/PoseStamped",
        "sensor_msgs/msg/JointState",
        "nav_msgs/msg/Path",
        "diagnostic_msgs/msg/DiagnosticArray",  # std_msgs/Header header
        "geometry_msgs/msg/Vector3Stamped",
    }
)
"""Types whose CDR payload starts with a builtin_interfaces/Time (directly or as Header.stamp)."""


def cdr_leading_stamp_ns(data: bytes) -> int:
    """The Time at the start of a CDR message (after the 4-byte encapsulation header), in ns.

    Reading 8 bytes instead of deserialising lets the recorder log every message at its own
    sim time: int32 sec then uint32 nanosec, in the byte order the encapsulation names.
    """
    if len(data) < 12:
        raise ValueError(f"CDR message of {len(data)} bytes is too short for a stamp")
    little = data[1] & 1  # CDR_LE = 0x0001, CDR_BE = 0x0000
    sec = int.from_bytes(data[4:8], "little" if little else "big", signed=True)
    nanosec = int.from_bytes(data[8:12], "little" if little else "big", signed=False)
    return sec * 1_000_000_000 + nanosec


XYZW = namedtuple("XYZW", "x y z w")
"""A quaternion's components, duck-typed like geometry_msgs/Quaternion
(convert.quaternion_to_yaw)."""


@dataclass(frozen=True)
class OdomPose:
    """The part of a nav_msgs/Odometry the controller reads: stamp, position, orientation."""

    stamp_ns: int
    x: float
    y: float
    z: float
    qx: float
    qy: float
    qz: float
    qw: float

    @property
    def orientation(self) -> XYZW:
        return XYZW(self.qx, self.qy, self.qz, self.qw)


def cdr_odometry_pose(data: bytes) -> OdomPose:
    """Stamp and pose of a serialised nav_msgs/Odometry, read straight from its CDR bytes.

    The controller answers every tick from the odometry's pose alone; decoding the whole
    message (two 36-double covariances, eight nested messages) costs ~33 us per tick on the
    lockstep loop's critical path, this ~2 us. Layout (XCDR1, offsets from the end of the
    4-byte encapsulation header, primitives aligned to their size): header.stamp (int32 sec,
    uint32 nanosec), header.frame_id and child_frame_id (uint32 length with the NUL, bytes),
    then pose.pose: position x y z and orientation x y z w, seven float64. Checked against
    rclpy's serialisation in test_cdr.
    """
    endian = "<" if data[1] & 1 else ">"
    base = 4
    if len(data) < base + 16:
        raise ValueError(f"CDR Odometry of {len(data)} bytes is too short")
    sec, nanosec = struct.unpack_from(endian + "iI", data, base)
    pos = base + 8
    for _ in range(2):  # header.frame_id, child_frame_id
        pos = base + ((pos - base + 3) & ~3)
        (length,) = struct.unpack_from(endian + "I", data, pos)
        pos += 4 + length
    pos = base + ((pos - base + 7) & ~7)
    if len(data) < pos + 56:
        raise ValueError(f"CDR Odometry of {len(data)} bytes ends inside its pose")
    return OdomPose(sec * 1_000_000_000 + nanosec, *struct.unpack_from(endian + "7d", data, pos))


def cdr_path_pose_count(data: bytes) -> int:
    """The number of poses of a serialised nav_msgs/Path, read from its CDR bytes: the
    controller refuses a path longer than limits.MAX_PATH_POSES before decoding it. Layout
    (XCDR1, after the 4-byte encapsulation header): header.stamp (int32, uint32),
    header.frame_id (uint32 length with the NUL, bytes), then the poses' uint32 count, aligned
    to 4."""
    endian = "<" if data[1] & 1 else ">"
    base = 4
    if len(data) < base + 12:
        raise ValueError(f"CDR Path of {len(data)} bytes is too short")
    (length,) = struct.unpack_from(endian + "I", data, base + 8)
    pos = base + 12 + length
    pos = base + ((pos - base + 3) & ~3)
    if len(data) < pos + 4:
        raise ValueError(f"CDR Path of {len(data)} bytes ends inside its header")
    (count,) = struct.unpack_from(endian + "I", data, pos)
    return count


class _Cdr:
    """A cursor over XCDR1 bytes (after the 4-byte encapsulation header; primitives aligned to
    their size from there), for the few messages the nodes read on every tick."""

    __slots__ = ("data", "pos", "endian")

    def __init__(self, data: bytes):
        if len(data) < 4:
            raise ValueError(f"CDR message of {len(data)} bytes has no encapsulation header")
        self.data, self.pos = data, 4
        self.endian = "<" if data[1] & 1 else ">"

    def _align(self, size: int) -> None:
        self.pos = 4 + ((self.pos - 4 + size - 1) & ~(size - 1))

    def uint32(self) -> int:
        self._align(4)
        (value,) = struct.unpack_from(self.endian + "I", self.data, self.pos)
        self.pos += 4
        return value

    def stamp_ns(self) -> int:
        sec, nanosec = struct.unpack_from(self.endian + "iI", self.data, self.pos)
        self.pos += 8
        return sec * 1_000_000_000 + nanosec

    def string(self) -> str:
        length = self.uint32()
        end = self.pos + length
        if length == 0 or end > len(self.data):
            raise ValueError("CDR string runs past the message")
        text = str(self.data[self.pos : end - 1], "utf-8")  # bytes or a memoryview
        self.pos = end
        return text

    def doubles(self, count: int) -> tuple:
        if count == 0:  # an empty sequence is its length alone: no padding after it
            return ()
        self._align(8)
        end = self.pos + 8 * count
        if end > len(self.data):
            raise ValueError("CDR doubles run past the message")
        values = struct.unpack_from(f"{self.endian}{count}d", self.data, self.pos)
        self.pos = end
        return values

    def double_sequence(self) -> list:
        return list(self.doubles(self.uint32()))


@dataclass(frozen=True)
class JointStateView:
    """The fields of a sensor_msgs/JointState the nodes read (duck-typed for
    convert.joint_state_to_array), with its stamp in ns."""

    stamp_ns: int
    frame_id: str
    name: list
    position: list
    velocity: list
    effort: list


def cdr_joint_state(data: bytes) -> JointStateView:
    """A serialised sensor_msgs/JointState read straight from its CDR bytes: header (stamp,
    frame_id), then the sequences name (strings), position, velocity and effort (float64).
    Decoding it through rclpy costs a few tens of us on the lockstep's critical path; this a
    few. ValueError (or struct.error) for a message that ends early. Checked against rclpy's
    serialisation in test_cdr."""
    cdr = _Cdr(data)
    stamp = cdr.stamp_ns()
    frame = cdr.string()
    names = [cdr.string() for _ in range(cdr.uint32())]
    return JointStateView(
        stamp, frame, names, cdr.double_sequence(), cdr.double_sequence(), cdr.double_sequence()
    )


def cdr_vector3_stamped(data: bytes) -> tuple[int, str, float, float, float]:
    """(stamp_ns, frame_id, x, y, z) of a serialised geometry_msgs/Vector3Stamped (the yaw
    setpoint), read from its CDR bytes."""
    cdr = _Cdr(data)
    stamp = cdr.stamp_ns()
    frame = cdr.string()
    return (stamp, frame, *cdr.doubles(3))
