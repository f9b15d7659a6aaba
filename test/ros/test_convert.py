"""Converters of the topic contract: round trips and every kind of bad input."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Quaternion
from sensor_msgs.msg import JointState

from pliobot_msgs_py.names import ACTUATOR_NAMES
from pliobot_msgs_py.ros.convert import (
    ContractError,
    array_to_joint_state,
    joint_state_to_array,
    ns_to_time,
    quaternion_to_yaw,
    seconds_to_time,
    time_to_ns,
    time_to_seconds,
    wrap_angle,
    yaw_to_quaternion,
)


def _msg(names, velocity):
    msg = JointState()
    msg.name = list(names)
    msg.velocity = [float(v) for v in velocity]
    return msg


def test_actuator_names_are_the_eight_in_contract_order():
    assert ACTUATOR_NAMES == (
        "leg1_p1",
        "leg1_p2",
        "leg2_p1",
        "leg2_p2",
        "leg3_p1",
        "leg3_p2",
        "leg4_p1",
        "leg4_p2",
    )


def test_joint_state_any_order_maps_by_name():
    values = np.arange(8) * 0.1
    order = [5, 2, 7, 0, 1, 6, 3, 4]
    msg = _msg([ACTUATOR_NAMES[i] for i in order], [values[i] for i in order])
    np.testing.assert_array_equal(joint_state_to_array(msg), values)


def test_joint_state_round_trip_all_fields():
    pos, vel, eff = np.linspace(-1, 1, 8), np.linspace(2, 3, 8), np.linspace(-5, 5, 8)
    msg = array_to_joint_state(pos, vel, eff)
    for field, expected in (("position", pos), ("velocity", vel), ("effort", eff)):
        np.testing.assert_array_equal(joint_state_to_array(msg, field), expected)


@pytest.mark.parametrize(
    "names, velocity, fragment",
    [
        (list(ACTUATOR_NAMES[:7]) + ["leg5_p1"], [0.0] * 8, "unknown name 'leg5_p1'"),
        (list(ACTUATOR_NAMES[:7]) + ["leg1_p1"], [0.0] * 8, "duplicate name 'leg1_p1'"),
        (list(ACTUATOR_NAMES[:7]), [0.0] * 7, "missing leg4_p2"),
        (list(ACTUATOR_NAMES), [0.0] * 7, "field 'velocity' has 7 values for 8 names"),
        (list(ACTUATOR_NAMES), [0.0] * 9, "field 'velocity' has 9 values for 8 names"),
        (
            list(ACTUATOR_NAMES),
            [0.0] * 3 + [math.nan] + [0.0] * 4,
            "'velocity' of 'leg2_p2' is nan",
        ),
        (list(ACTUATOR_NAMES), [0.0] * 7 + [math.inf], "'velocity' of 'leg4_p2' is inf"),
        (list(ACTUATOR_NAMES), [-math.inf] + [0.0] * 7, "'velocity' of 'leg1_p1' is -inf"),
    ],
)
def test_joint_state_bad_input_names_the_field(names, velocity, fragment):
    with pytest.raises(ContractError) as error:
        joint_state_to_array(_msg(names, velocity))
    assert fragment in str(error.value)
    assert "field" in str(error.value)


def test_joint_state_unknown_field_and_builder_length():
    with pytest.raises(ContractError, match="unknown field 'speed'"):
        joint_state_to_array(_msg(ACTUATOR_NAMES, [0.0] * 8), field="speed")
    with pytest.raises(ContractError, match="field 'effort' has 3 values"):
        array_to_joint_state(effort=[1.0, 2.0, 3.0])


@pytest.mark.parametrize("yaw", [0.0, 0.3, -2.0, math.pi - 1e-9, -math.pi + 1e-9, 1.5 * math.pi])
def test_yaw_quaternion_round_trip(yaw):
    q = yaw_to_quaternion(yaw)
    assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-15)
    assert abs(wrap_angle(quaternion_to_yaw(q) - yaw)) < 1e-12


def test_quaternion_to_yaw_with_pitch_and_roll_matches_rotation_matrix():
    # Independent check: yaw is the heading of the rotated x axis projected on the ground
    # for a ZYX rotation with small roll and pitch.
    roll, pitch, yaw = 0.1, -0.2, 2.5
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll / 2),
        math.sin(roll / 2),
        math.cos(pitch / 2),
        math.sin(pitch / 2),
        math.cos(yaw / 2),
        math.sin(yaw / 2),
    )
    q = Quaternion(
        w=cr * cp * cy + sr * sp * sy,
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
    )
    assert abs(quaternion_to_yaw(q) - yaw) < 1e-12


def test_bad_quaternion_and_yaw_refused():
    with pytest.raises(ContractError, match="zero norm"):
        quaternion_to_yaw(Quaternion(x=0.0, y=0.0, z=0.0, w=0.0))
    with pytest.raises(ContractError, match="not finite"):
        quaternion_to_yaw(Quaternion(x=math.nan, y=0.0, z=0.0, w=1.0))
    with pytest.raises(ContractError, match="yaw is nan"):
        yaw_to_quaternion(math.nan)


def test_wrap_angle_boundaries():
    assert wrap_angle(math.pi) == -math.pi
    assert abs(wrap_angle(3 * math.pi / 2) + math.pi / 2) < 1e-15
    assert abs(wrap_angle(-3 * math.pi / 2) - math.pi / 2) < 1e-15


def test_time_conversions_exact_for_ticks():
    # 1 ms ticks over an hour: integer nanoseconds, no float drift.
    for tick in (0, 1, 999, 1000, 3_600_000):
        stamp = ns_to_time(tick * 1_000_000)
        assert time_to_ns(stamp) == tick * 1_000_000
        assert stamp.nanosec < 1_000_000_000
    assert time_to_seconds(seconds_to_time(12.345)) == pytest.approx(12.345, abs=1e-9)
    with pytest.raises(ContractError, match="negative"):
        ns_to_time(-1)
    with pytest.raises(ContractError, match="not finite"):
        seconds_to_time(math.inf)
