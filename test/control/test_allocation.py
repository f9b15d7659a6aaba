"""Control allocation (Eq. 48) and its signs per Table 2 (Sr > Sl turns left, CCW in REP 103)."""

from __future__ import annotations

import pytest

from pliobot_control.allocation import (
    allocate,
    allocate_sides,
    clamp_step,
    saturating_control_m,
)
from pliobot_control.pid import yaw_error_deg

S0, SMAX = 1e-3, 2e-3


def test_eq48_right_plus_left_minus():
    s1, s2, s3, s4 = allocate(0.3e-3, S0, SMAX)
    assert s1 == s2 == pytest.approx(1.3e-3, abs=1e-18)  # right legs 1, 2
    assert s3 == s4 == pytest.approx(0.7e-3, abs=1e-18)  # left legs 3, 4
    assert allocate(0.0, S0, SMAX) == (S0, S0, S0, S0)


def test_positive_yaw_error_turns_left_per_table2():
    # Target 10 deg CCW of the heading: e > 0, and with Kp > 0 u > 0, so Sr > Sl: a left turn,
    # which is CCW (+yaw) in REP 103. A target CW gives Sr < Sl: a right turn.
    e = yaw_error_deg(0.1745, 0.0)
    assert e > 0
    s1, _, s3, _ = allocate(1.5e-4 * e, S0, SMAX)
    assert s1 > s3
    s1, _, s3, _ = allocate(1.5e-4 * yaw_error_deg(-0.1745, 0.0), S0, SMAX)
    assert s1 < s3


def test_clamping_at_smax():
    assert allocate(1.5e-3, S0, SMAX) == pytest.approx((SMAX, SMAX, -0.5e-3, -0.5e-3), abs=1e-18)
    assert allocate(5e-3, S0, SMAX) == (SMAX, SMAX, -SMAX, -SMAX)  # in-place rotation
    assert allocate(-5e-3, S0, SMAX) == (-SMAX, -SMAX, SMAX, SMAX)
    assert clamp_step(-3e-3, SMAX) == -SMAX and clamp_step(1e-3, SMAX) == 1e-3
    # beyond Smax + S0 neither side changes: the PID's natural saturation level
    u_sat = saturating_control_m(S0, SMAX)
    assert u_sat == pytest.approx(3e-3)
    assert allocate(u_sat, S0, SMAX) == allocate(2 * u_sat, S0, SMAX)


def test_open_loop_sides_paper_cases():
    # Paper Section 3.2: left 0.2 mm / right 2 mm turns left; left 2 / right -2 mm rotates in place.
    assert allocate_sides(0.2e-3, 2e-3, SMAX) == (2e-3, 2e-3, 0.2e-3, 0.2e-3)
    assert allocate_sides(2e-3, -2e-3, SMAX) == (-2e-3, -2e-3, 2e-3, 2e-3)
    assert allocate_sides(3e-3, -9e-3, SMAX) == (-SMAX, -SMAX, SMAX, SMAX)
