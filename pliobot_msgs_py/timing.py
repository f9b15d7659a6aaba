"""The control period Ts that the whole loop shares, read once from config/timing.yaml.

The simulator steps the world by Ts per tick and stamps tick k at k Ts; the controller holds each
command for Ts and aims at the trajectory at t_k + Ts (paper Section 2.3.2). Both read
`TIMING.control_period_s`, so they cannot disagree; to change Ts, edit config/timing.yaml.
"""

from __future__ import annotations

from dataclasses import dataclass

from pliobot_msgs_py.params import declared_in, param


@dataclass(frozen=True)
@declared_in("timing", "timing")
class TimingParams:
    """config/timing.yaml, section `timing`."""

    control_period_s: float = param(
        "The control period Ts: one simulator tick, for which each command is held.", 1e-5, 0.1)


TIMING = TimingParams()
"""The loop's timing as config/timing.yaml sets it."""
