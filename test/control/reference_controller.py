"""The tests' oracle for the controller core: the plain-Python tick as it stood before the fused one.

`ReferenceController(config, leg)` answers `update`, `update_open_loop` and `hold_neutral` with the
arithmetic of the straightforward implementation, step by step as docs/design.md 5.2-5.7 writes it:
Eq. 49's wrap, Eq. 47's PID (its own copy), Eq. 48's allocation, the gait's phases, the unit
trajectory's pieces (Eqs. 44-46), the leg's closed-form inverse kinematics (one call per foot, its
own copy of the scalar formula, reading only the leg's link lengths, angles, actuator lines and
branch signs) and the amplitude and rate limits. Nothing here is shared with
pliobot_control.controller's tick, so a test that replays one sequence of states through both and
finds the rates equal to the last bit shows that the fused tick kept the order of every operation.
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


def _ik(leg, x, y):
    """The leg's scalar IK, written out: foot (x, y) -> (P1, P2)."""
    l1, ll, lm, ln = leg._l1, leg._lleg, leg._lm, leg._ln
    elbow = leg._s[0]
    c = (x * x + y * y - l1 * l1 - ll * ll) / (2.0 * l1 * ll)
    if not -1.0 <= c <= 1.0:
        raise ValueError(f"foot point (x, y) = ({x!r}, {y!r}) m is out of the leg's reach")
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
            raise ValueError(f"foot point (x, y) = ({x!r}, {y!r}) m is out of reach of actuator {i + 1}")
        out.append(-b + leg._s[3 + i] * math.sqrt(disc))
    return out[0], out[1]


class ReferenceController:
    """The oracle: same constructor and tick methods as LocomotionController, rates as a list."""

    def __init__(self, config, leg):
        self.config, self.leg = config, leg
        self.offsets = GAIT_OFFSETS[config.gait]
        x, y = _segments(config.trajectory, config.retraction_ratio, config.swing_fraction)
        self.x_pieces = tuple((p1, p0, 1.0 / (p1 - p0), a - 0.5, b) for p0, p1, a, b in x)
        self.y_pieces = tuple((p1, p0, 1.0 / (p1 - p0), a, b) for p0, p1, a, b in y)
        self.blend = _q if config.trajectory == "quintic" else _c
        self.ts = config.control_period_s
        self.pid = _PID(config.kp_m_per_deg, config.ki_m_per_deg_s, config.kd_m_s_per_deg, self.ts,
                        config.max_control_m * config.turn_efficiency)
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

    def _drive(self, t_s, steps, positions):
        base = self.config.frequency_hz * (t_s + self.ts)
        targets = []
        for i in range(4):
            fx, fy = self.shape((base + self.offsets[i]) % 1.0)
            targets += _ik(self.leg, self.nx + steps[i] * fx, self.ny + self.config.lift_m * fy)
        return self._limit(targets, positions)

    def _limit(self, targets, positions):
        current = list(self.commanded) if positions is None else [float(p) for p in positions]
        stroke = self.config.amplitude_limit_m
        max_step = self.config.rate_limit_m_per_s * self.ts
        rates, commanded = [], []
        for target, now in zip(targets, current):
            target = min(max(target, -stroke), stroke)
            delta = min(max(target - now, -max_step), max_step)
            rates.append(delta * (1.0 / self.ts))
            commanded.append(now + delta)
        self.commanded = commanded
        return np.array(rates)
