"""Control allocation (Eq. 48; docs/design.md 5.3): a yaw correction u -> four step amplitudes.

`S1 = S2 = S0 + u` (right legs 1, 2), `S3 = S4 = S0 - u` (left legs 3, 4), each clamped to
|S| <= Smax. A positive u (positive yaw error: target counter-clockwise) lengthens the right side,
and Sr > Sl turns left, counter-clockwise in REP 103 (Table 2).
"""

from __future__ import annotations


def clamp_step(step_m: float, max_step_m: float) -> float:
    """Clamp one step amplitude to [-Smax, Smax]."""
    return max_step_m if step_m > max_step_m else (-max_step_m if step_m < -max_step_m else step_m)


def allocate_sides(
    left_step_m: float, right_step_m: float, max_step_m: float
) -> tuple[float, float, float, float]:
    """Open-loop form: (S1, S2, S3, S4) from the left and right step lengths, clamped."""
    right = clamp_step(right_step_m, max_step_m)
    left = clamp_step(left_step_m, max_step_m)
    return (right, right, left, left)


def allocate(
    u_m: float, base_step_m: float, max_step_m: float
) -> tuple[float, float, float, float]:
    """Eq. 48: (S1, S2, S3, S4) for the PID output u and base step S0."""
    return allocate_sides(base_step_m - u_m, base_step_m + u_m, max_step_m)


def saturating_control_m(base_step_m: float, max_step_m: float) -> float:
    """|u| beyond which neither side's clamped step changes any more: Smax + |S0|."""
    return max_step_m + abs(base_step_m)
