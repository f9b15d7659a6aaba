"""The tests' oracle for the foot trajectories (Eqs. 44-46): the pieces evaluated with numpy masks.

`foot_offset_derivative(phase, step_m, order, period_s, kind, lift_m, retraction_ratio,
swing_fraction)` as the vectorised form stood before the compiled one
(pliobot_control.trajectory.unit_shape): per piece of `trajectory._segments` (the pieces'
table, data shared with production), `b * shape^(order)(s) / width^order` on the phases in
[p0, p1), plus `a - centre` for positions, with s = (phase - p0) / width. Its operations are not
the compiled function's (a division by the width, the centre taken last), so the two agree to
rounding, not to the bit: test/control/test_trajectory.py compares them with a tolerance.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_control.trajectory import _segments

_TWO_PI = 2.0 * math.pi


def _q(s, order):
    """Quintic q(s) = 10 s^3 - 15 s^4 + 6 s^5 and its first two derivatives."""
    return (
        s * s * s * (10.0 + s * (-15.0 + 6.0 * s)),
        30.0 * s * s * (1.0 - s) * (1.0 - s),
        60.0 * s * (1.0 - s) * (1.0 - 2.0 * s),
    )[order]


def _c(s, order):
    """Cycloid c(s) = s - sin(2 pi s) / (2 pi) and its first two derivatives."""
    return (
        s - np.sin(_TWO_PI * s) / _TWO_PI,
        1.0 - np.cos(_TWO_PI * s),
        _TWO_PI * np.sin(_TWO_PI * s),
    )[order]


def _piecewise(phase, segments, shape, order, centre):
    out = np.zeros_like(phase)
    for p0, p1, a, b in segments:
        width = p1 - p0
        mask = (phase >= p0) & (phase < p1)
        value = b * shape((phase[mask] - p0) / width, order) / width**order
        out[mask] = value + a - centre if order == 0 else value
    return out


def foot_offset_derivative(
    phase,
    step_m,
    order=0,
    period_s=1.0,
    kind="quintic",
    lift_m=1e-3,
    retraction_ratio=0.275,
    swing_fraction=0.5,
):
    phase = np.mod(np.asarray(phase, dtype=float), 1.0)
    phase, step = np.broadcast_arrays(phase, np.asarray(step_m, dtype=float))
    x_seg, y_seg = _segments(kind, retraction_ratio, swing_fraction)
    shape = _q if kind == "quintic" else _c
    flat = phase.reshape(-1)
    fx = _piecewise(flat, x_seg, shape, order, 0.5).reshape(phase.shape)
    fy = _piecewise(flat, y_seg, shape, order, 0.0).reshape(phase.shape)
    scale = 1.0 / period_s**order
    return step * fx * scale, lift_m * fy * scale
