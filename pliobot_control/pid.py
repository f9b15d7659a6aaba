"""Yaw-error wrap (Eq. 49) and the discrete parallel PID of the paper's co-simulation (Eq. 47).

Paper units: error in degrees, output u in metres (a step-length correction, Eq. 48).
`u_k = Kp e_k + Ki Ts sum_{j<=k} e_j + Kd (e_k - e_{k-1}) / Ts` (docs/design.md 5.2).

Anti-windup is conditional integration (integrator clamping): the output is the saturation of
Eq. 47 to [-u_max, u_max]; a tick's error is added to the sum only if that unsaturated output is
inside the range, or the error has the opposite sign to it (pulls it back toward the range). Why
this one: the paper states no scheme; clamping needs no extra tuning constant (unlike
back-calculation's tracking time), leaves the law exactly Eq. 47 whenever it is not saturated, and
in a saturated turn (a 90 deg corner at Ki Ts = 8e-9 m/deg/tick would otherwise wind up by about
0.7 mm per second) it lets the integral recover as soon as the error changes sign.
The derivative term uses e_prev = e on the first tick after reset (no derivative kick).
"""

from __future__ import annotations

import math


def wrap_deg(angle_deg: float) -> float:
    """Eq. 49's wrap, mod(a + 180, 360) - 180, into [-180, 180)."""
    return (angle_deg + 180.0) % 360.0 - 180.0


def yaw_error_deg(yaw_setpoint_rad: float, yaw_rad: float) -> float:
    """Eq. 49: e = mod(psi_ref - psi + 180, 360) - 180 in degrees, from angles in rad."""
    return wrap_deg(math.degrees(yaw_setpoint_rad - yaw_rad))


class PID:
    """Discrete parallel PID with conditional-integration anti-windup; plain floats."""

    __slots__ = ("kp", "ki", "kd", "ts", "u_max", "error_sum", "error_prev", "saturated", "_first")

    def __init__(self, kp: float, ki: float, kd: float, ts: float, u_max: float = math.inf):
        if not ts > 0.0:
            raise ValueError(f"ts = {ts!r} must be > 0")
        if not u_max > 0.0:
            raise ValueError(f"u_max = {u_max!r} must be > 0")
        self.kp, self.ki, self.kd, self.ts, self.u_max = kp, ki, kd, ts, u_max
        self.reset()

    def reset(self) -> None:
        self.error_sum = 0.0  # sum(e), deg (times Ts gives the integral in deg s)
        self.error_prev = 0.0
        self.saturated = False
        self._first = True

    def update(self, error: float) -> float:
        """One tick: error (deg) -> u (m), saturated to +-u_max."""
        prev = error if self._first else self.error_prev
        self._first = False
        p_d = self.kp * error + self.kd * (error - prev) / self.ts
        candidate_sum = self.error_sum + error
        u = p_d + self.ki * self.ts * candidate_sum
        u_max = self.u_max
        if u > u_max or u < -u_max:
            # hold the integral unless this error pulls the output back toward the range
            if error * u < 0.0:
                self.error_sum = candidate_sum
            self.saturated = True
            u = u_max if u > u_max else -u_max
        else:
            self.error_sum = candidate_sum
            self.saturated = False
        self.error_prev = error
        return u
