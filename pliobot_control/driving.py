"""Driving signals (paper Fig. 23; docs/design.md 5.6-5.7):
foot targets -> 8 actuator displacement rates.

Per tick: foot target (leg frame) -> actuator displacements by the injected leg IK; amplitude
limit (each target within +-amplitude_limit_m, the actuator's stroke around its unpowered zero);
rate = (target - current) / Ts; rate limit to +-rate_limit_m_per_s. The position the limited rate
reaches after one tick, `current + rate Ts`, is returned as the commanded position: a controller
that has no measured positions uses it as the next tick's "current".

The limits are one compiled function, `_tick_kernel.limit_rates` (numba, IEEE-strict): the
controller's tick kernel calls it, and Python through `DrivingSignals.limit`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from pliobot_control._tick_kernel import limit_rates


class LegIK(Protocol):
    def actuators_from_foot(self, x_m, y_m):  # (...,) (...,) -> (..., 2)
        ...


class DrivingSignals:
    """Amplitude- and rate-limited displacement rates, with plain floats for 8 actuators."""

    __slots__ = ("leg", "ts", "inv_ts", "amplitude_limit_m", "rate_limit_m_per_s", "max_step_m")

    def __init__(
        self,
        leg: LegIK,
        control_period_s: float,
        amplitude_limit_m: float,
        rate_limit_m_per_s: float,
    ):
        if not control_period_s > 0.0:
            raise ValueError(f"control_period_s = {control_period_s!r} must be > 0")
        if not amplitude_limit_m > 0.0:
            raise ValueError(f"amplitude_limit_m = {amplitude_limit_m!r} must be > 0")
        if not rate_limit_m_per_s > 0.0:
            raise ValueError(f"rate_limit_m_per_s = {rate_limit_m_per_s!r} must be > 0")
        self.leg = leg
        self.ts = float(control_period_s)
        self.inv_ts = 1.0 / self.ts
        self.amplitude_limit_m = float(amplitude_limit_m)
        self.rate_limit_m_per_s = float(rate_limit_m_per_s)
        self.max_step_m = self.rate_limit_m_per_s * self.ts  # the most one tick moves

    def actuator_targets(self, feet_x_m: Sequence[float], feet_y_m: Sequence[float]) -> list[float]:
        """Leg IK for 4 feet (leg frame) -> 8 displacements, order leg1_p1, leg1_p2, ..., leg4_p2.

        One scalar IK call per distinct foot point: the leg's scalar path is about 14x cheaper than
        its numpy path on 4 points, and the two legs of a pace pair (same phase, same step) share
        their target, so a pace tick needs 2 calls, a trot tick 2 (u = 0) to 4.
        """
        ik = self.leg.actuators_from_foot
        out: list[float] = []
        cache: dict[tuple[float, float], tuple[float, float]] = {}
        for x, y in zip(feet_x_m, feet_y_m):
            key = (x, y)
            p = cache.get(key)
            if p is None:
                p1, p2 = ik(x, y)
                p = cache[key] = (float(p1), float(p2))
            out += p
        return out

    def limit(self, targets_m: Sequence[float], current_m: Sequence[float]):
        """Amplitude- then rate-limit (`limit_rates`): -> (rates m/s list, commanded positions
        list, amplitude_limited count, rate_limited count)."""
        current = np.array(current_m, dtype=float)
        targets = np.array(targets_m, dtype=float)
        n = current.shape[0]
        if targets.shape != (n,):
            raise ValueError(f"targets_m has {targets.size} values, current_m {n}")
        out = np.empty(2 * n)
        n_amplitude, n_rate = limit_rates(
            targets, 0, current, self.amplitude_limit_m, self.max_step_m, self.inv_ts, out, 0, n
        )
        return out[:n].tolist(), out[n:].tolist(), n_amplitude, n_rate
