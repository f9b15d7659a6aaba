"""Differential-stride turning (Eqs. 37-43) and Table 2 against closed forms."""

import math

import numpy as np
import pytest

from pliobot_sim.model import turning
from pliobot_sim.model.turning import Turn

L, T = 8e-3, 1.0 / 40.0  # track width and gait period used only as test numbers


def test_velocities_and_yaw_rate():
    assert turning.side_velocity_m_per_s(1e-3, T) == pytest.approx(0.08)
    assert turning.yaw_rate_rad_per_s(1e-3, 2e-3, T, L) == pytest.approx((0.16 - 0.08) / L)
    assert turning.body_speed_m_per_s(1e-3, 2e-3, T) == pytest.approx(0.12)
    # a stance of 0.7 T (swing_fraction 0.3, beyond the paper) pushes S back in 0.7 T
    assert turning.side_velocity_m_per_s(1e-3, T, 0.7) == pytest.approx(1e-3 / (0.7 * T))
    assert turning.yaw_rate_rad_per_s(1e-3, 2e-3, T, L, 0.7) == pytest.approx(1e-3 / (0.7 * T) / L)
    assert turning.body_speed_m_per_s(1e-3, 2e-3, T, 0.7) == pytest.approx(1.5e-3 / (0.7 * T))


@pytest.mark.parametrize(
    "s_l, s_r", [(1e-3, 2e-3), (2e-3, 1e-3), (-1e-3, 1.5e-3), (0.5e-3, -2e-3), (0.0, 1e-3)]
)
def test_radius_is_speed_over_yaw_rate_and_matches_ratio_form(s_l, s_r):
    radius = turning.turning_radius_m(s_l, s_r, L)
    assert radius == pytest.approx(
        turning.body_speed_m_per_s(s_l, s_r, T) / turning.yaw_rate_rad_per_s(s_l, s_r, T, L),
        rel=1e-12,
    )  # Eq. 41
    assert radius == pytest.approx(L / 2 * (s_r + s_l) / (s_r - s_l), rel=1e-15)
    ratio = turning.step_ratio(s_l, s_r)
    assert turning.turning_radius_from_ratio_m(ratio, L) == pytest.approx(radius, rel=1e-12)


@pytest.mark.parametrize(
    "s_l, s_r, kind, radius_sign, omega_sign",
    [
        (1e-3, 2e-3, Turn.LEFT, 1, 1),  # Sr > Sl: kS > 1, R > 0, counter-clockwise
        (2e-3, 1e-3, Turn.RIGHT, -1, -1),  # Sr < Sl: kS < 1, R < 0, clockwise
        (-1.5e-3, 1.5e-3, Turn.IN_PLACE, 0, 1),  # Sr = -Sl: kS = -1, R = 0
        (1.5e-3, -1.5e-3, Turn.IN_PLACE, 0, -1),
        (1.5e-3, 1.5e-3, Turn.STRAIGHT, None, 0),  # Sr = Sl: kS = 1, R = inf
    ],
)
def test_table_2(s_l, s_r, kind, radius_sign, omega_sign):
    assert turning.classify_turn(s_l, s_r) is kind
    radius = turning.turning_radius_m(s_l, s_r, L)
    omega = turning.yaw_rate_rad_per_s(s_l, s_r, T, L)
    assert math.copysign(1, omega) * (omega != 0) == omega_sign
    if radius_sign is None:
        assert radius == math.inf and turning.step_ratio(s_l, s_r) == 1.0
    elif radius_sign == 0:
        assert radius == 0.0 and turning.step_ratio(s_l, s_r) == -1.0
    else:
        assert math.copysign(1, radius) == radius_sign
        ratio = turning.step_ratio(s_l, s_r)
        assert (ratio > 1) if radius_sign > 0 else (ratio < 1)


def test_straight_radius_sign_and_limits():
    assert turning.turning_radius_m(-1e-3, -1e-3, L) == -math.inf  # straight backwards
    assert turning.turning_radius_m(0.0, 0.0, L) == math.inf
    assert turning.turning_radius_from_ratio_m(1.0, L) == math.inf
    assert turning.turning_radius_from_ratio_m(math.inf, L) == L / 2  # one side standing
    assert turning.turning_radius_m(0.0, 1e-3, L) == L / 2
    assert turning.classify_turn(1e-3, 1e-3 + 1e-12, tolerance_m=1e-9) is Turn.STRAIGHT
    assert turning.classify_turn(0.0, 0.0) is Turn.STRAIGHT  # Table 2: in place needs dS != 0


@pytest.mark.parametrize(
    "call, argument",
    [
        (lambda: turning.turning_radius_m(float("nan"), 1e-3, L), "left_step_m"),
        (lambda: turning.turning_radius_m(1e-3, 1e-3, -L), "track_width_m"),
        (lambda: turning.side_velocity_m_per_s(1e-3, 0.0), "period_s"),
        (lambda: turning.side_velocity_m_per_s(1e-3, T, 0.0), "stance_fraction"),
        (lambda: turning.body_speed_m_per_s(1e-3, 1e-3, T, 1.5), "stance_fraction"),
        (lambda: turning.turning_radius_from_ratio_m(float("nan"), L), "k_s"),
        (lambda: turning.classify_turn(1e-3, math.inf), "right_step_m"),
        (lambda: turning.classify_turn(1e-3, 0.0, tolerance_m=-1.0), "tolerance_m"),
    ],
)
def test_bad_inputs_name_the_argument(call, argument):
    with pytest.raises(ValueError, match=argument):
        call()


def test_skid_efficiency_closed_form():
    assert turning.skid_efficiency(L, 0.0) == 1.0  # no wheelbase: Eq. 39
    assert turning.skid_efficiency(L, L) == pytest.approx(0.5)
    assert turning.skid_efficiency(14e-3, 16e-3) == pytest.approx(196 / 452)  # our robot: 0.434
    assert turning.skid_yaw_rate_rad_per_s(0.2e-3, 2e-3, T, L, L) == pytest.approx(
        0.5 * turning.yaw_rate_rad_per_s(0.2e-3, 2e-3, T, L)
    )
    with pytest.raises(ValueError, match="wheelbase_m"):
        turning.skid_efficiency(L, -1e-3)


def sliding_pair_yaw_rate(feet_m, foot_speeds_m_per_s, eps_m_per_s):
    """Independent of the closed form: a massless body on two feet at `feet_m` (body frame,
    x forward, y left) that move backwards relative to the body at `foot_speeds` and slide on
    the ground under friction -mu N s / sqrt(|s|^2 + eps^2) (Coulomb, regularised), equal loads.
    Solves net force = 0 and net yaw moment = 0 for the body's twist (vx, vy, omega) by damped
    Newton with a central-difference Jacobian; returns (omega, max residual)."""
    feet = np.asarray(feet_m, dtype=float)
    speeds = np.asarray(foot_speeds_m_per_s, dtype=float)

    def residual(z):
        vx, vy, omega = z
        slip = np.stack([vx - omega * feet[:, 1] - speeds, vy + omega * feet[:, 0]], axis=1)
        force = -slip / np.sqrt((slip * slip).sum(axis=1) + eps_m_per_s**2)[:, None]
        moment = feet[:, 0] * force[:, 1] - feet[:, 1] * force[:, 0]
        return np.array([force[:, 0].sum(), force[:, 1].sum(), moment.sum()])

    z = np.array([speeds.mean(), 0.0, 0.0])
    for _ in range(100):
        r = residual(z)
        if np.abs(r).max() < 1e-13:
            break
        jac = np.empty((3, 3))
        for j in range(3):
            dz = np.zeros(3)
            dz[j] = 1e-9
            jac[:, j] = (residual(z + dz) - residual(z - dz)) / 2e-9
        step, scale = np.linalg.lstsq(jac, -r, rcond=None)[0], 1.0
        while np.abs(residual(z + scale * step)).sum() > np.abs(r).sum() and scale > 1e-6:
            scale /= 2
        z = z + scale * step
    return z[2], np.abs(residual(z)).max()


@pytest.mark.parametrize("seed", range(6))
def test_skid_efficiency_matches_a_sliding_pair_solved_numerically(seed):
    """Either diagonal pair, anywhere on the body (offset from the centre), any wheelbase and
    track, any two stride speeds: the numerically balanced sliding pair turns at the closed
    form's rate. A same-side pair (pace) does not turn. The balanced slips come out equal and
    opposite, so the regularisation (eps 1 and 10 mm/s against strides of up to 160 mm/s) does
    not move the answer; below ~0.1 mm/s this Newton iteration stops converging."""
    rng = np.random.default_rng(seed)
    track, wheelbase = rng.uniform(5e-3, 30e-3, size=2)
    offset = rng.uniform(-5e-3, 5e-3, size=2)
    v_right, v_left = rng.uniform(-0.16, 0.16, size=2)
    front_right, rear_left = (
        np.array([wheelbase / 2, -track / 2]),
        np.array([-wheelbase / 2, track / 2]),
    )
    front_left, rear_right = (
        np.array([wheelbase / 2, track / 2]),
        np.array([-wheelbase / 2, -track / 2]),
    )
    eq39 = (v_right - v_left) / track
    expected = eq39 * turning.skid_efficiency(track, wheelbase)
    for feet, speeds in (
        ((front_right, rear_left), (v_right, v_left)),
        ((front_left, rear_right), (v_left, v_right)),
    ):
        for eps in (1e-3, 1e-2):
            omega, res = sliding_pair_yaw_rate(np.array(feet) + offset, speeds, eps)
            assert res < 1e-10
            assert omega == pytest.approx(expected, rel=1e-6, abs=1e-9)
    omega, res = sliding_pair_yaw_rate(
        np.array((front_right, rear_right)) + offset, (v_right, v_right * 0.5), 1e-3
    )
    assert res < 1e-10 and omega == pytest.approx(0.0, abs=1e-9)
    # all four feet sliding with equal loads (a gait's double support): each diagonal pair is
    # balanced by the same twist, so the four together turn at the same rate
    omega, res = sliding_pair_yaw_rate(
        np.array((front_right, rear_right, front_left, rear_left)) + offset,
        (v_right, v_right, v_left, v_left),
        1e-3,
    )
    assert res < 1e-10 and omega == pytest.approx(expected, rel=1e-6, abs=1e-9)
