"""Driving signals: IK per foot, rate = (target - current) / Ts, amplitude and rate limits.

The limits (driving.limit_rates, compiled, the tick kernel's too) against their closed forms and,
to the last bit, against the plain-Python oracle's (test/control/reference_controller.limit).
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_controller import limit

from pliobot_control.driving import DrivingSignals
from pliobot_sim.model.kinematics import LegKinematics

TS = 1e-3
AMPLITUDE = 1.6e-4
RATE_LIMIT = 0.15  # so at most 150 um per tick


@pytest.fixture(scope="module")
def leg():
    return LegKinematics.from_config()


class CountingLeg:
    """Wraps the real leg and counts IK calls."""

    def __init__(self, leg):
        self.leg, self.calls = leg, 0

    def actuators_from_foot(self, x, y):
        self.calls += 1
        return self.leg.actuators_from_foot(x, y)


def test_targets_are_the_leg_ik_in_actuator_order(leg):
    n = leg.neutral_foot_m
    xs = [n[0] + d for d in (0.0, 1e-3, -1.2e-3, 0.4e-3)]
    ys = [n[1] + d for d in (0.0, 0.5e-3, 0.9e-3, 0.0)]
    targets = DrivingSignals(leg, TS, AMPLITUDE, RATE_LIMIT).actuator_targets(xs, ys)
    expected = leg.actuators_from_foot(np.array(xs), np.array(ys))  # numpy path, independent
    assert np.allclose(targets, expected.reshape(8), rtol=0, atol=1e-15)
    assert targets[0:2] == pytest.approx([0.0, 0.0], abs=1e-15)  # neutral foot -> P = 0


def test_shared_targets_call_ik_once(leg):
    counting = CountingLeg(leg)
    drive = DrivingSignals(counting, TS, AMPLITUDE, RATE_LIMIT)
    n = leg.neutral_foot_m
    a, b = (n[0] + 1e-3, n[1]), (n[0] - 1e-3, n[1] + 1e-4)
    out = drive.actuator_targets([a[0], a[0], b[0], b[0]], [a[1], a[1], b[1], b[1]])  # pace pairs
    assert counting.calls == 2
    assert out[0:2] == out[2:4] and out[4:6] == out[6:8]


def test_rate_is_difference_over_ts_inside_limits():
    drive = DrivingSignals(None, TS, AMPLITUDE, RATE_LIMIT)
    current = [0.0, 1e-5, -2e-5, 5e-5, 0.0, 0.0, 1e-4, -1e-4]
    targets = [1e-5, 0.0, -1e-5, 6e-5, 1e-4, -1e-4, 1.5e-4, -1.5e-4]
    rates, commanded, n_amp, n_rate = drive.limit(targets, current)
    assert n_amp == n_rate == 0
    assert np.allclose(rates, (np.array(targets) - current) / TS, rtol=1e-12, atol=0)
    assert np.allclose(commanded, targets, rtol=0, atol=1e-19)  # one rounding of a 1e-4 sum


def test_amplitude_limit_clamps_target_to_stroke():
    drive = DrivingSignals(None, TS, AMPLITUDE, RATE_LIMIT)
    current = [1.5e-4, -1.5e-4] + [0.0] * 6
    targets = [2e-4, -3e-4] + [0.0] * 6
    rates, commanded, n_amp, n_rate = drive.limit(targets, current)
    assert n_amp == 2 and n_rate == 0
    assert rates[0] == pytest.approx((AMPLITUDE - 1.5e-4) / TS) and commanded[0] == pytest.approx(
        AMPLITUDE
    )
    assert rates[1] == pytest.approx((-AMPLITUDE + 1.5e-4) / TS)
    assert rates[2:] == [0.0] * 6


def test_rate_limit_caps_the_step_per_tick():
    drive = DrivingSignals(None, TS, AMPLITUDE, RATE_LIMIT)
    current = [0.0] * 8
    targets = [1.55e-4, -1.55e-4, 1e-4] + [0.0] * 5  # 155 um > 150 um per tick
    rates, commanded, n_amp, n_rate = drive.limit(targets, current)
    assert (n_amp, n_rate) == (0, 2)
    assert rates[0] == pytest.approx(RATE_LIMIT, rel=1e-12) and rates[1] == pytest.approx(
        -RATE_LIMIT
    )
    assert commanded[0] == pytest.approx(RATE_LIMIT * TS, rel=1e-12)
    assert rates[2] == pytest.approx(0.1)  # 100 um per tick is allowed
    # both limits at once: target 300 um clamps to 160 um, then the 160 um step caps at 150 um
    rates, _, n_amp, n_rate = drive.limit([3e-4] + [0.0] * 7, current)
    assert (n_amp, n_rate) == (1, 1) and rates[0] == pytest.approx(RATE_LIMIT)


def test_limits_equal_the_oracles_to_the_last_bit():
    """Random targets and positions, inside and beyond both limits, on them exactly, signed
    zeros: the same rates, commanded positions and counts as the oracle."""
    drive = DrivingSignals(None, TS, AMPLITUDE, RATE_LIMIT)
    rng = np.random.default_rng(4)
    step = drive.max_step_m
    special = [AMPLITUDE, -AMPLITUDE, 0.0, -0.0, step, -step, AMPLITUDE + step]
    counted = [0, 0]
    for k in range(3000):
        targets = rng.uniform(-2.5 * AMPLITUDE, 2.5 * AMPLITUDE, 8).tolist()
        current = rng.uniform(-1.5 * AMPLITUDE, 1.5 * AMPLITUDE, 8).tolist()
        if k % 3 == 0:
            targets[rng.integers(8)] = special[rng.integers(len(special))]
            current[rng.integers(8)] = special[rng.integers(len(special))]
        got = drive.limit(targets, current)
        want = limit(targets, current, AMPLITUDE, step, drive.inv_ts)
        assert np.array(got[0]).tobytes() == np.array(want[0]).tobytes()
        assert np.array(got[1]).tobytes() == np.array(want[1]).tobytes()
        assert got[2:] == want[2:]
        counted[0] += got[2] > 0
        counted[1] += got[3] > 0
    assert min(counted) > 1000  # both limits acted on many draws
    with pytest.raises(ValueError, match="targets_m has 7 values, current_m 8"):
        drive.limit([0.0] * 7, [0.0] * 8)


def test_refusals():
    for args, name in (
        ((0.0, AMPLITUDE, RATE_LIMIT), "control_period_s"),
        ((TS, 0.0, RATE_LIMIT), "amplitude_limit_m"),
        ((TS, AMPLITUDE, -1.0), "rate_limit_m_per_s"),
    ):
        with pytest.raises(ValueError, match=name):
            DrivingSignals(None, *args)
