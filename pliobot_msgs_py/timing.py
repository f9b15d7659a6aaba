"""The control period Ts that the whole loop shares (config/timing.yaml, section `timing`).

The simulator steps the world by Ts per tick and stamps tick k at k Ts; the controller holds each
command for Ts and aims at the trajectory at t_k + Ts (paper Section 2.3.2); the recorder checks
the stamps against it. Each of those nodes declares `timing.control_period_s`, and the runner
sets all of them from the one run's TimingParams, so they cannot disagree:

    timing = load_timing()            # config/timing.yaml as it is now
    timing.control_period_s
"""

from __future__ import annotations

from dataclasses import dataclass

from pliobot_msgs_py.params import declared_in, load, param


@dataclass(frozen=True)
@declared_in("timing", "timing")
class TimingParams:
    """config/timing.yaml, section `timing`."""

    control_period_s: float = param(
        "The control period Ts: one simulator tick, for which each command is held.", 1e-5, 0.1
    )


def load_timing(paths=None, **overrides) -> TimingParams:
    """TimingParams from config/timing.yaml (or the given parameter files), then `overrides`."""
    return load(TimingParams, overrides, paths)
