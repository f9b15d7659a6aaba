"""The tick's dispatch by mission mode: each mode answers with its own law of the controller, and
the yaw comes from the pose's quaternion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pliobot_control.controller import ControllerConfig, LocomotionController, PlantLimits
from pliobot_control.dispatch import Measurement, Setpoint, command
from pliobot_control.guidance import PathGuidance
from pliobot_control.mission import MissionCore
from pliobot_control.scenario import load_scenario
from pliobot_msgs_py.angles import yaw_from_quaternion
from pliobot_sim.model.kinematics import LegKinematics

plant = PlantLimits.from_config
"""The plant of config/timing.yaml and config/piezo.yaml, read when called."""

STAMP_NS = 37_000_000  # tick 37 at 1 ms


@pytest.fixture(scope="module")
def leg():
    return LegKinematics.from_config()


def _pair(leg):
    """Two controllers in the same state: one driven through `command`, one directly."""
    config = ControllerConfig.from_config(gait="trot")
    return LocomotionController(config, leg, plant()), LocomotionController(config, leg, plant())


def _quaternion(roll, pitch, yaw):
    """ZYX (yaw, then pitch, then roll) as (x, y, z, w), from the half-angle products."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll / 2),
        math.sin(roll / 2),
        math.cos(pitch / 2),
        math.sin(pitch / 2),
        math.cos(yaw / 2),
        math.sin(yaw / 2),
    )
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


@pytest.mark.parametrize("roll, pitch, yaw", [(0.0, 0.0, 0.7), (0.1, -0.2, 2.5), (-0.3, 0.4, -3.0)])
def test_yaw_from_quaternion_recovers_the_heading_under_roll_and_pitch(roll, pitch, yaw):
    q = _quaternion(roll, pitch, yaw)
    assert yaw_from_quaternion(*q) == pytest.approx(yaw, abs=1e-12)
    assert yaw_from_quaternion(*(3.0 * v for v in q)) == pytest.approx(yaw, abs=1e-12)  # any norm


def test_a_quaternion_without_a_yaw_is_refused():
    with pytest.raises(ValueError, match="zero norm"):
        yaw_from_quaternion(0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        Measurement.from_pose(0, 0.0, 0.0, (math.nan, 0.0, 0.0, 1.0), [0.0] * 8)


def test_measurement_time_is_its_stamp():
    m = Measurement.from_pose(STAMP_NS, 0.01, -0.02, _quaternion(0.0, 0.0, 0.5), [0.0] * 8)
    assert m.t_s == STAMP_NS * 1e-9 and m.stamp_ns == STAMP_NS
    assert m.yaw_rad == pytest.approx(0.5, abs=1e-15)


def test_unknown_setpoint_mode_is_refused():
    with pytest.raises(ValueError, match="'waltz' is not one of"):
        Setpoint("waltz")


def test_yaw_and_open_loop_setpoints_drive_the_controllers_own_laws(leg):
    ours, theirs = _pair(leg)
    positions = list(ours.neutral_actuators_m)
    m = Measurement.from_pose(STAMP_NS, 0.0, 0.0, _quaternion(0.0, 0.0, 0.2), positions)
    answer = command(ours, m, Setpoint.yaw(0.6))
    expected = theirs.update(m.t_s, m.yaw_rad, 0.6, positions)
    assert np.array_equal(answer.rates_m_per_s, expected) and answer.guidance is None
    assert ours.last.yaw_error_deg == pytest.approx(math.degrees(0.4))
    answer = command(ours, m, Setpoint.open_loop(0.5e-3, 1.5e-3))
    assert np.array_equal(
        answer.rates_m_per_s, theirs.update_open_loop(m.t_s, 0.5e-3, 1.5e-3, positions)
    )
    assert ours.last.steps_m == (1.5e-3, 1.5e-3, 0.5e-3, 0.5e-3)  # right legs 1, 2 longer


def test_path_setpoint_steers_by_the_guidance_and_holds_once_done(leg):
    ours, theirs = _pair(leg)
    positions = list(ours.neutral_actuators_m)
    q = _quaternion(0.0, 0.0, 0.0)
    m = Measurement.from_pose(STAMP_NS, 0.0, 0.005, q, positions)
    guidance = PathGuidance([(0.0, 0.0), (0.1, 0.0)])
    twin = PathGuidance([(0.0, 0.0), (0.1, 0.0)])
    answer = command(ours, m, Setpoint.path(guidance))
    out = twin.update(0.0, 0.005, 0.0)
    assert answer.guidance == out and out.yaw_setpoint_rad < 0.0  # 5 mm left: steer right
    expected = theirs.update(
        m.t_s,
        0.0,
        out.yaw_setpoint_rad,
        positions,
        base_step_m=theirs.config.base_step_m * out.step_scale,
    )
    assert np.array_equal(answer.rates_m_per_s, expected)
    arrived = Measurement.from_pose(STAMP_NS + 1_000_000, 0.1, 0.0, q, positions)
    answer = command(ours, arrived, Setpoint.path(guidance))
    assert answer.guidance.done
    assert np.array_equal(answer.rates_m_per_s, theirs.hold_neutral(arrived.t_s, positions))
    no_path = command(ours, arrived, Setpoint.path(None))
    assert no_path.guidance is None and not np.any(no_path.rates_m_per_s)  # at neutral: still


def test_the_mission_gives_each_modes_setpoint():
    square = MissionCore(load_scenario("square").mission, 12.0)
    assert square.setpoint(3.0) == Setpoint.yaw(square.yaw_setpoint_rad(3.0))
    spec = load_scenario("turn-left").mission
    assert MissionCore(spec, 5.0).setpoint(1.0) == Setpoint.open_loop(
        spec.left_step_m, spec.right_step_m
    )
    closed = MissionCore(load_scenario("path-square").mission, 40.0)
    points = closed.path_m()
    assert (
        closed.spec.closed
        and points[0] == points[-1]
        and len(points) == len(closed.spec.waypoints_m) + 1
    )
    with pytest.raises(ValueError, match="no per-tick setpoint"):
        closed.setpoint(0.0)
    assert square.path_m() == []


def test_a_stamped_yaw_setpoint_answers_only_its_own_tick(leg):
    """Setpoint.yaw(psi, stamp_ns) pairs with the measurement of that stamp alone; the mission's
    setpoint_at(stamp) is setpoint(t) carrying its tick's stamp."""
    ours, theirs = _pair(leg)
    positions = [0.0] * 8
    m = Measurement.from_pose(STAMP_NS, 0.0, 0.0, (0.0, 0.0, 0.0, 1.0), positions)
    psi = math.radians(4.0)
    answer = command(ours, m, Setpoint.yaw(psi, STAMP_NS))
    assert np.array_equal(answer.rates_m_per_s, theirs.update(m.t_s, 0.0, psi, positions))
    with pytest.raises(ValueError, match="answers another tick"):
        command(ours, m, Setpoint.yaw(psi, STAMP_NS + 1_000_000))
    square = MissionCore(load_scenario("square").mission, 12.0)
    stamp = 3_000_000_000
    assert square.setpoint_at(stamp) == Setpoint.yaw(square.yaw_setpoint_rad(stamp * 1e-9), stamp)
    spec = load_scenario("turn-left").mission
    assert MissionCore(spec, 5.0).setpoint_at(stamp) == MissionCore(spec, 5.0).setpoint(3.0)
