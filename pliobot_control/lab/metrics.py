"""Signal metrics of a run: pure functions of numpy arrays (paper Section 3).

Each metric takes arrays in SI units (REP 103: x forward, y left, yaw counter-clockwise
positive) and returns plain floats or small dataclasses; nothing here reads a file, a scenario
or a controller. They read the arrays of a `pliobot_control.lab.run_data.RunData` (a recording
or a core run); `pliobot_control.lab.judge.summarize` composes them into a run's figures.

    dev = lateral_deviation(run.x_m, run.y_m, heading_rad=0.0)
    steps = yaw_step_responses(run.t_s, run.yaw_rad, [(0.0, 0.0), (3.0, 90.0)])

Yaw errors follow Eq. 49: `e = mod(psi_ref - psi + 180, 360) - 180` degrees, in [-180, 180).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence

import numpy as np

from pliobot_control import pid
from pliobot_msgs_py.names import ACTUATOR_NAMES
from pliobot_msgs_py.params import require_positive

DEFAULT_BAND_FRACTION = 0.05
DEFAULT_BAND_MIN_DEG = 2.0
DEFAULT_STEADY_FRACTION = 0.3


# --------------------------------------------------------------------------------------------
# Helpers


def wrap_deg(angle_deg):
    """Eq. 49's wrap into [-180, 180) (the controller's `pid.wrap_deg`), on arrays."""
    return pid.wrap_deg(np.asarray(angle_deg, dtype=float))


def tilt_rad(qx: float, qy: float, qz: float, qw: float) -> float:
    """Angle between the body's z axis and the world's for a unit quaternion (x, y, z, w):
    the body z axis is R e_z, whose world z component is 1 - 2 (qx^2 + qy^2)."""
    norm = qx * qx + qy * qy + qz * qz + qw * qw
    return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (qx * qx + qy * qy) / norm)))


def yaw_error_deg(yaw_setpoint_rad, yaw_rad):
    """Eq. 49 on arrays: e = wrap(psi_ref - psi) in degrees."""
    return wrap_deg(np.degrees(np.asarray(yaw_setpoint_rad) - np.asarray(yaw_rad)))


def _window(t_s: np.ndarray, t_start_s: float | None, t_end_s: float | None) -> np.ndarray:
    """Boolean mask of t_start_s <= t <= t_end_s (None: unbounded)."""
    mask = np.ones(len(t_s), dtype=bool)
    if t_start_s is not None:
        mask &= t_s >= t_start_s
    if t_end_s is not None:
        mask &= t_s <= t_end_s
    return mask


def _crossing_time(t0: float, t1: float, a0: float, a1: float, level: float) -> float:
    """Time where a linear interpolation of a between (t0, a0) and (t1, a1) equals level."""
    if a1 == a0:
        return t1
    frac = min(max((level - a0) / (a1 - a0), 0.0), 1.0)
    return t0 + frac * (t1 - t0)


# --------------------------------------------------------------------------------------------
# Straight line


@dataclasses.dataclass(frozen=True)
class LateralDeviation:
    """Signed lateral deviation d from a line (REP 103: d > 0 left of the line's direction)."""

    max_abs_m: float  # max |d|
    signed_at_max_m: float  # d where |d| is largest: its sign says left (+) or right (-)
    max_left_m: float  # max(d, 0)
    max_right_m: float  # max(-d, 0)
    rms_m: float  # sqrt(mean(d^2))


def lateral_deviation(
    x_m,
    y_m,
    origin_xy_m: Sequence[float] | None = None,
    heading_rad: float | None = None,
    yaw_rad=None,
) -> LateralDeviation:
    """Deviation from a commanded straight line, over every sample.

    The line passes through `origin_xy_m` along `heading_rad`; by default the start pose
    (x[0], y[0]) and its initial heading yaw_rad[0] (0 if no yaw is given).
    d = -(x - x0) sin(h) + (y - y0) cos(h): the signed distance, positive to the left.
    """
    x, y = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
    x0, y0 = (x[0], y[0]) if origin_xy_m is None else map(float, origin_xy_m)
    if heading_rad is None:
        heading_rad = float(yaw_rad[0]) if yaw_rad is not None else 0.0
    d = -(x - x0) * math.sin(heading_rad) + (y - y0) * math.cos(heading_rad)
    i = int(np.argmax(np.abs(d)))
    return LateralDeviation(
        max_abs_m=float(abs(d[i])),
        signed_at_max_m=float(d[i]),
        max_left_m=float(max(d.max(), 0.0)),
        max_right_m=float(max(-d.min(), 0.0)),
        rms_m=float(np.sqrt(np.mean(d * d))),
    )


# --------------------------------------------------------------------------------------------
# Yaw steps


@dataclasses.dataclass(frozen=True)
class StepResponse:
    """One hold of a yaw setpoint schedule; times relative to the hold's start `t_start_s`.

    step_deg = wrap(psi_ref_k - psi_ref_{k-1}) (for the first hold: wrap(psi_ref_0 - psi(t0)));
    band_deg = max(band_fraction |step_deg|, band_min_deg).
    rise_time_s: first time |e| <= band_deg (NaN if never);
    settling_time_s: the time from which |e| <= band_deg to the end of the hold (NaN if the hold
    ends outside the band); both linearly interpolated between samples.
    overshoot_deg: the furthest yaw went past psi_ref in the step's direction, max(0, -sign(step) e)
    (NaN for a zero step); overshoot_percent = 100 overshoot_deg / |step_deg|.
    steady_state_error_deg: mean |e| over the last `steady_fraction` of the hold;
    steady_state_max_error_deg: max |e| there; max_abs_error_deg: max |e| over the hold.
    """

    t_start_s: float
    t_end_s: float
    setpoint_deg: float
    step_deg: float
    band_deg: float
    rise_time_s: float
    settling_time_s: float
    overshoot_deg: float
    overshoot_percent: float
    steady_state_error_deg: float
    steady_state_max_error_deg: float
    max_abs_error_deg: float


def setpoint_schedule(
    setpoint_t_s, yaw_setpoint_rad, tolerance_deg: float = 1e-6
) -> list[tuple[float, float]]:
    """A recorded piecewise-constant setpoint as [(t_s, yaw_deg)], one entry per change.

    A change is a wrapped difference larger than `tolerance_deg` from the current hold.
    """
    t = np.asarray(setpoint_t_s, dtype=float)
    yaw_deg = np.degrees(np.asarray(yaw_setpoint_rad, dtype=float))
    if len(t) == 0:
        return []
    schedule = [(float(t[0]), float(wrap_deg(yaw_deg[0])))]
    for ti, yi in zip(t[1:], yaw_deg[1:]):
        if abs(wrap_deg(yi - schedule[-1][1])) > tolerance_deg:
            schedule.append((float(ti), float(wrap_deg(yi))))
    return schedule


def yaw_step_responses(
    t_s,
    yaw_rad,
    schedule_deg: Iterable[Sequence[float]],
    band_fraction: float = DEFAULT_BAND_FRACTION,
    band_min_deg: float = DEFAULT_BAND_MIN_DEG,
    steady_fraction: float = DEFAULT_STEADY_FRACTION,
) -> list[StepResponse]:
    """Per hold of `schedule_deg` ([(t_start_s, yaw_deg)], each held until the next, the last
    until the end of the data), the step metrics of `StepResponse`.

    Errors are Eq. 49's wrapped e = wrap(psi_ref - psi) in degrees, so a step across +-180 deg
    is measured the short way. Holds that start after the last sample are dropped.
    """
    if not 0.0 < steady_fraction <= 1.0:
        raise ValueError(f"steady_fraction = {steady_fraction!r} must be in (0, 1]")
    if band_fraction < 0.0 or band_min_deg < 0.0:
        raise ValueError("band_fraction and band_min_deg must be >= 0")
    t = np.asarray(t_s, dtype=float)
    yaw = np.asarray(yaw_rad, dtype=float)
    schedule = [(float(ts), float(yd)) for ts, yd in schedule_deg]
    out: list[StepResponse] = []
    for k, (t_start, ref_deg) in enumerate(schedule):
        t_end = schedule[k + 1][0] if k + 1 < len(schedule) else math.inf
        mask = (t >= t_start) & (t < t_end)
        if not mask.any():
            continue
        th = t[mask]
        e = wrap_deg(ref_deg - np.degrees(yaw[mask]))
        if k == 0:
            step = float(e[0])  # from where the robot stood to the first setpoint
        else:
            step = float(wrap_deg(ref_deg - schedule[k - 1][1]))
        band = max(band_fraction * abs(step), band_min_deg)
        abs_e = np.abs(e)
        inside = abs_e <= band
        rise = settle = math.nan
        if inside.any():
            j = int(np.argmax(inside))
            rise = (
                th[j] if j == 0 else _crossing_time(th[j - 1], th[j], abs_e[j - 1], abs_e[j], band)
            )
            if inside[-1]:
                outside = np.flatnonzero(~inside)
                if outside.size == 0:
                    settle = th[0]
                else:
                    i = int(outside[-1])
                    settle = _crossing_time(th[i], th[i + 1], abs_e[i], abs_e[i + 1], band)
        hold_end = th[-1] if math.isinf(t_end) else t_end
        steady = th >= hold_end - steady_fraction * (hold_end - t_start)
        if not steady.any():
            steady[-1] = True
        if step != 0.0:
            overshoot = float(max(0.0, np.max(-math.copysign(1.0, step) * e)))
            overshoot_pct = 100.0 * overshoot / abs(step)
        else:
            overshoot = overshoot_pct = math.nan
        out.append(
            StepResponse(
                t_start_s=t_start,
                t_end_s=float(hold_end),
                setpoint_deg=ref_deg,
                step_deg=step,
                band_deg=band,
                rise_time_s=float(rise - t_start),
                settling_time_s=float(settle - t_start),
                overshoot_deg=overshoot,
                overshoot_percent=overshoot_pct,
                steady_state_error_deg=float(np.mean(abs_e[steady])),
                steady_state_max_error_deg=float(np.max(abs_e[steady])),
                max_abs_error_deg=float(np.max(abs_e)),
            )
        )
    return out


def yaw_tracking_error_deg(
    t_s, yaw_rad, setpoint_t_s, yaw_setpoint_rad, t_start_s: float | None = None
) -> np.ndarray:
    """Eq. 49 error at each odometry sample from t_start_s, against the latest setpoint sent
    at or before it (zero-order hold, as the controller sees it); samples before the first
    setpoint are dropped."""
    t = np.asarray(t_s, dtype=float)
    ts = np.asarray(setpoint_t_s, dtype=float)
    index = np.searchsorted(ts, t, side="right") - 1
    keep = (index >= 0) & _window(t, t_start_s, None)
    return yaw_error_deg(np.asarray(yaw_setpoint_rad)[index[keep]], np.asarray(yaw_rad)[keep])


# --------------------------------------------------------------------------------------------
# Pose, heading, speed


def end_offset(x_m, y_m) -> tuple[float, float, float]:
    """(dx, dy, distance) of the last sample from the first, in metres."""
    dx = float(x_m[-1] - x_m[0])
    dy = float(y_m[-1] - y_m[0])
    return dx, dy, math.hypot(dx, dy)


def max_abs_yaw_deg(yaw_rad) -> float:
    """max |unwrap(psi) - psi(t0)| in degrees: how far the heading strayed, turns counted."""
    unwrapped = np.unwrap(np.asarray(yaw_rad, dtype=float))
    return float(np.degrees(np.max(np.abs(unwrapped - unwrapped[0]))))


def turning_rate_rad_per_s(
    t_s, yaw_rad, t_start_s: float | None = None, t_end_s: float | None = None
) -> float:
    """Least-squares slope of unwrap(psi) against t over [t_start_s, t_end_s] (rad/s)."""
    t = np.asarray(t_s, dtype=float)
    mask = _window(t, t_start_s, t_end_s)
    if mask.sum() < 2:
        raise ValueError("turning rate needs at least 2 samples in the window")
    slope, _ = np.polyfit(t[mask], np.unwrap(np.asarray(yaw_rad, dtype=float)[mask]), 1)
    return float(slope)


def _whole_cycles(t_s, values, period_s: float, t_start_s: float | None) -> np.ndarray:
    """`values` from t_start_s cut into whole gait cycles: (cycles, samples per cycle), the
    samples per cycle from the median sample interval; (0, 0) with fewer than two samples or
    a period shorter than one sample."""
    require_positive("period_s", period_s)
    t = np.asarray(t_s, dtype=float)
    mask = _window(t, t_start_s, None)
    t, v = t[mask], np.asarray(values, dtype=float)[mask]
    per_cycle = int(round(period_s / float(np.median(np.diff(t))))) if len(t) >= 2 else 0
    if per_cycle < 1:
        return np.empty((0, 0))
    cycles = len(t) // per_cycle
    return v[: cycles * per_cycle].reshape(cycles, per_cycle)


def stride_yaw_jitter_deg(t_s, yaw_rad, period_s: float, t_start_s: float | None = None) -> float:
    """How much the heading is kicked from one gait cycle to the next, in degrees: the standard
    deviation of d_k, the change of the cycle-mean unwrapped yaw over consecutive whole cycles
    from t_start_s. A cycle's mean removes the gait's own periodic sway, the mean change a
    steady turn; what is left is the stride-to-stride disturbance the yaw loop must reject.
    NaN with fewer than 3 cycles."""
    cycles = _whole_cycles(t_s, np.unwrap(np.asarray(yaw_rad, dtype=float)), period_s, t_start_s)
    if len(cycles) < 3:
        return math.nan
    return float(np.degrees(np.std(np.diff(cycles.mean(axis=1)))))


def cycle_height_range_m(t_s, z_m, period_s: float, t_start_s: float | None = None) -> float:
    """Median over whole gait cycles from t_start_s of the body's height range (max - min of z
    within the cycle): how far the gait throws the body up and down. NaN with no whole cycle."""
    cycles = _whole_cycles(t_s, z_m, period_s, t_start_s)
    if len(cycles) < 1:
        return math.nan
    return float(np.median(np.ptp(cycles, axis=1)))


def feet_touching(foot_normal_force_n) -> np.ndarray:
    """(N, feet) bool: which feet touch the ground at each sample (normal force > 0)."""
    return np.asarray(foot_normal_force_n, dtype=float) > 0.0


def support_fractions(t_s, foot_normal_force_n, t_start_s: float | None = None) -> np.ndarray:
    """(5,) the share of the samples from t_start_s on which 0, 1, 2, 3 and 4 feet touch the
    ground (normal force > 0): the support pattern a gait actually had. The paper's
    trajectories have no double support (swing [0, T/2), stance [T/2, T)), so a gait that walks
    as planned stands on two feet (trot: a diagonal pair, pace: one side's) with brief exchanges
    on three or four; share 0 is time in the air, share 1 time balanced on a single foot. Zeros
    with no samples in the window."""
    t = np.asarray(t_s, dtype=float)
    forces = np.asarray(foot_normal_force_n, dtype=float).reshape(len(t), -1)
    touching = feet_touching(forces[_window(t, t_start_s, None)]).sum(axis=1)
    if len(touching) == 0:
        return np.zeros(forces.shape[1] + 1)
    return np.bincount(touching, minlength=forces.shape[1] + 1) / len(touching)


def foot_paths_leg_m(actuator_position_m, leg) -> np.ndarray:
    """(N, 4, 2) each leg's foot (x, y) in its leg frame, the forward kinematics of the actuator
    positions (N, 8) through `leg` (pliobot_sim.model.kinematics.LegKinematics): the foot the
    actuators put there, without the legs' compliance (like the paper's rigid Fig. 25)."""
    p = np.asarray(actuator_position_m, dtype=float).reshape(-1, len(ACTUATOR_NAMES))
    return leg.foot_from_actuators(p[:, 0::2], p[:, 1::2])


def foot_ranges_m(t_s, feet_leg_m, t_start_s: float | None = None) -> tuple[float, float]:
    """(x range, y range) of leg 1's foot path over [t_start_s, end]: its stroke and lift."""
    mask = _window(np.asarray(t_s, dtype=float), t_start_s, None)
    foot = np.asarray(feet_leg_m, dtype=float)[mask, 0]
    if len(foot) == 0:
        return math.nan, math.nan
    return float(np.ptp(foot[:, 0])), float(np.ptp(foot[:, 1]))


@dataclasses.dataclass(frozen=True)
class CircleFit:
    """Algebraic (Kasa) circle fit; radius signed like Eq. 42 (> 0 turning left)."""

    centre_x_m: float
    centre_y_m: float
    radius_m: float
    rms_residual_m: float  # rms of (distance to centre - |radius|)


def fit_circle(x_m, y_m, yaw_rate_sign: float = 1.0) -> CircleFit:
    """Kasa fit: least squares of x^2 + y^2 + D x + E y + F = 0 (linear in D, E, F), on data
    centred at its mean for conditioning; centre (-D/2, -E/2), R = sqrt(D^2/4 + E^2/4 - F).

    The sign of the radius is the sign of `yaw_rate_sign` (counter-clockwise: left, +R).
    Exact for noise-free points on a circle; with noise, slightly biased on short arcs.
    """
    x, y = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
    if len(x) < 3:
        raise ValueError("a circle fit needs at least 3 points")
    mx, my = x.mean(), y.mean()
    xc, yc = x - mx, y - my
    a = np.column_stack([xc, yc, np.ones_like(xc)])
    (d, e, f), *_ = np.linalg.lstsq(a, -(xc * xc + yc * yc), rcond=None)
    cx, cy = -d / 2.0, -e / 2.0
    radius = math.sqrt(max(cx * cx + cy * cy - f, 0.0))
    residual = np.hypot(xc - cx, yc - cy) - radius
    sign = -1.0 if yaw_rate_sign < 0 else 1.0
    return CircleFit(
        centre_x_m=float(cx + mx),
        centre_y_m=float(cy + my),
        radius_m=sign * radius,
        rms_residual_m=float(np.sqrt(np.mean(residual**2))),
    )


def path_length_m(t_s, x_m, y_m, sample_interval_s: float | None = None) -> float:
    """Sum of the segment lengths of the x-y path.

    With `sample_interval_s` the path is first resampled (linear interpolation) every
    sample_interval_s from t[0]; one gait period filters the stride's sway out of the length.
    """
    t, x, y = (np.asarray(a, dtype=float) for a in (t_s, x_m, y_m))
    if sample_interval_s is not None:
        if sample_interval_s <= 0.0:
            raise ValueError(f"sample_interval_s = {sample_interval_s!r} must be > 0")
        grid = np.arange(t[0], t[-1] + 0.5 * sample_interval_s, sample_interval_s)
        grid = np.clip(grid, t[0], t[-1])
        x, y = np.interp(grid, t, x), np.interp(grid, t, y)
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def forward_speed_m_per_s(
    t_s, x_m, y_m, yaw_rad, t_start_s: float | None = None, t_end_s: float | None = None
) -> float:
    """Mean speed along the body's heading over the window:
    sum_i (dx_i cos psi_i + dy_i sin psi_i) / (t_last - t_first), psi_i the mid-segment heading.

    Sway across the heading does not count; stepping backwards gives a negative speed.
    """
    t = np.asarray(t_s, dtype=float)
    mask = _window(t, t_start_s, t_end_s)
    if mask.sum() < 2:
        raise ValueError("forward speed needs at least 2 samples in the window")
    t, x, y = t[mask], np.asarray(x_m)[mask], np.asarray(y_m)[mask]
    psi = np.unwrap(np.asarray(yaw_rad, dtype=float)[mask])
    mid = 0.5 * (psi[1:] + psi[:-1])
    along = np.diff(x) * np.cos(mid) + np.diff(y) * np.sin(mid)
    return float(np.sum(along) / (t[-1] - t[0]))
