"""Mission core: a scenario's setpoints as functions of sim time (no ROS, no clock)."""

from __future__ import annotations

import bisect
import math

from pliobot_msgs_py.angles import wrap_rad

from pliobot_control.scenario import MissionSpec


class MissionCore:
    """Yaw setpoints (held steps or a constant-rate ramp), open-loop steps, or a path."""

    def __init__(self, spec: MissionSpec, duration_s: float):
        self.spec = spec
        self.duration_s = duration_s
        self._times = [float(t) for t, _ in spec.yaw_schedule_deg]
        self._yaws = [math.radians(y) for _, y in spec.yaw_schedule_deg]

    @property
    def publishes_yaw(self) -> bool:
        return self.spec.mode in ("yaw_schedule", "yaw_rate")

    def yaw_setpoint_rad(self, t_s: float) -> float:
        """psi_ref(t) in rad, wrapped to [-pi, pi); before the first schedule entry, its yaw."""
        if self.spec.mode == "yaw_rate":
            return wrap_rad(math.radians(self.spec.initial_yaw_deg + self.spec.yaw_rate_deg_s * t_s))
        if self.spec.mode == "yaw_schedule":
            index = max(bisect.bisect_right(self._times, t_s) - 1, 0)
            return wrap_rad(self._yaws[index])
        raise ValueError(f"mission mode {self.spec.mode!r} has no yaw setpoint")

    def done(self, t_s: float) -> bool:
        return t_s >= self.duration_s - 1e-12
