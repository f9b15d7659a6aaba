"""Run metrics and the judge's summary on synthetic trajectories with known answers.

Tolerances: 1e-12 where the metric is exact arithmetic on exact inputs (lines, offsets); where
a crossing time is interpolated linearly on a smooth curve the error is the curve's bend over one
sample, O(dt^2 / tau), stated at each assert.
"""

import json
import math

import numpy as np
import pytest

from pliobot_control.lab import judge, metrics, path_metrics
from pliobot_control.lab.run_data import RunData
from pliobot_control.scenario import scenario_from_dict
from pliobot_sim.model import turning

DT = 1e-3


def _time(duration_s, dt=DT):
    return np.arange(0.0, duration_s + 0.5 * dt, dt)


# ---------------------------------------------------------------------- straight line


def test_lateral_deviation_of_a_line_with_offset_and_slope():
    # y = 2 mm + 0.01 x against the line y = 0 along +x: d = y exactly at every sample.
    x = np.linspace(0.0, 0.1, 1001)
    y = 0.002 + 0.01 * x
    dev = metrics.lateral_deviation(x, y, origin_xy_m=(0.0, 0.0), heading_rad=0.0)
    assert dev.max_abs_m == pytest.approx(0.003, abs=1e-15)
    assert dev.signed_at_max_m == pytest.approx(0.003, abs=1e-15)
    assert dev.max_left_m == pytest.approx(0.003, abs=1e-15) and dev.max_right_m == 0.0
    # rms of an arithmetic sequence, computed independently: mean of squares of a + b x.
    assert dev.rms_m == pytest.approx(math.sqrt(np.mean((0.002 + 0.01 * x) ** 2)), rel=1e-12)


def test_lateral_deviation_is_invariant_to_rotating_the_whole_run():
    # The same run rotated by 0.7 rad and shifted, with the line rotated alike: same numbers;
    # an offset to the right (negative d) keeps its sign.
    x = np.linspace(0.0, 0.1, 501)
    y = -0.001 - 0.02 * x
    c, s = math.cos(0.7), math.sin(0.7)
    xr, yr = 0.05 + c * x - s * y, -0.03 + s * x + c * y
    dev = metrics.lateral_deviation(xr, yr, origin_xy_m=(0.05, -0.03), heading_rad=0.7)
    assert dev.signed_at_max_m == pytest.approx(-0.003, abs=1e-14)
    assert dev.max_right_m == pytest.approx(0.003, abs=1e-14) and dev.max_left_m == 0.0


def test_lateral_deviation_default_line_is_the_start_pose_heading():
    # A straight walk along its own initial heading deviates by nothing.
    x = np.linspace(0.0, 0.1, 101)
    y = 0.5 * x
    yaw = np.full_like(x, math.atan(0.5))
    assert metrics.lateral_deviation(x, y, yaw_rad=yaw).max_abs_m == pytest.approx(0.0, abs=1e-15)


# ---------------------------------------------------------------------- yaw steps


def _first_order(t, t_step, start_deg, step_deg, tau, offset_deg=0.0):
    """psi(t) = start + (step - offset)(1 - exp(-(t - t_step)/tau)) after t_step, in rad."""
    rise = np.where(t >= t_step, 1.0 - np.exp(-(t - t_step) / tau), 0.0)
    return np.radians(start_deg + (step_deg - offset_deg) * rise)


def test_first_order_step_settles_into_a_2_percent_band_at_tau_ln_50():
    tau = 0.1
    t = _time(3.0)
    yaw = _first_order(t, 1.0, 0.0, 90.0, tau)
    steps = metrics.yaw_step_responses(
        t, yaw, [(0.0, 0.0), (1.0, 90.0)], band_fraction=0.02, band_min_deg=0.0
    )
    assert len(steps) == 2
    step = steps[1]
    assert step.step_deg == 90.0 and step.band_deg == pytest.approx(1.8)
    # Monotonic response: enters the band once and stays, |e| = 90 exp(-t/tau) = 1.8 at tau ln 50.
    # Linear interpolation of an exponential over dt = 1 ms: time error <= dt^2/(8 tau) ~ 1.3e-6 s.
    assert step.rise_time_s == pytest.approx(tau * math.log(50.0), abs=5e-6)
    assert step.settling_time_s == pytest.approx(tau * math.log(50.0), abs=5e-6)
    assert step.overshoot_deg == 0.0
    # The hold before the step: the robot sat on its setpoint, zero step, in band from the start.
    assert steps[0].step_deg == 0.0 and steps[0].settling_time_s == 0.0
    assert math.isnan(steps[0].overshoot_deg)


def test_default_band_is_5_percent_or_2_deg_whichever_is_larger():
    tau = 0.05
    t = _time(2.0)
    big = metrics.yaw_step_responses(t, _first_order(t, 0.0, 0.0, 90.0, tau), [(0.0, 90.0)])[0]
    assert big.band_deg == pytest.approx(4.5)  # 5 % of 90 deg
    assert big.settling_time_s == pytest.approx(tau * math.log(20.0), abs=5e-6)
    small = metrics.yaw_step_responses(t, _first_order(t, 0.0, 0.0, 30.0, tau), [(0.0, 30.0)])[0]
    assert small.band_deg == 2.0  # 5 % of 30 deg = 1.5 < 2 deg
    assert small.settling_time_s == pytest.approx(tau * math.log(15.0), abs=5e-6)


def test_overshoot_rise_and_settling_differ_on_a_piecewise_linear_response():
    # 0 -> 100 deg linearly over 1 s, back to 90 deg over 1 s, then held: a 90 deg step that
    # overshoots by 10 deg. Band 4.5 deg: enters at 85.5 deg (t = 0.855 s), leaves at 94.5 deg,
    # re-enters at 94.5 deg on the way down (t = 1 + 5.5/10 = 1.55 s). Piecewise linear, so the
    # interpolated crossings are exact up to rounding.
    t = _time(4.0)
    yaw_deg = np.interp(t, [0.0, 1.0, 2.0, 4.0], [0.0, 100.0, 90.0, 90.0])
    step = metrics.yaw_step_responses(t, np.radians(yaw_deg), [(0.0, 90.0)])[0]
    assert step.step_deg == 90.0 and step.band_deg == 4.5
    assert step.rise_time_s == pytest.approx(0.855, abs=1e-9)
    assert step.settling_time_s == pytest.approx(1.55, abs=1e-9)
    assert step.overshoot_deg == pytest.approx(10.0, abs=1e-9)
    assert step.overshoot_percent == pytest.approx(100.0 / 9.0, abs=1e-8)
    assert step.max_abs_error_deg == pytest.approx(90.0, abs=1e-9)


def test_steady_state_error_is_the_mean_over_the_last_part_of_the_hold():
    # Settles 1 deg short of a 60 deg step, tau = 0.1 s, hold of 2 s: over the last 30 %
    # (t in [1.4, 2] s) |e| = 1 + 59 exp(-t/tau) <= 1 + 5e-5 deg.
    tau = 0.1
    t = _time(2.0)
    yaw = _first_order(t, 0.0, 0.0, 60.0, tau, offset_deg=1.0)
    step = metrics.yaw_step_responses(t[:-1], yaw[:-1], [(0.0, 60.0)])[0]
    assert step.steady_state_error_deg == pytest.approx(1.0, abs=1e-4)
    assert step.steady_state_max_error_deg == pytest.approx(1.0, abs=1e-4)
    # Over the whole hold the mean includes the transient: the sample mean of 59 exp(-t/tau)
    # over N + 1 samples is, by Euler-Maclaurin, (tau + dt/2 + dt^2/(12 tau)) / (T + dt) up to
    # O(dt^4) and exp(-T/tau) = 2e-9 terms.
    whole = metrics.yaw_step_responses(t, yaw, [(0.0, 60.0)], steady_fraction=1.0)[0]
    span = t[-1] - t[0]
    expected = 1.0 + 59.0 * (tau + DT / 2 + DT**2 / (12 * tau)) / (span + DT)
    assert whole.steady_state_error_deg == pytest.approx(expected, rel=1e-8)


def test_steps_across_plus_minus_180_use_the_wrapped_error():
    # Setpoint 170 -> -170 deg is a +20 deg step through 180; the recorded yaw wraps to
    # [-pi, pi). A 2 % band with no floor: settles at tau ln 50 as for any first-order step.
    tau = 0.08
    t = _time(3.0)
    yaw = np.radians(metrics.wrap_deg(np.degrees(_first_order(t, 1.0, 170.0, 20.0, tau))))
    assert yaw.min() < -3.0 and yaw.max() > 2.9  # the data do wrap
    steps = metrics.yaw_step_responses(
        t, yaw, [(0.0, 170.0), (1.0, -170.0)], band_fraction=0.02, band_min_deg=0.0
    )
    assert steps[1].step_deg == pytest.approx(20.0, abs=1e-12)
    assert steps[1].settling_time_s == pytest.approx(tau * math.log(50.0), abs=5e-6)
    assert steps[1].overshoot_deg == 0.0
    assert steps[1].max_abs_error_deg == pytest.approx(20.0, abs=1e-9)


def test_yaw_error_wraps_as_eq_49():
    assert metrics.yaw_error_deg(math.radians(179.0), math.radians(-179.0)) == pytest.approx(
        -2.0, abs=1e-12
    )
    assert metrics.yaw_error_deg(math.radians(-179.0), math.radians(179.0)) == pytest.approx(
        2.0, abs=1e-12
    )
    assert metrics.wrap_deg(180.0) == -180.0  # [-180, 180)
    np.testing.assert_allclose(metrics.wrap_deg([270.0, -190.0, 540.0]), [-90.0, 170.0, -180.0])


def test_setpoint_schedule_from_a_recorded_series():
    t = np.arange(0.0, 9.0, 0.001)
    ref = np.radians(np.select([t < 3.0, t < 6.0], [0.0, 90.0], 270.0))
    schedule = metrics.setpoint_schedule(t, np.radians(metrics.wrap_deg(np.degrees(ref))))
    assert [round(ts, 9) for ts, _ in schedule] == [0.0, 3.0, 6.0]
    np.testing.assert_allclose([y for _, y in schedule], [0.0, 90.0, -90.0], atol=1e-9)


def test_a_step_that_never_settles_reports_nan():
    t = _time(1.0)
    yaw = np.radians(10.0 * np.sin(2 * np.pi * 3.25 * t))  # +-10 deg, ends at +10 deg
    step = metrics.yaw_step_responses(t, yaw, [(0.0, 0.0)], band_min_deg=2.0)[0]
    assert step.rise_time_s == 0.0
    assert math.isnan(step.settling_time_s)


# ---------------------------------------------------------------------- offset, yaw, circle


def test_end_offset():
    x = np.array([0.01, 0.2, 0.05])
    y = np.array([-0.02, 0.3, 0.02])
    dx, dy, dist = metrics.end_offset(x, y)
    assert (dx, dy) == pytest.approx((0.04, 0.04), abs=1e-15)
    assert dist == pytest.approx(0.04 * math.sqrt(2.0), abs=1e-15)


def test_max_abs_yaw_counts_the_turn_past_180():
    yaw_deg = np.linspace(10.0, 10.0 + 200.0, 501)  # 200 deg of turn, wrapped on record
    yaw = np.radians(metrics.wrap_deg(yaw_deg))
    assert metrics.max_abs_yaw_deg(yaw) == pytest.approx(200.0, abs=1e-9)
    assert metrics.max_abs_yaw_deg(np.radians([5.0, -3.0, 2.0])) == pytest.approx(8.0)


def _circle_run(radius_m, rate_rad_s, duration_s, dt=DT):
    """A body on a circle of signed radius R (left of its heading) at yaw rate omega."""
    t = _time(duration_s, dt)
    psi = 0.3 + rate_rad_s * t
    centre = np.array([0.01, -0.02])
    # Centre at +R on the body's left: position = centre - R (-sin psi, cos psi).
    x = centre[0] + radius_m * np.sin(psi)
    y = centre[1] - radius_m * np.cos(psi)
    return t, x, y, np.radians(metrics.wrap_deg(np.degrees(psi))), centre


@pytest.mark.parametrize("radius_m, rate_rad_s", [(0.05, 0.4), (-0.03, -0.7)])
def test_circle_fit_and_turning_rate_recover_a_known_circle(radius_m, rate_rad_s):
    # Half a turn, no noise: the Kasa fit is exact up to rounding (1e-6 relative is generous).
    duration = math.pi / abs(rate_rad_s)
    t, x, y, yaw, centre = _circle_run(radius_m, rate_rad_s, duration)
    rate = metrics.turning_rate_rad_per_s(t, yaw)
    assert rate == pytest.approx(rate_rad_s, rel=1e-6)
    fit = metrics.fit_circle(x, y, yaw_rate_sign=rate)
    assert fit.radius_m == pytest.approx(radius_m, rel=1e-6)
    assert (fit.centre_x_m, fit.centre_y_m) == pytest.approx(tuple(centre), abs=1e-9)
    # Speed along the heading is R omega (both signs flip together), path length R omega T.
    assert metrics.forward_speed_m_per_s(t, x, y, yaw) == pytest.approx(
        radius_m * rate_rad_s, rel=1e-6
    )
    arc = abs(radius_m * rate_rad_s) * (t[-1] - t[0])
    assert metrics.path_length_m(t, x, y) == pytest.approx(arc, rel=1e-6)


@pytest.mark.parametrize("rate_deg_s, kick_deg", [(0.0, 0.5), (30.0, 0.5), (-200.0, 2.0)])
def test_stride_yaw_jitter_sees_kicks_not_the_sway_or_a_steady_turn(rate_deg_s, kick_deg):
    """A steady turn plus a within-cycle sway of 5 deg plus a heading that alternates by
    +-kick from cycle to cycle: the cycle means change by rate T +- 2 kick, so the jitter is
    2 kick (to 1/n^2 for n changes); without the kicks it is 0, however large the sway or the
    turn."""
    period, ts = 0.025, 0.001
    t = np.arange(0.0, 2.0 + ts / 2, ts)
    cycle = np.floor((t + 1e-9) / period)
    sway = 5.0 * np.sin(2 * np.pi * t / period)
    kicks = kick_deg * (-1.0) ** cycle
    yaw = np.radians(rate_deg_s * t + sway + kicks)
    assert metrics.stride_yaw_jitter_deg(t, yaw, period) == pytest.approx(2 * kick_deg, rel=1e-3)
    assert metrics.stride_yaw_jitter_deg(
        t, np.radians(rate_deg_s * t + sway), period
    ) == pytest.approx(0.0, abs=1e-9)
    assert math.isnan(metrics.stride_yaw_jitter_deg(t[:60], yaw[:60], period))  # < 3 cycles


def test_foot_paths_and_ranges_recover_the_commanded_trajectory_through_ik():
    """Actuator positions made by the leg's IK from the quintic trajectory (S = 2 mm): their
    forward kinematics gives the trajectory back, so leg 1's stroke is S + 2 S1 = 1.55 S and its
    lift h (up to the 1 ms sampling), and summarize's ratios to the commanded trajectory, sampled
    at the same times, are 1."""
    from pliobot_control.gait import Gait
    from pliobot_control.trajectory import foot_offset
    from pliobot_sim.model.kinematics import LegKinematics

    leg = LegKinematics.from_config()
    t = np.arange(0.0, 1.0 + 5e-4, 1e-3)
    phases = Gait("trot", 40.0).phases_array(t)  # (N, 4)
    dx, dy = foot_offset(phases, 2e-3, "quintic", 1e-3, 0.275)
    feet = np.stack([leg.neutral_foot_m[0] + dx, leg.neutral_foot_m[1] + dy], axis=-1)
    positions = leg.actuators_from_foot(feet[..., 0], feet[..., 1]).reshape(len(t), 8)
    recovered = metrics.foot_paths_leg_m(positions, leg)
    np.testing.assert_allclose(recovered, feet, rtol=0, atol=1e-15)
    stroke, lift = metrics.foot_ranges_m(t, recovered, 0.5)
    # 1 ms samples miss the extremes at T/8 and 3T/8 (3.125 ms into a 25 ms cycle) by ~6 um
    assert stroke == pytest.approx(1.55 * 2e-3, rel=3e-3) and lift == pytest.approx(1e-3, rel=1e-3)
    zeros = np.zeros_like(t)
    run = RunData(
        t_s=t,
        x_m=0.16 * t,
        y_m=zeros,
        z_m=zeros,
        yaw_rad=zeros,
        states_t_s=t,
        actuator_position_m=positions,
    )
    out = judge.summarize(
        run,
        _scenario(
            {"mode": "open_loop", "left_step_m": 2e-3, "right_step_m": 2e-3},
            {"gait": "trot", "trajectory": "quintic"},
        ),
    )
    assert out["foot_stroke_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert out["foot_lift_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert out["commanded_foot_stroke_mm"] == pytest.approx(3.1, rel=3e-3)


def test_support_fractions_count_the_feet_down_per_tick_after_the_transient():
    """A trot whose stance feet (phase >= 1/2, Gait) carry the weight stands on exactly two feet;
    on that schedule, blocks of ticks in the air, on one foot and on four (and air before the
    window, which must not count) give the shares that counting them gives."""
    from pliobot_control.gait import Gait

    t = np.arange(0.0, 1.0 + 5e-4, 1e-3)
    forces = np.where(Gait("trot", 40.0).phases_array(t) >= 0.5, 2.5e-3, 0.0)  # (N, 4)
    assert np.all((forces > 0).sum(axis=1) == 2)
    forces[0:100] = 0.0  # before t_start: not counted
    forces[300:380] = 0.0  # 80 ticks in the air
    for k in range(500, 540):  # 40 ticks on one foot
        forces[k, np.nonzero(forces[k])[0][0]] = 0.0
    forces[700:710] = 1.2e-3  # 10 ticks on all four
    window = np.count_nonzero(t >= 0.2)
    share = metrics.support_fractions(t, forces, t_start_s=0.2)
    np.testing.assert_allclose(
        share, np.array([80, 40, window - 130, 0, 10]) / window, rtol=0, atol=1e-15
    )
    zeros = np.zeros_like(t)
    run = RunData(
        t_s=t,
        x_m=0.16 * t,
        y_m=zeros,
        z_m=zeros,
        yaw_rad=zeros,
        contacts_t_s=t,
        foot_normal_force_n=forces,
        foot_height_m=zeros[:, None] + np.zeros(4),
    )
    out = judge.summarize(
        run,
        _scenario(
            {"mode": "open_loop", "left_step_m": 2e-3, "right_step_m": 2e-3},
            {"gait": "trot", "trajectory": "quintic"},
        ),
    )
    # summarize's transient is the first 10 % of the run: t >= 0.1 s, so 900 ticks
    assert out["support_airborne_fraction"] == pytest.approx(80 / 901, abs=1e-12)
    assert out["support_one_foot_fraction"] == pytest.approx(40 / 901, abs=1e-12)
    assert out["support_three_or_four_feet_fraction"] == pytest.approx(10 / 901, abs=1e-12)
    with pytest.raises(ValueError, match="foot_normal_force_n"):
        RunData(
            t_s=t,
            x_m=t,
            y_m=t,
            z_m=t,
            yaw_rad=t,
            contacts_t_s=t[:5],
            foot_normal_force_n=forces,
            foot_height_m=forces,
        )


@pytest.mark.parametrize(
    "shape, expected",
    [
        (lambda x: np.sin(2 * np.pi * x), 2.0),  # a sway: peak to peak 2 a
        (lambda x: np.abs(np.sin(2 * np.pi * x)), 1.0),  # a hop every half cycle: a
    ],
)
def test_cycle_height_range_is_the_bounce_per_gait_cycle(shape, expected):
    t = np.arange(0.0, 1.0 + 5e-4, 1e-3)
    a = 0.3e-3
    z = 0.01 + a * shape(40.0 * t)
    z[:100] += 5e-3  # a transient before t_start: ignored
    got = metrics.cycle_height_range_m(t, z, 1.0 / 40.0, t_start_s=0.1)
    # 25 samples a cycle catch the peaks to within 1 - cos(2 pi / 50) = 0.8 %
    assert got == pytest.approx(expected * a, rel=8e-3)
    assert math.isnan(metrics.cycle_height_range_m(t[:10], z[:10], 1.0 / 40.0))
    # a period shorter than a sample has no whole cycle (it divided by zero before)
    assert math.isnan(metrics.cycle_height_range_m(t, z, 1e-4))
    assert math.isnan(metrics.stride_yaw_jitter_deg(t, z, 1e-4))


def test_circle_fit_with_noise():
    # A full turn of R = 5 cm sampled 6284 times with 0.1 mm white noise on x and y: the
    # radius estimate's spread is about sigma / sqrt(N / 2) = 1.8e-6 m (3.6e-5 relative) and
    # the Kasa bias sigma^2 / R = 2e-7 m; 1e-3 relative is over 20 spreads.
    t, x, y, yaw, _ = _circle_run(0.05, 1.0, 2.0 * math.pi)
    rng = np.random.default_rng(7)
    fit = metrics.fit_circle(x + rng.normal(0, 1e-4, x.shape), y + rng.normal(0, 1e-4, y.shape))
    assert fit.radius_m == pytest.approx(0.05, rel=1e-3)
    assert fit.rms_residual_m == pytest.approx(1e-4, rel=0.1)  # the noise, seen radially


def test_path_length_resampled_per_stride_ignores_sway():
    # Straight at 1 cm/s with a 40 Hz sway of 0.5 mm: raw length counts the sway, the path
    # resampled once per period (sway back to zero at each sample) does not.
    t = _time(2.0)
    x = 0.01 * t
    y = 5e-4 * np.sin(2 * np.pi * 40.0 * t)
    assert metrics.path_length_m(t, x, y) > 0.05
    assert metrics.path_length_m(t, x, y, sample_interval_s=1 / 40.0) == pytest.approx(
        0.02, abs=1e-9
    )


# ---------------------------------------------------------------------- path following

SQUARE = [(0.0, 0.0), (0.1, 0.0), (0.1, 0.1), (0.0, 0.1)]


def _perimeter(points, n_per_side):
    points = np.vstack([points, points[:1]])
    out = [np.linspace(a, b, n_per_side, endpoint=False) for a, b in zip(points[:-1], points[1:])]
    return np.vstack(out + [points[-1:]])


def test_cross_track_error_of_a_square_offset_inward():
    # The concentric square of side 10 - 2 d cm: every point is d from the nearest side.
    d = 0.004
    inner = np.array(SQUARE) * (0.1 - 2 * d) / 0.1 + d
    p = _perimeter(inner, 250)
    ct_max, ct_rms = path_metrics.cross_track_error(p[:, 0], p[:, 1], SQUARE, closed=True)
    assert ct_max == pytest.approx(d, abs=1e-15)
    assert ct_rms == pytest.approx(d, abs=1e-15)


def test_cross_track_closed_adds_the_closing_side_and_handles_degenerate_paths():
    # (5 mm, 50 mm) is 50 mm from the open polyline (sides y = 0 and y = 0.1 are nearest)
    # and 5 mm from the closing side x = 0.
    d_open = path_metrics.cross_track_distance_m([0.005], [0.05], SQUARE, closed=False)[0]
    d_closed = path_metrics.cross_track_distance_m([0.005], [0.05], SQUARE, closed=True)[0]
    assert d_open == pytest.approx(0.05, abs=1e-15)
    assert d_closed == pytest.approx(0.005, abs=1e-15)
    # Past the end of an open polyline: the distance to its end point.
    d_past = path_metrics.cross_track_distance_m([0.13], [0.14], SQUARE[:3])[0]
    assert d_past == pytest.approx(0.05, abs=1e-15)
    d_single = path_metrics.cross_track_distance_m([0.03], [0.04], [(0.0, 0.0)])[0]
    assert d_single == pytest.approx(0.05, abs=1e-15)
    d_repeated = path_metrics.cross_track_distance_m([0.03], [0.04], [(0.0, 0.0), (0.0, 0.0)])[0]
    assert d_repeated == pytest.approx(0.05, abs=1e-15)
    with pytest.raises(ValueError):
        path_metrics.cross_track_distance_m([0.0], [0.0], [])
    with pytest.raises(ValueError):
        path_metrics.cross_track_distance_m([0.0], [0.0], [(0.0, math.nan)])


def test_final_error_and_time_to_complete_on_a_square_lap():
    # 1 cm/s round the 10 cm square from (0, 0): back at the start at 40 s. With a 1 mm
    # tolerance the first sample within it after the three corners is at 39.9 s (one sample,
    # 1 ms, of slack for the sampling).
    t = _time(40.0)
    s = 0.01 * t
    p = np.interp(s, [0, 0.1, 0.2, 0.3, 0.4], [0, 0.1, 0.1, 0, 0])
    q = np.interp(s, [0, 0.1, 0.2, 0.3, 0.4], [0, 0, 0.1, 0.1, 0])
    p[-1], q[-1] = 0.0, 0.0
    x, y = p + 0.0, q + 0.002  # end 2 mm beside the start
    assert path_metrics.final_position_error_m(x, y, SQUARE, closed=True) == pytest.approx(0.002)
    done = path_metrics.time_to_complete_s(t, p, q, SQUARE, tolerance_m=0.001, closed=True)
    assert done == pytest.approx(39.9, abs=1.001e-3)
    # Stop short of the third corner: never complete.
    mask = t < 25.0
    assert math.isnan(
        path_metrics.time_to_complete_s(t[mask], p[mask], q[mask], SQUARE, 0.001, closed=True)
    )


# ---------------------------------------------------------------------- summary (judge)


def test_track_and_wheelbase_follow_the_body_and_the_scenario_overrides():
    from pliobot_control.scenario import track_and_wheelbase_m
    from pliobot_msgs_py.params import config_files, load_params

    body = load_params(config_files("body"))
    track, wheelbase = track_and_wheelbase_m()
    assert track == pytest.approx(2.0 * body["body.leg_mount_y_m"])
    assert wheelbase == pytest.approx(
        body["body.leg_mount_front_x_m"] - body["body.leg_mount_rear_x_m"]
    )
    assert track_and_wheelbase_m(
        {"body.leg_mount_y_m": 0.01, "body.leg_mount_rear_x_m": 0.0}
    ) == pytest.approx((0.02, body["body.leg_mount_front_x_m"]))


def _scenario(mission, controller=None, duration_s=5.0):
    return scenario_from_dict(
        {
            "duration_s": duration_s,
            "mission": mission,
            "controller": controller or {"frequency_hz": 40.0},
        }
    )


def test_summarize_open_loop_turn_against_eqs_39_to_42():
    # A synthetic run that turns exactly as Eqs. 39-42 predict: every ratio is 1.
    from pliobot_control.scenario import track_and_wheelbase_m

    s_l, s_r, period = 0.0002, 0.002, 1.0 / 40.0
    track, wheelbase = track_and_wheelbase_m()
    omega = turning.yaw_rate_rad_per_s(s_l, s_r, period, track)
    radius = turning.turning_radius_m(s_l, s_r, track)
    t, x, y, yaw, _ = _circle_run(radius, omega, 5.0)
    run = RunData(t_s=t, x_m=x, y_m=y, z_m=np.zeros_like(t), yaw_rad=yaw)
    out = judge.summarize(
        run, _scenario({"mode": "open_loop", "left_step_m": s_l, "right_step_m": s_r})
    )
    json.dumps(out, allow_nan=False)
    assert out["turning_rate_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert out["turning_radius_ratio"] == pytest.approx(1.0, rel=1e-6)
    # Turning at Eq. 39's rate is 1 / eta of the sliding diagonal's.
    assert out["skid_turning_rate_ratio"] == pytest.approx(
        1.0 / turning.skid_efficiency(track, wheelbase), rel=1e-6
    )
    # Speed from 1 ms chords of a turn at omega = 10.3 rad/s: each chord is short of its arc by
    # (omega dt)^2 / 24 = 4.4e-6 relative.
    assert out["speed_ratio"] == pytest.approx(1.0, rel=1e-5)
    assert out["slip_ratio"] == pytest.approx(0.0, abs=1e-5)
    assert out["predicted_turning_radius_cm"] == pytest.approx(radius * 100.0)
    assert out["max_abs_yaw_deg"] == pytest.approx(math.degrees(omega * 5.0), rel=1e-9)
    assert "max_lateral_deviation_cm" not in out  # unequal steps: no straight line commanded


def test_summarize_yaw_schedule_uses_recorded_setpoints_and_reports_units():
    tau = 0.05
    t = _time(6.0)
    yaw = _first_order(t, 0.0, 0.0, 0.0, tau) + _first_order(t, 3.0, 0.0, 90.0, tau)
    ref = np.radians(np.where(t < 3.0, 0.0, 90.0))
    v = 2 * 0.001 * 40.0  # 2 S0 / T
    x = v * t
    y = 0.003 * np.sin(np.pi * t / 6.0)  # 3 mm left at most
    run = RunData(
        t_s=t, x_m=x, y_m=y, z_m=np.zeros_like(t), yaw_rad=yaw, setpoint_t_s=t, yaw_setpoint_rad=ref
    )
    out = judge.summarize(
        run,
        _scenario(
            {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [3.0, 90.0]]},
            {"frequency_hz": 40.0, "base_step_m": 0.001},
            6.0,
        ),
    )
    json.dumps(out, allow_nan=False)
    assert out["yaw_step_count"] == 1.0
    assert out["step1_settling_time_s"] == pytest.approx(tau * math.log(20.0), abs=5e-6)
    assert out["max_rise_time_s"] == pytest.approx(tau * math.log(20.0), abs=5e-6)
    assert out["max_steady_state_error_deg"] == pytest.approx(0.0, abs=1e-6)
    assert out["max_overshoot_deg"] == 0.0 and out["unsettled_step_count"] == 0.0
    assert out["end_offset_x_cm"] == pytest.approx(v * 6.0 * 100.0, rel=1e-12)
    assert "max_lateral_deviation_cm" not in out  # two headings: no single line


def test_summarize_straight_and_path_modes():
    t = _time(4.0)
    x = 0.08 * t  # 2 S0 / T at S0 = 1 mm, 40 Hz
    y = 0.003 * np.sin(np.pi * t / 4.0)  # 3 mm left at t = 2 s
    run = RunData(t_s=t, x_m=x, y_m=y, z_m=np.zeros_like(t), yaw_rad=np.zeros_like(t))
    straight = judge.summarize(run, _scenario({"mode": "yaw_schedule"}, None, 4.0))
    json.dumps(straight, allow_nan=False)
    assert straight["max_lateral_deviation_cm"] == pytest.approx(0.3, abs=1e-9)
    assert straight["max_left_deviation_cm"] == pytest.approx(0.3, abs=1e-9)
    assert straight["max_right_deviation_cm"] == 0.0
    assert straight["speed_ratio"] == pytest.approx(1.0, rel=1e-9)
    assert straight["step0_steady_state_error_deg"] == 0.0
    followed = judge.summarize(
        run,
        _scenario(
            {
                "mode": "path",
                "waypoints_m": [[0.0, 0.0], [0.32, 0.0]],
                "arrival_tolerance_m": 0.001,
            },
            None,
            4.0,
        ),
    )
    json.dumps(followed, allow_nan=False)
    assert followed["cross_track_error_max_cm"] == pytest.approx(0.3, abs=1e-9)
    assert followed["final_position_error_cm"] == pytest.approx(0.0, abs=1e-9)
    # No intermediate waypoint: the first sample within 1 mm of the end (found by brute force).
    first = t[np.flatnonzero(np.hypot(0.32 - x, y) <= 0.001)[0]]
    assert followed["time_to_complete_s"] == pytest.approx(first, abs=1e-12)
    assert 3.98 < first < 4.0


def test_summarize_yaw_rate_circle():
    # The paper's circle: psi_ref ramps at 20 deg/s; a body that tracks it exactly at
    # 2 S0 / T = 8 cm/s runs on R = v / omega = 22.9 cm; ratios 1, tracking error 0.
    omega = math.radians(20.0)
    v = 2 * 0.001 * 40.0
    t, x, y, yaw, _ = _circle_run(v / omega, omega, 18.0)
    run = RunData(
        t_s=t, x_m=x, y_m=y, z_m=np.zeros_like(t), yaw_rad=yaw, setpoint_t_s=t, yaw_setpoint_rad=yaw
    )
    out = judge.summarize(run, _scenario({"mode": "yaw_rate", "yaw_rate_deg_s": 20.0}, None, 18.0))
    json.dumps(out, allow_nan=False)
    assert out["predicted_turning_radius_cm"] == pytest.approx(100 * v / omega, rel=1e-12)
    assert out["turning_rate_ratio"] == pytest.approx(1.0, rel=1e-9)
    assert out["turning_radius_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert out["speed_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert out["max_yaw_tracking_error_deg"] == pytest.approx(0.0, abs=1e-9)


def test_summarize_open_loop_straight_and_in_place_give_none_for_undefined_ratios():
    t = _time(2.0)
    zeros = np.zeros_like(t)
    walk = RunData(t_s=t, x_m=0.16 * t, y_m=-0.001 * t, z_m=zeros, yaw_rad=zeros)
    out = judge.summarize(
        walk,
        _scenario({"mode": "open_loop", "left_step_m": 0.002, "right_step_m": 0.002}, None, 2.0),
    )
    json.dumps(out, allow_nan=False)
    assert out["max_lateral_deviation_cm"] == pytest.approx(0.2, abs=1e-12)
    assert out["signed_lateral_deviation_at_max_cm"] == pytest.approx(-0.2, abs=1e-12)
    assert out["predicted_turning_radius_cm"] is None  # Eq. 42: infinite for Sl = Sr
    assert out["turning_radius_ratio"] is None
    assert out["turning_rate_ratio"] is None  # Eq. 39: zero rate predicted
    spin = RunData(
        t_s=t, x_m=zeros, y_m=zeros, z_m=zeros, yaw_rad=np.radians(metrics.wrap_deg(-300.0 * t))
    )
    out = judge.summarize(
        spin,
        _scenario({"mode": "open_loop", "left_step_m": 0.002, "right_step_m": -0.002}, None, 2.0),
    )
    json.dumps(out, allow_nan=False)
    assert out["predicted_turning_radius_cm"] == 0.0  # Eq. 42: in place
    assert out["turning_radius_ratio"] is None and out["speed_ratio"] is None
    assert out["turning_rate_deg_per_s"] == pytest.approx(-300.0, rel=1e-9)
    assert out["max_abs_yaw_deg"] == pytest.approx(600.0, rel=1e-9)
    assert out["end_offset_cm"] == 0.0


def test_tilt_from_quaternion_and_tip_over_time():
    import math as _m

    from pliobot_control.lab.judge import summarize
    from pliobot_control.lab.metrics import tilt_rad

    # Rotations about x by a, about y by b: tilt is the rotation angle; a yaw alone tilts nothing.
    for angle in (0.0, 0.3, 1.2, _m.pi - 1e-6):
        s, c = _m.sin(angle / 2), _m.cos(angle / 2)
        assert abs(tilt_rad(s, 0.0, 0.0, c) - angle) < 1e-6
        assert abs(tilt_rad(0.0, s, 0.0, c) - angle) < 1e-6
        assert abs(tilt_rad(0.0, 0.0, s, c)) < 1e-12
    t = np.linspace(0.0, 2.0, 2001)
    tilt = np.where(t < 1.5, 0.01, np.radians(170.0))
    run = RunData(t_s=t, x_m=0.1 * t, y_m=0 * t, z_m=0 * t + 0.01, yaw_rad=0 * t, tilt_rad=tilt)
    summary = summarize(run, "straight")
    assert summary["tipped_over_at_s"] == pytest.approx(1.5, abs=1e-3)
    assert summary["max_tilt_deg"] == pytest.approx(170.0)
    upright = RunData(t_s=t, x_m=0.1 * t, y_m=0 * t, z_m=0 * t, yaw_rad=0 * t)
    assert summarize(upright, "straight")["tipped_over_at_s"] is None


def test_swing_clearance_against_hand_made_swings():
    """Two feet, 1 kHz: foot 0 swings in [0.1, 0.2) and [0.3, 0.4) s with sole heights half-sine
    bumps of 0.6 and 0.9 mm and drags (touches) in its first 10 samples of each; foot 1 swings
    once, [0.15, 0.25) s, 0.3 mm high, never touching. Swings cut by the window's ends and
    those that start before t_start_s do not count."""
    from pliobot_control.lab.gait_metrics import swing_clearance

    t = np.arange(0.0, 0.5, 1e-3)
    height = np.zeros((len(t), 2))
    force = np.full((len(t), 2), 2e-3)
    swing = np.zeros((len(t), 2), dtype=bool)
    for foot, start, peak in ((0, 100, 0.6e-3), (0, 300, 0.9e-3), (1, 150, 0.3e-3)):
        k = np.arange(100)
        height[start : start + 100, foot] = peak * np.sin(np.pi * (k + 0.5) / 100)
        swing[start : start + 100, foot] = True
        force[start : start + 100, foot] = 0.0
        if foot == 0:
            force[start : start + 10, foot] = 1e-3
    swing[:20, 1] = True  # a swing cut by the start: not whole
    c = swing_clearance(t, height, force, swing)
    assert c.swings == 3
    assert c.median_peak_m == pytest.approx(0.6e-3 * np.sin(np.pi * 50.5 / 100), rel=1e-12)
    assert c.lowest_peak_m == pytest.approx(0.3e-3 * np.sin(np.pi * 50.5 / 100), rel=1e-12)
    assert c.drag_share == pytest.approx(20 / 300)
    late = swing_clearance(t, height, force, swing, t_start_s=0.12)
    assert late.swings == 2 and late.drag_share == pytest.approx(10 / 200)
    none = swing_clearance(t, height, force, np.zeros_like(swing))
    assert none.swings == 0 and math.isnan(none.median_peak_m)


def test_actuator_travel_of_sines_is_four_amplitudes_a_cycle():
    from pliobot_control.lab.gait_metrics import actuator_travel_m_per_s

    f, a = 40.0, 5e-6
    t = np.arange(0.0, 1.0 + 1e-9, 1e-4)
    p = a * np.sin(2 * np.pi * f * t)[:, None] * np.ones(8)
    assert actuator_travel_m_per_s(t, p) == pytest.approx(
        8 * 4 * a * f, rel=2e-4
    )  # peaks between samples
    assert actuator_travel_m_per_s(t, p, t_start_s=0.5) == pytest.approx(
        8 * 4 * a * f, rel=2e-4
    )  # peaks between samples
    assert math.isnan(actuator_travel_m_per_s(t[:1], p[:1]))
