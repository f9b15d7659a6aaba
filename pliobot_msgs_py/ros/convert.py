"""Converters between the contract's messages and plain numbers.

Every converter that reads a message checks it: a wrong field never turns silently into a
wrong number. Errors are `ContractError` (a ValueError) and name the field and the value.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, Vector3Stamped
from sensor_msgs.msg import JointState

from pliobot_msgs_py.angles import wrap_rad, yaw_from_quaternion
from pliobot_msgs_py.cdr import JOINT_FIELDS
from pliobot_msgs_py.limits import YAW_SETPOINT_RANGE_RAD
from pliobot_msgs_py.names import ACTUATOR_NAMES, WORLD_FRAME
from pliobot_msgs_py.units import NS_PER_S


class ContractError(ValueError):
    """A message does not satisfy the topic contract."""


def joint_state_to_array(
    msg: JointState,
    field: str = "velocity",
    names: Sequence[str] = ACTUATOR_NAMES,
    topic: str = "actuator JointState",
) -> np.ndarray:
    """Values of `msg.<field>` as an array ordered like `names`, whatever the message's order.

    Refuses unknown, duplicate or missing names, a field whose length differs from
    `msg.name`, and NaN or infinite values.
    """
    if field not in JOINT_FIELDS:
        raise ContractError(f"{topic}: unknown field {field!r}; expected one of {JOINT_FIELDS}")
    msg_names = list(msg.name)
    values = getattr(msg, field)
    if len(values) != len(msg_names):
        raise ContractError(
            f"{topic}: field '{field}' has {len(values)} values for {len(msg_names)} names"
        )
    index = {name: i for i, name in enumerate(names)}
    seen: set[str] = set()
    for name in msg_names:
        if name not in index:
            raise ContractError(
                f"{topic}: field 'name' has unknown name {name!r}; expected {', '.join(names)}"
            )
        if name in seen:
            raise ContractError(f"{topic}: field 'name' has duplicate name {name!r}")
        seen.add(name)
    missing = [name for name in names if name not in seen]
    if missing:
        raise ContractError(f"{topic}: field 'name' is missing {', '.join(missing)}")
    out = np.empty(len(names))
    for name, value in zip(msg_names, values):
        value = float(value)
        if not math.isfinite(value):
            raise ContractError(f"{topic}: field '{field}' of {name!r} is {value!r}, not finite")
        out[index[name]] = value
    return out


def array_to_joint_state(
    position: Iterable[float] | None = None,
    velocity: Iterable[float] | None = None,
    effort: Iterable[float] | None = None,
    stamp: Time | None = None,
    names: Sequence[str] = ACTUATOR_NAMES,
) -> JointState:
    """A JointState with `names` and whichever of position, velocity, effort are given."""
    msg = JointState()
    msg.name = list(names)
    for field, values in (("position", position), ("velocity", velocity), ("effort", effort)):
        if values is None:
            continue
        values = [float(v) for v in values]
        if len(values) != len(names):
            raise ContractError(f"field '{field}' has {len(values)} values for {len(names)} names")
        setattr(msg, field, values)
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


wrap_angle = wrap_rad
"""Angle wrapped to [-pi, pi) (pliobot_msgs_py.angles.wrap_rad)."""


def yaw_to_quaternion(yaw_rad: float) -> Quaternion:
    """Rotation by `yaw_rad` about z (REP 103, counter-clockwise positive)."""
    if not math.isfinite(yaw_rad):
        raise ContractError(f"yaw is {yaw_rad!r}, not finite")
    half = 0.5 * yaw_rad
    return Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw (rad, [-pi, pi]) of a geometry_msgs/Quaternion (angles.yaw_from_quaternion)."""
    try:
        return yaw_from_quaternion(q.x, q.y, q.z, q.w)
    except ValueError as error:
        raise ContractError(str(error)) from None


def ns_to_time(t_ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time (exact)."""
    if t_ns < 0:
        raise ContractError(f"time {t_ns} ns is negative")
    sec, nanosec = divmod(int(t_ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def time_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def seconds_to_time(t_s: float) -> Time:
    """Seconds -> Time, rounded to the nearest nanosecond."""
    if not math.isfinite(t_s):
        raise ContractError(f"time {t_s!r} s is not finite")
    return ns_to_time(round(t_s * NS_PER_S))


def time_to_seconds(stamp: Time) -> float:
    return time_to_ns(stamp) / NS_PER_S


def yaw_setpoint_message(stamp_ns: int, yaw_rad: float) -> Vector3Stamped:
    """The `/pliobot/yaw_setpoint` of the tick stamped `stamp_ns`: frame `world`, vector
    (0, 0, psi_ref), the setpoint as a rotation vector about world z (docs/design.md section 6)."""
    msg = Vector3Stamped()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.vector.z = float(yaw_rad)
    return msg


def yaw_setpoint_from_message(
    msg: Vector3Stamped, topic: str = "/pliobot/yaw_setpoint"
) -> tuple[int, float]:
    """(stamp_ns, psi_ref) of a yaw setpoint; ContractError naming the field when its frame is
    not `world`, its vector has x or y components, or psi_ref is not finite or outside
    [-pi, pi]."""
    v = msg.vector
    return checked_yaw_setpoint(
        time_to_ns(msg.header.stamp), msg.header.frame_id, v.x, v.y, v.z, topic
    )


def checked_yaw_setpoint(
    stamp_ns: int, frame_id: str, x: float, y: float, z: float, topic: str = "/pliobot/yaw_setpoint"
) -> tuple[int, float]:
    """yaw_setpoint_from_message on the message's fields (as cdr.cdr_vector3_stamped reads
    them from its bytes)."""
    if frame_id != WORLD_FRAME:
        raise ContractError(
            f"{topic}: field 'header.frame_id' is {frame_id!r}, expected {WORLD_FRAME!r}"
        )
    if x != 0.0 or y != 0.0:
        raise ContractError(
            f"{topic}: field 'vector' is ({x!r}, {y!r}, {z!r}); a yaw "
            "setpoint is a rotation about z alone, (0, 0, psi_ref)"
        )
    yaw = float(z)
    if not math.isfinite(yaw):
        raise ContractError(f"{topic}: field 'vector.z' is {yaw!r}, not finite")
    low, high = YAW_SETPOINT_RANGE_RAD
    if not low <= yaw <= high:
        raise ContractError(f"{topic}: field 'vector.z' = {yaw!r} rad is outside [-pi, pi]")
    return stamp_ns, yaw
