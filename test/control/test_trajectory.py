"""Foot trajectories against their closed forms (Eqs. 44-46, docs/design.md 5.5) and the oracles.

The compiled shape (trajectory.unit_shape) behind every entry point is compared with the
plain-Python shape of test/control/reference_controller.py to the last bit, and with the numpy
form of test/control/reference_trajectory.py, derivatives included, to rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reference_trajectory
from reference_controller import ReferenceController

from pliobot_control.controller import ControllerConfig, PlantLimits
from pliobot_control.trajectory import (
    KINDS,
    UnitTrajectory,
    foot_acceleration,
    foot_offset,
    foot_offset_derivative,
    foot_velocity,
    swing_instants,
)
from pliobot_sim.model.kinematics import LegKinematics

plant = PlantLimits.from_config
"""The plant of config/timing.yaml and config/piezo.yaml, read when called."""

S = 2e-3  # paper step, m
H_LIFT = 1e-3  # paper lift, m
T = 1.0 / 40.0  # paper gait period at 40 Hz, s
R = 0.275  # S1 / S = 0.55 mm / 2 mm

JOINS = {
    "quintic": {"x": [0.125, 0.375, 0.5, 1.0], "y": [0.25, 0.5, 1.0]},
    "cycloid": {"x": [0.5, 1.0], "y": [0.25, 0.5, 1.0]},
}
EPS = 1e-9  # phase distance either side of a join
SIGMA = 0.3  # a swing fraction tf / T other than the paper's 1/2


def _sides(kind, join, order):
    """Values just left and right of a join (phase 1.0 is the wrap to phase 0 of the next cycle)."""
    left = foot_offset_derivative(join - EPS, S, order, T, kind, H_LIFT, R)
    right = foot_offset_derivative((join + EPS) % 1.0, S, order, T, kind, H_LIFT, R)
    return np.array(left, float), np.array(right, float)


def _scale(kind, order):
    """Largest |value| of the derivative over a dense grid, per axis (2,)."""
    p = np.linspace(0.0, 1.0, 20001, endpoint=False)
    dx, dy = foot_offset_derivative(p, S, order, T, kind, H_LIFT, R)
    return np.array([np.abs(dx).max(), np.abs(dy).max()])


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("order", [0, 1, 2])
def test_continuity_at_every_join(kind, order):
    # Both blends have zero first and second derivatives at s = 0 and s = 1 (q' = 30 s^2 (1-s)^2,
    # q'' = 60 s (1-s)(1-2s); c' = 1 - cos 2 pi s, c'' = 2 pi sin 2 pi s), so position, velocity and
    # acceleration are continuous at every join for the quintic (the requirement) and, as it
    # happens, for the cycloid too. Across 2*EPS in phase a continuous quantity moves by at most
    # (next derivative) * 2 EPS T; 1e-6 of the quantity's own range bounds that with margin
    # (third derivative of q is at most 60, divided by the narrowest piece width 1/8 cubed).
    tol = 1e-6 * _scale(kind, order) + 1e-15
    for axis, name in enumerate("xy"):
        for join in JOINS[kind][name]:
            left, right = _sides(kind, join, order)
            assert abs(left[axis] - right[axis]) <= tol[axis], (kind, order, name, join)


@pytest.mark.parametrize("kind", KINDS)
def test_derivatives_match_finite_differences(kind):
    # Central differences with step dt have error ~ dt^2/6 * x''' ; at dt = 1e-7 s that is far
    # below 1e-5 of the derivative's range. Points avoid the joins (third derivative jumps there).
    p = np.array([0.06, 0.2, 0.31, 0.44, 0.62, 0.9])
    dt = 1e-7
    for order in (1, 2):
        lo = np.array(foot_offset_derivative(p - dt / T, S, order - 1, T, kind, H_LIFT, R))
        hi = np.array(foot_offset_derivative(p + dt / T, S, order - 1, T, kind, H_LIFT, R))
        exact = np.array(foot_offset_derivative(p, S, order, T, kind, H_LIFT, R))
        assert np.allclose(
            (hi - lo) / (2 * dt), exact, rtol=0, atol=1e-5 * _scale(kind, order).max()
        )
    assert np.allclose(foot_velocity(p, S, T, kind), foot_offset_derivative(p, S, 1, T, kind))
    assert np.allclose(foot_acceleration(p, S, T, kind), foot_offset_derivative(p, S, 2, T, kind))


def test_quintic_end_points_match_paper():
    # Paper frame x_paper: 0 at t = 0, -S1 at t1, S + S1 at t2, S at tf; centred dx = x_paper - S/2.
    s1 = R * S
    dx, dy = foot_offset(np.array([0.0, 0.125, 0.375, 0.5, 0.25]), S)
    assert np.allclose(dx[:4], [-S / 2, -s1 - S / 2, S + s1 - S / 2, S / 2], atol=1e-15)
    assert dy[4] == pytest.approx(H_LIFT, abs=1e-15)  # peak at tw = T/4
    assert dy[0] == dy[3] == 0.0


@pytest.mark.parametrize("kind,reach", [("quintic", R * S), ("cycloid", 0.0)])
def test_amplitude_and_lift(kind, reach):
    # x spans S plus the retraction S1 = 0.275 S beyond each end (quintic) or exactly S (cycloid);
    # the dense grid contains t1, t2 and tw exactly (multiples of 1/8), so the extrema are hit.
    p = np.arange(8000) / 8000.0
    dx, dy = foot_offset(p, S, kind=kind)
    assert dx.max() == pytest.approx(S / 2 + reach, abs=1e-15)
    assert dx.min() == pytest.approx(-S / 2 - reach, abs=1e-15)
    assert dy.max() == pytest.approx(H_LIFT, abs=1e-15)
    assert dy.min() == 0.0  # never below the ground line H
    assert p[np.argmax(dy)] == 0.25


@pytest.mark.parametrize("kind,peak", [("quintic", 1.875), ("cycloid", 2.0)])
def test_stance_on_ground_moving_backwards(kind, peak):
    # Stance [tf, T): dy = 0 exactly, dx from +S/2 to -S/2 monotonically, mean speed 2S/T
    # (Eq. 37's v = 2S/T: the body advances S while the foot pushes back S in T/2). Peak speed
    # q'(1/2) = 1.875 (quintic) or c'(1/2) = 2 (cycloid) times the mean.
    p = np.linspace(0.5, 1.0, 5001)[:-1]
    dx, dy = foot_offset(p, S, kind=kind)
    vx, vy = foot_velocity(p, S, T, kind=kind)
    assert np.all(dy == 0.0) and np.all(vy == 0.0)
    assert dx[0] == pytest.approx(S / 2, abs=1e-15)
    assert foot_offset(1.0 - 1e-12, S, kind=kind)[0] == pytest.approx(-S / 2, abs=1e-14)
    assert np.all(np.diff(dx) <= 0.0) and np.all(vx <= 0.0)
    mean = 2.0 * S / T  # 0.16 m/s at 2 mm, 40 Hz
    assert np.trapezoid(vx, p * T) / (T / 2) == pytest.approx(-mean, rel=1e-6)
    assert vx.min() == pytest.approx(-peak * mean, rel=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_negative_step_is_mirrored_and_linear(kind):
    p = np.linspace(0.0, 1.0, 257)
    dx, dy = foot_offset(p, S, kind=kind)
    mx, my = foot_offset(p, -S, kind=kind)
    hx, _ = foot_offset(p, 0.5 * S, kind=kind)
    assert np.array_equal(mx, -dx) and np.array_equal(my, dy)
    assert np.allclose(hx, 0.5 * dx, rtol=0, atol=1e-18)
    zx, zy = foot_offset(p, 0.0, kind=kind)
    assert np.all(zx == 0.0) and np.array_equal(zy, dy)  # S = 0 lifts in place


def test_vectorised_broadcast_and_wrap():
    phases = np.array([[0.1, 0.6], [0.3, 0.9]])
    steps = np.array([1e-3, -2e-3])
    dx, dy = foot_offset(phases, steps)
    assert dx.shape == dy.shape == (2, 2)
    for i in range(2):
        for j in range(2):
            sx, sy = foot_offset(phases[i, j], steps[j])
            assert dx[i, j] == sx and dy[i, j] == sy
    assert np.array(foot_offset(1.25, S)) == pytest.approx(np.array(foot_offset(0.25, S)))
    assert np.array(foot_offset(-0.75, S)) == pytest.approx(np.array(foot_offset(0.25, S)))


def _phases(swing_fraction):
    """A dense grid, every join either side (one ulp and 1e-12 off), phase 1.0 and beyond."""
    joins = list(swing_instants(swing_fraction)) + [0.0, 1.0]
    near = [math.nextafter(j, side) for j in joins for side in (-1.0, 2.0)]
    near += [j + d for j in joins for d in (-1e-12, 1e-12)]
    return np.concatenate([np.linspace(0.0, 1.0, 1001), joins, near, [-0.3, 1.7, -1e-20]])


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("swing_fraction,retraction", [(0.5, R), (0.3, R), (0.5, 0.0)])
def test_unit_shape_is_the_plain_oracles_to_the_last_bit(kind, swing_fraction, retraction):
    """`UnitTrajectory.shape` and `foot_offset` (one compiled function) give the plain-Python
    oracle's pieces and blend (the controller's arithmetic) bit for bit."""
    config = ControllerConfig.from_config(
        trajectory=kind, swing_fraction=swing_fraction, retraction_ratio=retraction
    )
    oracle = ReferenceController(config, LegKinematics.from_config(), plant())
    unit = UnitTrajectory(kind, retraction, swing_fraction)
    p = _phases(swing_fraction)
    dx, dy = foot_offset(p, S, kind, H_LIFT, retraction, swing_fraction)
    for phase, x, y in zip(p.tolist(), dx.tolist(), dy.tolist()):
        fx, fy = oracle.shape(phase)
        assert unit.shape(phase) == (fx, fy), phase
        assert (x, y) == (S * fx, H_LIFT * fy), phase


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("swing_fraction", [0.5, SIGMA])
@pytest.mark.parametrize("order", [0, 1, 2])
def test_derivatives_equal_the_numpy_oracle_to_rounding(kind, swing_fraction, order):
    """The compiled derivatives against the numpy masks of the pieces: a few ulps of each
    axis's range (the two round differently: s by a product or a quotient, the centre first or
    last); phase 1.0 itself, where the oracle's masks leave 0, is left out."""
    p = _phases(swing_fraction)
    p = p[np.mod(p, 1.0) != 1.0]
    steps = np.linspace(-S, S, p.size)
    got = np.array(foot_offset_derivative(p, steps, order, T, kind, H_LIFT, R, swing_fraction))
    want = np.array(
        reference_trajectory.foot_offset_derivative(
            p, steps, order, T, kind, H_LIFT, R, swing_fraction
        )
    )
    scale = np.abs(want).max(axis=1, keepdims=True)
    error = np.abs(got - want) / scale
    assert error.max() <= 1e-14, (error.max(), p[np.argmax(error.max(axis=0))])


def test_bad_arguments_refused():
    with pytest.raises(ValueError, match="kind"):
        foot_offset(0.1, S, kind="spline")
    with pytest.raises(ValueError, match="retraction_ratio"):
        foot_offset(0.1, S, retraction_ratio=-0.1)


# --- swing_fraction (beyond the paper: tf = sigma T instead of T/2) ---------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_swing_fraction_compresses_the_swing_and_stretches_the_stance(kind):
    """The same foot path in less time: swing phase p of the paper's trajectory is phase
    p sigma / (1/2) here, stance phase 1/2 + u / 2 is sigma + u (1 - sigma)."""
    u = np.linspace(0.0, 1.0, 401)[:-1]
    paper = np.array(foot_offset(0.5 * u, S, kind=kind))
    ours = np.array(foot_offset(SIGMA * u, S, kind=kind, swing_fraction=SIGMA))
    np.testing.assert_allclose(ours, paper, rtol=0, atol=1e-15)
    paper = np.array(foot_offset(0.5 + 0.5 * u, S, kind=kind))
    ours = np.array(foot_offset(SIGMA + (1 - SIGMA) * u, S, kind=kind, swing_fraction=SIGMA))
    np.testing.assert_allclose(ours, paper, rtol=0, atol=1e-15)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("order", [0, 1, 2])
def test_swing_fraction_keeps_every_join_continuous(kind, order):
    joins = set(swing_instants(SIGMA)) | {1.0} if kind == "quintic" else {SIGMA / 2, SIGMA, 1.0}
    p = np.linspace(0.0, 1.0, 20001, endpoint=False)
    scale = np.abs(np.array(foot_offset_derivative(p, S, order, T, kind, H_LIFT, R, SIGMA))).max(
        axis=1
    )
    for join in sorted(joins):
        left = np.array(foot_offset_derivative(join - EPS, S, order, T, kind, H_LIFT, R, SIGMA))
        right = np.array(
            foot_offset_derivative((join + EPS) % 1.0, S, order, T, kind, H_LIFT, R, SIGMA)
        )
        # as the paper's test, with the narrowest piece now sigma / 4 wide
        assert np.all(np.abs(left - right) <= 1e-5 * scale + 1e-15), (kind, order, join)


@pytest.mark.parametrize("kind", KINDS)
def test_swing_fraction_stance_speed_is_s_over_the_stance_time(kind):
    p = np.linspace(SIGMA, 1.0, 7001)[:-1]
    dx, dy = foot_offset(p, S, kind=kind, swing_fraction=SIGMA)
    vx, _ = foot_velocity(p, S, T, kind=kind, swing_fraction=SIGMA)
    assert np.all(dy == 0.0) and dx[0] == pytest.approx(S / 2, abs=1e-15)
    mean = S / ((1.0 - SIGMA) * T)
    assert np.trapezoid(vx, p * T) / ((1.0 - SIGMA) * T) == pytest.approx(-mean, rel=1e-6)
    # the lift peaks at tw = sigma T / 2 and the foot is down from tf = sigma T on
    _, lift = foot_offset(np.array([SIGMA / 2, SIGMA]), S, kind=kind, swing_fraction=SIGMA)
    assert lift[0] == pytest.approx(H_LIFT, abs=1e-15) and lift[1] == 0.0


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.1, math.nan])
def test_swing_fraction_out_of_range_is_refused(bad):
    with pytest.raises(ValueError, match="swing_fraction"):
        foot_offset(0.1, S, swing_fraction=bad)
    with pytest.raises(ValueError, match="swing_fraction"):
        UnitTrajectory("quintic", R, bad)


LANDING = {"landing_fraction": 0.3, "landing_height_ratio": 0.2}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("sigma", [0.5, SIGMA])
def test_the_landing_segment_against_its_closed_form(kind, sigma):
    """The descent ends at r h at rest at (1 - lambda) sigma; the landing lowers the foot from
    r h to the ground by the blend, at rest at both ends, never faster than 15/8 r h / (lambda
    sigma T) (the quintic's peak speed, the cycloid's is 2 r h / (lambda sigma T)); x is the
    paper's; no landing (lambda = 0) is the paper's trajectory to the last bit."""
    lam, r = LANDING["landing_fraction"], LANDING["landing_height_ratio"]
    land = sigma * (1.0 - lam)
    p = np.linspace(0.0, 1.0, 4001, endpoint=False)
    paper = foot_offset(p, S, kind, H_LIFT, R, sigma)
    landed = foot_offset(p, S, kind, H_LIFT, R, sigma, **LANDING)
    assert np.array_equal(landed[0], paper[0])  # x unchanged
    none = foot_offset(p, S, kind, H_LIFT, R, sigma, landing_fraction=0.0, landing_height_ratio=0.7)
    assert np.array_equal(none[1], paper[1])
    _, y_land = foot_offset(land, S, kind, H_LIFT, R, sigma, **LANDING)
    assert float(y_land) == pytest.approx(r * H_LIFT, abs=1e-15)
    for phase in (land - 1e-9, land + 1e-9, sigma - 1e-9):
        _, vy = foot_velocity(phase, S, T, kind, H_LIFT, R, sigma, **LANDING)
        assert abs(float(vy)) < 1e-5 * H_LIFT / T  # at rest at the join and at touchdown
    in_landing = (p > land) & (p < sigma)
    _, vy = foot_velocity(p[in_landing], S, T, kind, H_LIFT, R, sigma, **LANDING)
    peak = (15.0 / 8.0 if kind == "quintic" else 2.0) * r * H_LIFT / (lam * sigma * T)
    assert np.abs(vy).max() == pytest.approx(peak, rel=1e-3)
    y = landed[1]
    assert np.all(y[(p > land) & (p < sigma)] <= r * H_LIFT + 1e-15)  # below r h, never under
    assert np.all(y >= -1e-15) and np.all(y[p >= sigma] == 0.0)  # the ground, stance flat
    assert land in swing_instants(sigma, lam)


def test_the_landing_is_refused_out_of_range():
    for bad in (-0.1, 0.5, float("nan")):
        with pytest.raises(ValueError, match="landing_fraction"):
            foot_offset(0.1, S, landing_fraction=bad)
    for bad in (-0.1, 1.1):
        with pytest.raises(ValueError, match="landing_height_ratio"):
            foot_offset(0.1, S, landing_fraction=0.2, landing_height_ratio=bad)


def test_the_controller_walks_the_landing_and_start_phase_it_is_given():
    """The tick kernel's foot targets for a config with a landing and a start phase are the
    trajectory functions' at the leg's phase frac(f (t + Ts) + phi0 + offset)."""
    from pliobot_control.controller import LocomotionController

    leg = LegKinematics.from_config()
    config = ControllerConfig.from_config(
        gains="straight", gait="trot", start_phase=0.35, swing_fraction=SIGMA, **LANDING
    )
    controller = LocomotionController(config, leg, plant())
    for t in np.linspace(0.0, 0.05, 23):
        phases, xs, ys = controller.foot_targets(t, (S, S, S, S))
        for i, offset in enumerate((0.0, 0.5, 0.5, 0.0)):
            assert phases[i] == pytest.approx((config.frequency_hz * t + 0.35 + offset) % 1.0)
            dx, dy = foot_offset(
                phases[i], S, "quintic", config.lift_m, config.retraction_ratio, SIGMA, **LANDING
            )
            assert xs[i] == pytest.approx(leg.neutral_foot_m[0] + float(dx), abs=1e-15)
            assert ys[i] == pytest.approx(leg.neutral_foot_m[1] + float(dy), abs=1e-15)
