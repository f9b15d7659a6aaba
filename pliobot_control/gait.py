"""Gait phase per leg from sim time (paper Section 2.3.1, Fig. 14; docs/design.md 3 and 5.4).

Legs 1 front-right, 2 rear-right, 3 front-left, 4 rear-left. The two legs of a pair share a
phase and the pairs are half a cycle apart: pace pairs the same side ({1,2}, {3,4}), trot the
diagonals ({1,4}, {2,3}). Time is always passed in (sim time); nothing here reads a clock.

Beyond the paper, `start_phase` phi0 shifts every leg's phase, frac(f t + phi0 + offset_i): the
paper's start, phi0 = 0, puts pair one at the start of its swing at t = 0; another phi0 starts
the gait elsewhere in its cycle (at 1/2 the other pair swings first: the mirror start in trot).
"""

from __future__ import annotations

import numpy as np

GAIT_OFFSETS: dict[str, tuple[float, float, float, float]] = {
    "pace": (0.0, 0.0, 0.5, 0.5),  # {1,2} at 0, {3,4} at 1/2
    "trot": (0.0, 0.5, 0.5, 0.0),  # {1,4} at 0, {2,3} at 1/2
}


class Gait:
    """Phase of each leg, `frac(f t + offset_i)` in [0, 1)."""

    __slots__ = ("name", "frequency_hz", "start_phase", "offsets")

    def __init__(self, name: str = "pace", frequency_hz: float = 40.0, start_phase: float = 0.0):
        if name not in GAIT_OFFSETS:
            raise ValueError(f"gait {name!r} is not one of {tuple(GAIT_OFFSETS)}")
        if not frequency_hz > 0.0:
            raise ValueError(f"frequency_hz = {frequency_hz!r} must be > 0")
        if not 0.0 <= start_phase < 1.0:
            raise ValueError(f"start_phase = {start_phase!r} is outside [0, 1)")
        self.name = name
        self.frequency_hz = float(frequency_hz)
        self.start_phase = float(start_phase)
        # phi0 + offset: at phi0 = 0 the offsets themselves, so the paper's start is unchanged
        self.offsets = tuple(self.start_phase + o for o in GAIT_OFFSETS[name])

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_hz

    def cycle_phase(self, t_s: float) -> float:
        """frac(f t + phi0): the phase of leg 1 (offset 0 in both gaits)."""
        return (self.frequency_hz * t_s + self.offsets[0]) % 1.0

    def phases(self, t_s: float) -> tuple[float, float, float, float]:
        """Phases of legs 1..4 at sim time t_s (plain floats, the controller's hot path)."""
        base = self.frequency_hz * t_s
        return tuple((base + offset) % 1.0 for offset in self.offsets)

    def phases_array(self, t_s) -> np.ndarray:
        """Vectorised `phases`: t_s of shape (...) -> (..., 4)."""
        base = self.frequency_hz * np.asarray(t_s, dtype=float)[..., None]
        return np.mod(base + np.asarray(self.offsets), 1.0)
