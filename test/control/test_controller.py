"""LocomotionController core: config, determinism, and the integrated rates through FK."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from reference_controller import ReferenceController

from pliobot_control.allocation import allocate
from pliobot_control.controller import (
    ControllerConfig,
    LocomotionController,
    PlantLimits,
    TurnAllocation,
)
from pliobot_control.trajectory import foot_offset
from pliobot_msgs_py.params import ParameterError, config_files, load, load_params
from pliobot_msgs_py.timing import TimingParams
from pliobot_sim.model import piezo
from pliobot_sim.model.kinematics import LegKinematics

plant = PlantLimits.from_config
"""The plant of config/timing.yaml and config/piezo.yaml, read when called."""

TS = 1e-3


@pytest.fixture(scope="module")
def leg():
    return LegKinematics.from_config()


@pytest.fixture(scope="module")
def config():
    return ControllerConfig.from_config()


def _run_open_loop(ctl, leg, left, right, ticks, t0=0.0, feed_positions=True):
    """Integrate the rates like an ideal actuator: p(t + Ts) = p(t) + rate Ts. Returns (t, FK feet,
    records); feet[k] is the FK of the positions at t0 + k Ts for the 4 legs, (ticks+1, 4, 2)."""
    c = ctl.config
    steps = np.array([right, right, left, left])
    phases0 = ctl.gait.phases_array(t0)
    dx, dy = foot_offset(
        phases0, steps, c.trajectory, c.lift_m, c.retraction_ratio, c.swing_fraction
    )
    n = leg.neutral_foot_m
    p = leg.actuators_from_foot(n[0] + dx, n[1] + dy).reshape(8)
    ctl.reset(t0, p)
    feet, records = [leg.foot_from_actuators(p[0::2], p[1::2])], []
    for k in range(ticks):
        t = t0 + k * TS
        rates = ctl.update_open_loop(t, left, right, p if feed_positions else None)
        p = p + rates * TS
        feet.append(leg.foot_from_actuators(p[0::2], p[1::2]))
        records.append(ctl.last)
    return t0 + TS * np.arange(ticks + 1), np.array(feet), records


def _expected_feet(ctl, leg, t, left, right):
    c = ctl.config
    steps = np.array([right, right, left, left])
    dx, dy = foot_offset(
        ctl.gait.phases_array(t),
        steps,
        c.trajectory,
        c.lift_m,
        c.retraction_ratio,
        c.swing_fraction,
    )
    return np.stack([leg.neutral_foot_m[0] + dx, leg.neutral_foot_m[1] + dy], axis=-1)


# -- config ----------------------------------------------------------------------------------


def test_config_is_the_files_values(config):
    """`from_config` is config/controller.yaml as it is (read independently here); a bare
    ControllerConfig() has no values to run with and says how to build one."""
    files = load_params(config_files("controller"))
    assert dataclasses.asdict(config) == {
        f.name: files[f"controller.{f.name}"] for f in dataclasses.fields(ControllerConfig)
    }
    assert config == load(ControllerConfig)
    with pytest.raises(
        ParameterError,
        match=r"^parameter 'controller\.frequency_hz' has no value: "
        r"build ControllerConfig from the files",
    ):
        ControllerConfig()
    assert (config.kp_m_per_deg, config.ki_m_per_deg_s, config.kd_m_s_per_deg) == (
        1.5e-4,
        8e-6,
        1e-10,
    )
    steering = ControllerConfig.from_config(gains="steering")
    assert (steering.kp_m_per_deg, steering.ki_m_per_deg_s, steering.kd_m_s_per_deg) == (
        4e-5,
        5e-7,
        1e-9,
    )
    assert (
        dataclasses.replace(
            steering, kp_m_per_deg=1.5e-4, ki_m_per_deg_s=8e-6, kd_m_s_per_deg=1e-10
        )
        == config
    )
    assert ControllerConfig.from_config(gait="trot").gait == "trot"  # scenario overrides


@pytest.mark.parametrize(
    "name,value,pattern",
    [
        ("frequency_hz", 0.0, r"'controller.frequency_hz' = 0.0 is outside \(0, inf\]"),
        ("gait", "gallop", r"'controller.gait' = 'gallop' is not one of"),
        ("trajectory", "spline", r"'controller.trajectory' = 'spline' is not one of"),
        ("base_step_m", 3e-3, r"'controller.base_step_m' = 0.003 is outside \[-0.002, 0.002\]"),
        ("rate_limit_m_per_s", 0.0, r"'controller.rate_limit_m_per_s' = 0.0 is outside"),
        ("stroke_fraction", 1.1, r"'controller.stroke_fraction' = 1.1 is outside \(0, 1\]"),
        ("kp_m_per_deg", -1.0, r"'controller.kp_m_per_deg' = -1.0 is outside \[0, 1\]"),
        ("retraction_ratio", 1.5, r"'controller.retraction_ratio' = 1.5 is outside \[0, 1\]"),
        ("turn_efficiency", 0.0, r"'controller.turn_efficiency' = 0.0 is outside \(0, 1\]"),
        ("turn_efficiency", float("nan"), r"'controller.turn_efficiency' must be finite, got nan"),
        ("swing_fraction", 0.0, r"'controller.swing_fraction' = 0.0 is outside \(0, 1\)"),
        ("swing_fraction", 1.0, r"'controller.swing_fraction' = 1.0 is outside \(0, 1\)"),
        ("swing_fraction", float("nan"), r"'controller.swing_fraction' must be finite, got nan"),
        ("max_control_m", 3e-3, r"unknown parameter.*controller.max_control_m"),  # derived
        (
            "control_period_s",
            1e-3,
            r"unknown parameter.*controller.control_period_s",
        ),  # timing.yaml
    ],
)
def test_config_range_errors_name_parameter_value_and_range(name, value, pattern):
    with pytest.raises(ParameterError, match=pattern):
        ControllerConfig.from_config(**{name: value})


def test_config_unknown_parameter_refused():
    with pytest.raises(ParameterError, match="controller.base_step_mm"):
        ControllerConfig.from_config(base_step_mm=1.0)
    with pytest.raises(ParameterError, match="gain profile"):
        ControllerConfig.from_config(gains="fast")


@pytest.mark.parametrize("base_step_m", [0.0005, 1e-3, -1.5e-3])
def test_anti_windup_level_follows_the_base_step(leg, base_step_m):
    """A smaller base step alone is accepted: u_max is derived, Smax + |S0| (Eq. 48), the
    level beyond which neither side's clamped step changes; the PID saturates at eta u_max."""
    config = ControllerConfig.from_config(base_step_m=base_step_m)
    assert config.max_control_m == config.max_step_m + abs(base_step_m)
    ctl = LocomotionController(config, leg, plant())
    assert ctl.pid.u_max == config.turn_efficiency * config.max_control_m
    smax = config.max_step_m
    for sign in (1.0, -1.0):
        right, _, left, _ = allocate(sign * config.max_control_m, base_step_m, smax)
        assert (right, left) == (sign * smax, -sign * smax)  # both sides clamped
        right, _, left, _ = allocate(sign * 0.99 * config.max_control_m, base_step_m, smax)
        assert min(abs(right), abs(left)) < smax  # below it, one still moves


def test_control_period_is_the_plants(config, leg):
    """Ts is the plant's (the run's TimingParams), never the controller config's: the PID, the
    rate limits and the kernel's look-ahead all take the plant's."""
    timing = load(TimingParams)
    assert timing.control_period_s == TS == plant().control_period_s
    ctl = LocomotionController(config, leg, plant())
    assert ctl.control_period_s == ctl.driving.ts == ctl.pid.ts == TS
    slow = PlantLimits(2 * TS, plant().free_stroke_m)
    assert LocomotionController(config, leg, slow).driving.ts == 2 * TS


def test_frequency_checked_against_the_plants_period(leg):
    """At least two ticks a gait cycle: f <= 1 / (2 Ts), checked when the controller is built
    on its plant (the ROS parameter's range cannot know Ts)."""
    top = ControllerConfig.from_config(frequency_hz=0.5 / TS)
    LocomotionController(top, leg, plant())
    over = ControllerConfig.from_config(frequency_hz=600.0)
    with pytest.raises(
        ParameterError,
        match=r"'controller.frequency_hz' = 600.0 is outside "
        r"\(0, 500\]",
    ):
        LocomotionController(over, leg, plant())
    LocomotionController(over, leg, PlantLimits(TS / 2, plant().free_stroke_m))


def test_unreachable_trajectory_refused(leg):
    with pytest.raises(ParameterError, match="out of the leg's reach"):
        LocomotionController(
            ControllerConfig.from_config(max_step_m=0.01, base_step_m=0.0), leg, plant()
        )


def test_stroke_limit_within_piezo_free_stroke_and_above_nominal_need(config, leg):
    # The amplitude limit must not exceed what the piezo can do unloaded (Eq. 6 at the maximum
    # field) and must not cut a nominal trajectory at any |S| <= Smax.
    free = piezo.free_stroke_m(piezo.load_piezo_params())
    limit = LocomotionController(config, leg, plant()).driving.amplitude_limit_m
    assert limit == config.amplitude_limit_m(plant()) == config.stroke_fraction * free
    assert limit <= free == leg.stroke_limit_m == plant().free_stroke_m
    p = np.arange(4000) / 4000.0
    need = 0.0
    for kind in ("quintic", "cycloid"):
        for s in np.linspace(-config.max_step_m, config.max_step_m, 9):
            dx, dy = foot_offset(p, s, kind, config.lift_m, config.retraction_ratio)
            n = leg.neutral_foot_m
            need = max(need, np.abs(leg.actuators_from_foot(n[0] + dx, n[1] + dy)).max())
    assert need < limit


def test_amplitude_limit_follows_the_plants_piezo(config):
    """Halve the piezo's drive field: the free stroke halves (Eq. 6 is linear in E3), and the
    legs' stroke limit and the controller's amplitude limit follow it; a controller whose legs
    and plant come from different piezos is refused."""
    full = piezo.load_piezo_params()
    weak = dataclasses.replace(full, max_field_v_per_m=full.max_field_v_per_m / 2)
    timing = load(TimingParams)
    free = piezo.free_stroke_m(weak)
    assert free == pytest.approx(piezo.free_stroke_m(full) / 2, rel=1e-12)
    leg = LegKinematics.from_config({"piezo.max_field_v_per_m": weak.max_field_v_per_m})
    assert leg.stroke_limit_m == free
    ctl = LocomotionController(config, leg, PlantLimits.of(timing, weak))
    assert ctl.driving.amplitude_limit_m == config.stroke_fraction * free
    with pytest.raises(ParameterError, match="stroke limit"):
        LocomotionController(config, leg, PlantLimits.of(timing, full))


# -- behaviour -------------------------------------------------------------------------------


@pytest.mark.parametrize("gait", ["pace", "trot"])
@pytest.mark.parametrize("trajectory", ["quintic", "cycloid"])
@pytest.mark.parametrize("swing_fraction", [0.5, 0.3])
def test_open_loop_integrated_rates_reproduce_trajectory_through_fk(
    leg, gait, trajectory, swing_fraction
):
    # Targets are the trajectory at t + Ts, so integrating the (unlimited) rates lands exactly on it
    # at every tick: p + ((target - p)/Ts) Ts = target up to one rounding (~1e-20 m on 1e-4 m), and
    # FK(IK(x)) = x to ~1e-15 m (closed forms). 1e-10 m (0.1 nm) bounds that with a wide margin
    # and is 1e-7 of the 1 mm lift.
    config = ControllerConfig.from_config(
        gait=gait, trajectory=trajectory, swing_fraction=swing_fraction
    )
    for left, right in ((1e-3, 1e-3), (0.2e-3, 2e-3), (2e-3, -2e-3)):
        ctl = LocomotionController(config, leg, plant())
        t, feet, records = _run_open_loop(ctl, leg, left, right, ticks=60, t0=0.0123)
        assert np.abs(feet - _expected_feet(ctl, leg, t, left, right)).max() < 1e-10
        assert all(r.rate_limited == 0 and r.amplitude_limited == 0 for r in records)
        assert np.allclose(records[-1].feet_m, feet[-1], rtol=0, atol=1e-10)


@pytest.mark.parametrize("gait", ["pace", "trot"])
@pytest.mark.parametrize("trajectory", ["quintic", "cycloid"])
@pytest.mark.parametrize("swing_fraction", [0.5, 0.3])
def test_nominal_trajectories_need_under_the_rate_limit_with_margin(
    leg, gait, trajectory, swing_fraction
):
    # The max rate is chosen as 2x the fastest nominal rate; check every |S| <= Smax over a cycle
    # stays below 0.6 of it (measured peaks over |S| <= Smax: 0.057 m/s with tf = T/2, 0.063 m/s
    # with the swing in 0.3 T, of 0.15 m/s).
    config = ControllerConfig.from_config(
        gait=gait, trajectory=trajectory, swing_fraction=swing_fraction
    )
    ctl = LocomotionController(config, leg, plant())
    peak = 0.0
    for s in (-2e-3, -1e-3, 0.0, 1e-3, 2e-3):
        ctl.reset(0.0)
        _run_open_loop(ctl, leg, s, s, ticks=1, t0=0.0)  # start on the trajectory
        for k in range(1, 26):  # one 40 Hz cycle, positions = the controller's own commands
            peak = max(peak, np.abs(ctl.update_open_loop(k * TS, s, s)).max())
            assert ctl.last.rate_limited == 0 and ctl.last.amplitude_limited == 0
    assert peak < 0.6 * config.rate_limit_m_per_s


def test_none_positions_use_own_commanded_positions(leg, config):
    a, b = LocomotionController(config, leg, plant()), LocomotionController(config, leg, plant())
    _, feet_a, _ = _run_open_loop(a, leg, 0.5e-3, 1.5e-3, ticks=40, feed_positions=True)
    _, feet_b, _ = _run_open_loop(b, leg, 0.5e-3, 1.5e-3, ticks=40, feed_positions=False)
    assert np.abs(feet_a - feet_b).max() < 1e-12


def test_start_from_neutral_then_step_reversal_is_rate_limited(leg, config):
    # reset() without positions assumes the neutral pose (P = 0, config/leg.yaml). The first target
    # (S = 2 mm, phase 0 and 0.5 at t + Ts) is ~40 um away: inside one tick's 75 um (the rate
    # limit of this test, 0.075 m/s), so the actuators are on the trajectory after tick 1.
    # Reversing the right side to S = -2 mm at t = 9 ms (target phase 0.4, dx = +1.52 mm ->
    # -1.52 mm) asks ~120 um of P2 in one tick: the rate limit caps it at 75 um/tick and the
    # actuators catch up on the next tick.
    config = dataclasses.replace(config, rate_limit_m_per_s=0.075)
    ctl = LocomotionController(config, leg, plant())
    ctl.reset(0.0)
    p = np.array(ctl.neutral_actuators_m)
    assert np.allclose(p, 0.0, atol=1e-15)
    limited, right = [], 2e-3
    for k in range(30):
        if k == 9:
            right = -2e-3
        rates = ctl.update_open_loop(k * TS, 2e-3, right)
        assert np.abs(rates).max() <= config.rate_limit_m_per_s * (1 + 1e-12)
        limited.append(ctl.last.rate_limited)
        p = p + rates * TS
        if k == 0 or k > 11:
            feet = leg.foot_from_actuators(p[0::2], p[1::2])
            expected = _expected_feet(ctl, leg, (k + 1) * TS, 2e-3, right)
            assert np.abs(feet - expected).max() < 1e-10, k
    assert sum(limited[:9]) == 0
    assert limited[9] == 2  # leg1_p2, leg2_p2
    assert sum(limited[10:]) == 0


def _closed_loop_inputs(n=300):
    t = np.arange(n) * TS
    yaw = 0.2 * np.sin(7.0 * t) - 0.05
    setpoint = np.where(t < 0.1, 0.0, math.radians(30.0))
    return t, yaw, setpoint


def test_deterministic_two_instances(leg, config):
    a, b = LocomotionController(config, leg, plant()), LocomotionController(config, leg, plant())
    t, yaw, setpoint = _closed_loop_inputs()
    for k in range(len(t)):
        ra = a.update(t[k], yaw[k], setpoint[k])
        rb = b.update(t[k], yaw[k], setpoint[k])
        assert np.array_equal(ra, rb)
        assert a.last == b.last
    # reset and replay reproduces a fresh run bit for bit
    a.reset(0.0)
    fresh = LocomotionController(config, leg, plant())
    for k in range(50):
        assert np.array_equal(
            a.update(t[k], yaw[k], setpoint[k]), fresh.update(t[k], yaw[k], setpoint[k])
        )


def test_closed_loop_signs_follow_table2(leg, config):
    ctl = LocomotionController(config, leg, plant())
    ctl.update(0.0, 0.0, math.radians(10.0))  # target 10 deg CCW
    r = ctl.last
    assert r.yaw_error_deg == pytest.approx(10.0)
    assert r.u_m == pytest.approx(1.5e-3 + 8e-6 * 1e-3 * 10.0, rel=1e-12)
    assert r.steps_m[0] == r.steps_m[1] == config.max_step_m  # right: S0 + u clamped
    assert r.steps_m[2] == r.steps_m[3] == pytest.approx(config.base_step_m - r.u_m)
    ctl.reset(0.0)
    ctl.update(0.0, 0.0, math.radians(-10.0))  # target CW: left side longer
    assert ctl.last.steps_m[0] < ctl.last.steps_m[2]


def test_closed_loop_turns_toward_setpoint_on_differential_model(leg, config):
    # Drive the differential-stride model (Eqs. 37 and 41: v = 2 S f, omega = (vr - vl) / L, with
    # an assumed track L = 10 mm) with the controller's own step lengths: the yaw must settle on a
    # 30 deg setpoint. Loop gain per tick: 2 Kp * 2 f / L * Ts = 0.137 deg per deg, stable.
    ctl = LocomotionController(config, leg, plant())
    yaw, track = 0.0, 0.01
    for k in range(1000):
        ctl.update(k * TS, yaw, math.radians(30.0))
        s = ctl.last.steps_m
        yaw += (2 * s[0] * config.frequency_hz - 2 * s[2] * config.frequency_hz) / track * TS
    assert math.degrees(yaw) == pytest.approx(30.0, abs=0.05)


def test_turn_efficiency_restores_the_loop_of_a_robot_that_does_not_slip(leg, config):
    # The same differential-stride model, but the robot turns at eta = 0.434 of Eq. 39 (a trot's
    # sliding diagonal, pliobot_sim.model.turning.skid_efficiency). The paper's Eq. 48 (eta = 1 in
    # the allocation) is slower on it; allocating u / eta gives back, tick for tick, the yaw of the
    # robot without slip under the plain Eq. 48 (steps unclamped: a 2 deg setpoint, S0 + u /
    # eta <= 1.7 mm). The PID saturates where the steps stop changing: at eta u_max.
    eta, track, setpoint = 0.434, 0.014, math.radians(2.0)

    def yaw_history(turn_efficiency, plant_eta):
        ctl = LocomotionController(
            dataclasses.replace(config, turn_efficiency=turn_efficiency), leg, plant()
        )
        yaw, out = 0.0, []
        for k in range(300):
            ctl.update(k * TS, yaw, setpoint)
            s = ctl.last.steps_m
            assert max(abs(v) for v in s) < config.max_step_m
            yaw += plant_eta * (2 * s[0] - 2 * s[2]) * config.frequency_hz / track * TS
            out.append(yaw)
        return np.array(out), ctl

    no_slip, _ = yaw_history(1.0, 1.0)
    paper_on_slip, _ = yaw_history(1.0, eta)
    compensated, ctl = yaw_history(eta, eta)
    np.testing.assert_allclose(compensated, no_slip, rtol=1e-12, atol=1e-15)
    k = np.argmax(no_slip > 0.9 * setpoint)  # 90 % rise of the no-slip loop
    assert paper_on_slip[k] < 0.7 * setpoint  # uncompensated: well behind it
    assert ctl.pid.u_max == pytest.approx(eta * config.max_control_m)


def test_turn_allocation_is_eq_48_on_u_over_eta_and_saturates_where_the_steps_stop(config):
    """S = S0 -+ u / eta (right side +), clamped to Smax; |u| beyond eta u_max moves no step."""
    eta = 0.4
    allocation = TurnAllocation.of(dataclasses.replace(config, turn_efficiency=eta))
    assert allocation.steps(0.2e-3, 1e-3) == pytest.approx(
        (1.5e-3, 1.5e-3, 0.5e-3, 0.5e-3), abs=1e-15
    )
    assert allocation.max_u_m == pytest.approx(eta * config.max_control_m)
    smax, s0 = config.max_step_m, config.base_step_m
    assert allocation.steps(allocation.max_u_m, s0) == (smax, smax, -smax, -smax)
    assert allocation.max_control_m <= smax + abs(s0)  # saturating_control_m: no dead band


def test_open_loop_clamps_and_leaves_pid_alone(leg, config):
    ctl = LocomotionController(config, leg, plant())
    ctl.update(0.0, 0.0, 0.1)
    before = (ctl.pid.error_sum, ctl.pid.error_prev)
    ctl.update_open_loop(TS, 3e-3, -5e-3)
    assert ctl.last.steps_m == (-2e-3, -2e-3, 2e-3, 2e-3)
    assert math.isnan(ctl.last.yaw_error_deg) and math.isnan(ctl.last.u_m)
    assert (ctl.pid.error_sum, ctl.pid.error_prev) == before


def test_trot_pairs_diagonals_in_record(leg):
    ctl = LocomotionController(ControllerConfig.from_config(gait="trot"), leg, plant())
    ctl.update_open_loop(0.003, 1e-3, 1e-3)
    ph = ctl.last.phases
    assert ph[0] == ph[3] and ph[1] == ph[2] and (ph[1] - ph[0]) % 1.0 == pytest.approx(0.5)
    assert ctl.last.feet_m[0] == ctl.last.feet_m[3]


def test_bad_positions_length_refused(leg, config):
    ctl = LocomotionController(config, leg, plant())
    with pytest.raises(ValueError, match="8 values"):
        ctl.update(0.0, 0.0, 0.0, [0.0] * 7)
    with pytest.raises(ValueError, match="8 values"):
        ctl.reset(0.0, [0.0] * 9)


def test_replace_config_keeps_pid_state_and_commanded_positions():
    leg = LegKinematics.from_config()
    a = LocomotionController(ControllerConfig.from_config(), leg, plant())
    b = LocomotionController(ControllerConfig.from_config(), leg, plant())
    for k in range(30):
        a.update(k * 1e-3, 0.0, 0.2)
        b.update(k * 1e-3, 0.0, 0.2)
    new = dataclasses.replace(a.config, kp_m_per_deg=3e-4)
    a.replace_config(new)
    assert a.config.kp_m_per_deg == 3e-4
    assert a.pid.error_sum == b.pid.error_sum and a._commanded == b._commanded
    # Same next tick as a controller whose only difference is Kp, PID state carried over:
    b.pid.kp = 3e-4
    np.testing.assert_array_equal(a.update(0.030, 0.0, 0.2), b.update(0.030, 0.0, 0.2))


# -- the tick kernel against the oracle (test/control/reference_controller.py) ------------------


def _replay(ctl, ref, rng, ticks, yaw_gain):
    """Feed both controllers one sequence of states, built as it goes: the actuators integrate the
    rates with a little measurement noise (fed as float64 arrays, float32 arrays, lists or not at
    all), the yaw turns with the step difference (Eq. 39's sign) plus noise and wraps past
    +-180 deg, the setpoint steps, S0 is scaled at times (as path guidance does), and every mode
    comes up: closed loop, open loop with steps beyond Smax, hold neutral, a reset to measured
    positions. Returns the number of ticks with a rate-limited and an amplitude-limited actuator."""
    c = ctl.config
    p = np.array(ctl.neutral_actuators_m)
    yaw = 3.0
    limited = [0, 0]
    for k in range(ticks):
        t = 0.37e-3 + k * TS
        setpoint = [0.0, 2.5, -2.9, 0.4][(k // 150) % 4]
        form = k % 5
        noisy = p + 2e-7 * rng.standard_normal(8)
        positions = (noisy, noisy.astype(np.float32), noisy.tolist(), None, noisy)[form]
        mode = (k // 97) % 7
        if mode in (0, 1, 2, 3):
            base = None if mode != 3 else c.base_step_m * float(rng.uniform(0.0, 1.0))
            got = ctl.update(t, yaw, setpoint, positions, base)
            want = ref.update(t, yaw, setpoint, positions, base)
        elif mode in (4, 5):
            left, right = rng.uniform(-1.5 * c.max_step_m, 1.5 * c.max_step_m, 2)
            got = ctl.update_open_loop(t, left, right, positions)
            want = ref.update_open_loop(t, left, right, positions)
        else:
            got = ctl.hold_neutral(t, positions)
            want = ref.hold_neutral(t, positions)
        assert got.dtype == np.float64 and got.shape == (8,)
        assert got.tobytes() == want.tobytes(), f"tick {k}: {got} != {want}"
        if mode < 6:
            record = ctl.last
            assert record.commanded_m == tuple(ref.commanded)
            limited[0] += record.rate_limited > 0
            limited[1] += record.amplitude_limited > 0
        if k % 400 == 399:
            ctl.reset(t, p)
            ref.reset(t, p)
        p = p + got * TS
        steps = ctl.last.steps_m if ctl.last is not None else (0.0,) * 4
        yaw = math.remainder(
            yaw + yaw_gain * (steps[0] - steps[2]) + 1e-3 * rng.standard_normal(), 2.0 * math.pi
        )
    return limited


@pytest.mark.parametrize("gait", ["trot", "pace"])
@pytest.mark.parametrize(
    "trajectory,swing_fraction", [("quintic", 0.5), ("cycloid", 0.5), ("quintic", 0.3)]
)
def test_rates_equal_the_oracle_to_the_last_bit(leg, gait, trajectory, swing_fraction):
    """The tick kernel against the plain-Python oracle over 2800 ticks of every mode: the same
    rates bit for bit, and the same commanded positions, with the paper's limits, with a turn
    efficiency below 1 and a backward base step, and with a tight rate and stroke limit so that
    both limits act on many ticks."""
    rng = np.random.default_rng(18)
    for overrides in (
        {},
        {"turn_efficiency": 0.37, "base_step_m": -0.7e-3},
        {"rate_limit_m_per_s": 0.02, "stroke_fraction": 0.1},
    ):
        config = ControllerConfig.from_config(
            gait=gait, trajectory=trajectory, swing_fraction=swing_fraction, **overrides
        )
        ctl, ref = (
            LocomotionController(config, leg, plant()),
            ReferenceController(config, leg, plant()),
        )
        rate_ticks, amplitude_ticks = _replay(ctl, ref, rng, 2800, yaw_gain=2.0)
        if "stroke_fraction" in overrides:
            assert rate_ticks > 100 and amplitude_ticks > 100


def test_replace_config_mid_run_keeps_the_oracle(leg, config):
    """New gains and steps between ticks: the kernel's constants are rebuilt for the new config."""
    rng = np.random.default_rng(5)
    ctl, ref = LocomotionController(config, leg, plant()), ReferenceController(config, leg, plant())
    _replay(ctl, ref, rng, 300, yaw_gain=2.0)
    new = dataclasses.replace(config, gait="trot", kp_m_per_deg=3e-4, lift_m=0.8e-3)
    pid = (ctl.pid.error_sum, ctl.pid.error_prev)
    ctl.replace_config(new)
    assert (ctl.pid.error_sum, ctl.pid.error_prev) == pid
    fresh = ReferenceController(new, leg, plant())
    fresh.pid.error_sum, fresh.pid.error_prev, fresh.pid.first = pid[0], pid[1], False
    fresh.commanded = list(ctl._commanded)
    _replay(ctl, fresh, rng, 300, yaw_gain=2.0)


@pytest.mark.parametrize("gait", ["trot", "pace"])
def test_foot_targets_are_the_oracles(leg, gait):
    """`foot_targets` (the kernel's foot points at t_s, which the lab ramps to) gives the
    oracle's phases frac(f t_s + offset) and feet around the neutral point to the last bit."""
    config = ControllerConfig.from_config(gait=gait)
    ctl, ref = LocomotionController(config, leg, plant()), ReferenceController(config, leg, plant())
    rng = np.random.default_rng(11)
    for t_s in np.concatenate([[0.0, 1e-3, 0.0125], rng.uniform(-1.0, 30.0, 300)]).tolist():
        steps = tuple(rng.uniform(-config.max_step_m, config.max_step_m, 4).tolist())
        phases, xs, ys = ctl.foot_targets(t_s, steps)
        base = config.frequency_hz * t_s
        want = [(base + offset) % 1.0 for offset in ref.offsets]
        assert phases == tuple(want)
        for i in range(4):
            fx, fy = ref.shape(want[i])
            assert (xs[i], ys[i]) == (ref.nx + steps[i] * fx, ref.ny + config.lift_m * fy)


def test_tick_record_is_built_from_the_tick(leg, config):
    """`last` (built when asked) holds the tick's own values: the foot targets are the IK inputs
    of its targets, and commanded = current + rate Ts."""
    ctl = LocomotionController(config, leg, plant())
    assert ctl.last is None
    rates = ctl.update(0.0123, 0.1, 0.0)
    record = ctl.last
    assert record is ctl.last and record.t_s == 0.0123
    for i, (x, y) in enumerate(record.feet_m):
        assert tuple(leg.actuators_from_foot(x, y)) == record.actuator_targets_m[2 * i : 2 * i + 2]
    current = ctl.neutral_actuators_m
    np.testing.assert_allclose(
        record.commanded_m, np.array(current) + rates * TS, rtol=0, atol=1e-18
    )
    ctl.reset()
    assert ctl.last is None
