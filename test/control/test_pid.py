"""Yaw-error wrap (Eq. 49) and the discrete parallel PID (Eq. 47, docs/design.md 5.2)."""

from __future__ import annotations

import math

import pytest

from pliobot_control.pid import PID, wrap_deg, yaw_error_deg


def test_hand_computed_sequence():
    # Kp = 2, Ki = 10, Kd = 0.01, Ts = 0.1, so Ki Ts = 1 and Kd / Ts = 0.1. e_prev = e on tick 1.
    #  e     sum   P      I     D                     u
    #  1     1     2      1     0                     3
    #  3     4     6      4     0.1 * 2   = 0.2       10.2
    # -2     2    -4      2     0.1 * -5  = -0.5      -2.5
    #  0.5   2.5   1      2.5   0.1 * 2.5 = 0.25      3.75
    #  4     6.5   8      6.5   0.1 * 3.5 = 0.35      14.85
    #  0     6.5   0      6.5   0.1 * -4  = -0.4      6.1
    pid = PID(2.0, 10.0, 0.01, 0.1)
    errors = [1.0, 3.0, -2.0, 0.5, 4.0, 0.0]
    expected = [3.0, 10.2, -2.5, 3.75, 14.85, 6.1]
    for e, u in zip(errors, expected):
        assert pid.update(e) == pytest.approx(u, rel=1e-12)  # a few roundings of O(1) numbers
    assert pid.error_sum == pytest.approx(6.5) and not pid.saturated
    pid.reset()
    assert pid.update(1.0) == pytest.approx(3.0, rel=1e-12)  # reset clears sum and e_prev


def test_paper_units_deg_in_metres_out():
    # Paper straight-line gains, Ts = 1 ms: a 10 deg error gives 1.5 mm + 8e-8 m (I), no D kick;
    # then 9 deg: 1.35 mm + 8e-9*19 m + 1e-10 * (-1) / 1e-3 m.
    pid = PID(1.5e-4, 8e-6, 1e-10, 1e-3)
    assert pid.update(10.0) == pytest.approx(1.5e-3 + 8e-8, rel=1e-12)
    assert pid.update(9.0) == pytest.approx(1.35e-3 + 8e-9 * 19 - 1e-7, rel=1e-12)


def test_anti_windup_holds_integral_while_saturated():
    # Kp = Ki = 1, Ts = 1, u_max = 5. Errors 3, 3, 3, 3: unsaturated u would be 3 + sum >= 6, so
    # the output sits at 5 and the sum is held at 0. Then e = -1 gives u = -1 + (-1) = -2 at once;
    # a plain integrator would have summed 12 and still output +5 (= min(5, -1 + 11)).
    pid = PID(1.0, 1.0, 0.0, 1.0, u_max=5.0)
    for _ in range(4):
        assert pid.update(3.0) == 5.0 and pid.saturated
    assert pid.error_sum == 0.0
    assert pid.update(-1.0) == pytest.approx(-2.0) and not pid.saturated
    plain = PID(1.0, 1.0, 0.0, 1.0)
    for _ in range(4):
        plain.update(3.0)
    assert min(5.0, plain.update(-1.0)) == 5.0


def test_anti_windup_integrates_error_that_unwinds():
    # Saturated high with a negative error: integrating pulls the output back, so it is allowed.
    pid = PID(1.0, 1.0, 0.0, 1.0, u_max=5.0)
    pid.update(0.0)
    pid.error_sum = 10.0
    assert pid.update(-1.0) == 5.0 and pid.saturated  # -1 + 9 = 8, still saturated
    assert pid.error_sum == 9.0
    assert pid.update(-1.0) == 5.0 and pid.error_sum == 8.0
    pid.error_sum = -10.0
    assert pid.update(2.0) == -5.0 and pid.error_sum == -8.0  # symmetric at -u_max


@pytest.mark.parametrize(
    "angle,wrapped",
    [
        (0.0, 0.0),
        (179.9, 179.9),
        (180.0, -180.0),
        (180.1, -179.9),
        (-179.9, -179.9),
        (-180.0, -180.0),
        (-180.1, 179.9),
        (360.0, 0.0),
        (-540.0, -180.0),
        (270.0, -90.0),
    ],
)
def test_wrap_deg_both_boundaries(angle, wrapped):
    # Range [-180, 180): +180 maps to -180 (same heading); rounding of x.1 values is ~1e-13 deg.
    assert wrap_deg(angle) == pytest.approx(wrapped, abs=1e-12)


def test_yaw_error_takes_short_way_round():
    # Setpoint 170 deg, yaw -170 deg: reaching 170 from -170 is 340 deg CCW or 20 deg CW, so
    # e = -20 deg (turn right). The mirror case gives +20.
    assert yaw_error_deg(math.radians(170), math.radians(-170)) == pytest.approx(-20.0, abs=1e-9)
    assert yaw_error_deg(math.radians(-170), math.radians(170)) == pytest.approx(20.0, abs=1e-9)
    assert yaw_error_deg(math.pi, 0.0) == pytest.approx(-180.0, abs=1e-9)
    assert yaw_error_deg(0.3, 0.1) == pytest.approx(math.degrees(0.2), abs=1e-12)


def test_refusals():
    with pytest.raises(ValueError, match="ts"):
        PID(1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="u_max"):
        PID(1.0, 0.0, 0.0, 1e-3, u_max=0.0)
