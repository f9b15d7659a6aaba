"""The tests' oracle for the controller core: the tick in plain Python, beside the compiled one.

`ReferenceController(config, leg, plant)` answers `update`, `update_open_loop` and `hold_neutral`
with the arithmetic of the straightforward implementation, step by step as docs/design.md 5.2-5.7
writes it:
Eq. 49's wrap, Eq. 47's PID (its own copy), Eq. 48's allocation, the gait's phases, the unit
trajectory's pieces (Eqs. 44-46), the leg's closed-form inverse kinematics (its own copy of the
scalar formula, reading only the leg's link lengths, angles, actuator lines and branch signs) and
the amplitude and rate limits (`limit`). `ReferenceController.tick` is the controller's tick after
the allocation with every internal value (phases, feet, IK displacements, rates, commanded
positions, limit counts), in the kernel's order: legs grouped by phase offset (groups in the
order their offsets first appear), the shape once per group and the IK once per distinct foot
point of a group (a memo that changes no value, kept so that its call counts are the kernel's:
test/benchmarks/bench_controller.py --counts). Nothing here is shared with
pliobot_control.controller's tick kernel (pliobot_control/_tick_kernel.py,
trajectory.unit_shape, driving.limit_rates), so a test that replays one sequence of states
through both and finds the rates equal to the last bit shows that the kernel kept the order of
every operation.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_control.gait import GAIT_OFFSETS
from pliobot_control.trajectory import _segments


def _q(s):
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def _c(s):
    return s - math.sin(2.0 * math.pi * s) / (2.0 * math.pi)


class _PID:
    def __init__(self, kp, ki, kd, ts, u_max):
        self.kp, self.ki, self.kd, self.ts, self.u_max = kp, ki, kd, ts, u_max
        self.error_sum, self.error_prev, self.saturated, self.first = 0.0, 0.0, False, True

    def update(self, error):
        prev = error if self.first else self.error_prev
        self.first = False
        p_d = self.kp * error + self.kd * (error - prev) / self.ts
        candidate_sum = self.error_sum + error
        u = p_d + self.ki * self.ts * candidate_sum
        if u > self.u_max or u < -self.u_max:
            if error * u < 0.0:
                self.error_sum = candidate_sum
            self.saturated = True
            u = self.u_max if u > self.u_max else -self.u_max
        else:
            self.error_sum = candidate_sum
            self.saturated = False
        self.error_prev = error
        return u


def _clamp(step, max_step):
    return max_step if step > max_step else (-max_step if step < -max_step else step)


class FootOutOfReach(ValueError):
    """The oracle's IK refusing foot point (x, y), which it keeps as `point`."""

    def __init__(self, message, x, y):
        super().__init__(message)
        self.point = (x, y)


def _ik(leg, x, y):
    """The leg's scalar IK, written out: foot (x, y) -> (P1, P2)."""
    l1, ll, lm, ln = leg._l1, leg._lleg, leg._lm, leg._ln
    elbow = leg._s[0]
    c = (x * x + y * y - l1 * l1 - ll * ll) / (2.0 * l1 * ll)
    if not -1.0 <= c <= 1.0:
        raise FootOutOfReach(
            f"foot point (x, y) = ({x!r}, {y!r}) m is out of the leg's reach", x, y
        )
    delta = elbow * math.acos(c)
    theta1 = math.atan2(y, x) - math.atan2(-ll * math.sin(delta), l1 + ll * math.cos(delta))
    theta2 = theta1 - delta
    out = []
    for i, theta in ((0, theta1), (1, theta2)):
        alpha = theta + leg._ab[2 + i]
        wx = leg._ef[2 * i] - lm * math.cos(alpha)
        wy = leg._ef[2 * i + 1] - lm * math.sin(alpha)
        b = wx * leg._uf[2 * i] + wy * leg._uf[2 * i + 1]
        disc = b * b - (wx * wx + wy * wy - ln * ln)
        if disc < 0.0:
            raise FootOutOfReach(
                f"foot point (x, y) = ({x!r}, {y!r}) m is out of reach of actuator {i + 1}", x, y
            )
        out.append(-b + leg._s[3 + i] * math.sqrt(disc))
    return out[0], out[1]


def limit(targets, current, stroke, max_step, inv_ts):
    """The amplitude limit (each target within +-stroke), then the rate limit (each step within
    +-max_step): (rates, commanded, amplitude-limited count, rate-limited count)."""
    rates, commanded = [], []
    n_amplitude = n_rate = 0
    for target, now in zip(targets, current):
        n_amplitude += target > stroke or target < -stroke
        step = min(max(target, -stroke), stroke) - now
        n_rate += step > max_step or step < -max_step
        delta = min(max(step, -max_step), max_step)
        rates.append(delta * inv_ts)
        commanded.append(now + delta)
    return rates, commanded, n_amplitude, n_rate


class ReferenceController:
    """The oracle: same constructor and tick methods as LocomotionController, rates as a list."""

    def __init__(self, config, leg, plant):
        self.config, self.leg = config, leg
        self.amplitude_limit_m = config.stroke_fraction * plant.free_stroke_m
        self.offsets = GAIT_OFFSETS[config.gait]
        self.lift = config.lift_m
        x, y = _segments(config.trajectory, config.retraction_ratio, config.swing_fraction)
        self.x_pieces = tuple((p1, p0, 1.0 / (p1 - p0), a - 0.5, b) for p0, p1, a, b in x)
        self.y_pieces = tuple((p1, p0, 1.0 / (p1 - p0), a, b) for p0, p1, a, b in y)
        self.blend = _q if config.trajectory == "quintic" else _c
        self.ts = plant.control_period_s
        self.pid = _PID(
            config.kp_m_per_deg,
            config.ki_m_per_deg_s,
            config.kd_m_s_per_deg,
            self.ts,
            config.max_control_m * config.turn_efficiency,
        )
        self.nx, self.ny = float(leg.neutral_foot_m[0]), float(leg.neutral_foot_m[1])
        self.neutral = list(_ik(leg, self.nx, self.ny)) * 4
        self.commanded = list(self.neutral)

    def reset(self, t_s=0.0, positions=None):
        self.pid = _PID(self.pid.kp, self.pid.ki, self.pid.kd, self.ts, self.pid.u_max)
        self.commanded = list(self.neutral) if positions is None else [float(p) for p in positions]

    def shape(self, phase):
        phase = phase % 1.0
        fx = fy = 0.0
        for p1, p0, inv, a, b in self.x_pieces:
            if phase < p1:
                fx = a + b * self.blend((phase - p0) * inv)
                break
        for p1, p0, inv, a, b in self.y_pieces:
            if phase < p1:
                fy = a + b * self.blend((phase - p0) * inv) if b else a
                break
        return fx, fy

    def update(self, t_s, yaw_rad, yaw_setpoint_rad, positions=None, base_step_m=None):
        error = (math.degrees(yaw_setpoint_rad - yaw_rad) + 180.0) % 360.0 - 180.0
        u = self.pid.update(error)
        c = self.config
        base = c.base_step_m if base_step_m is None else base_step_m
        v = u / c.turn_efficiency
        right, left = _clamp(base + v, c.max_step_m), _clamp(base - v, c.max_step_m)
        return self._drive(t_s, (right, right, left, left), positions)

    def update_open_loop(self, t_s, left_step_m, right_step_m, positions=None):
        m = self.config.max_step_m
        right, left = _clamp(right_step_m, m), _clamp(left_step_m, m)
        return self._drive(t_s, (right, right, left, left), positions)

    def hold_neutral(self, t_s, positions=None):
        return self._limit(self.neutral, positions)

    def tick(self, t_s, steps, current):
        """The tick after the allocation: -> (phases, xs, ys, targets, rates, commanded, n_amp,
        n_rate) for steps (4,) and positions `current` (8,); FootOutOfReach for the first foot
        point (in the kernel's order) out of reach."""
        base = self.config.frequency_hz * (t_s + self.ts)
        offsets = self.offsets
        order = sorted(range(4), key=lambda i: offsets.index(offsets[i]))  # stable: by group
        phases, xs, ys, targets = [0.0] * 4, [0.0] * 4, [0.0] * 4, [0.0] * 8
        first = {}
        for i in order:
            if offsets[i] not in first:
                first[offsets[i]] = i
                phase = (base + offsets[i]) % 1.0
                fx, fy = self.shape(phase)
                y = self.ny + self.lift * fy
            f = first[offsets[i]]
            phases[i], xs[i], ys[i] = phase, self.nx + steps[i] * fx, y
            if f != i and xs[i] == xs[f]:
                targets[2 * i : 2 * i + 2] = targets[2 * f : 2 * f + 2]
            else:
                targets[2 * i : 2 * i + 2] = _ik(self.leg, xs[i], ys[i])
        rates, commanded, n_amp, n_rate = self.limit(targets, current)
        return tuple(phases), xs, ys, targets, rates, commanded, n_amp, n_rate

    def limit(self, targets, current):
        return limit(
            targets,
            [float(p) for p in current],
            self.amplitude_limit_m,
            self.config.rate_limit_m_per_s * self.ts,
            1.0 / self.ts,
        )

    def _drive(self, t_s, steps, positions):
        current = list(self.commanded) if positions is None else [float(p) for p in positions]
        _, _, _, _, rates, self.commanded, _, _ = self.tick(t_s, steps, current)
        return np.array(rates)

    def _limit(self, targets, positions):
        current = list(self.commanded) if positions is None else [float(p) for p in positions]
        rates, self.commanded, _, _ = self.limit(targets, current)
        return np.array(rates)
