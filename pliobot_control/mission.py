"""Mission core: a scenario's setpoints as functions of sim time (no ROS, no clock).

    mission = MissionCore(scenario.mission, scenario.duration_s)
    mission.setpoint(t_s)     # the tick's pliobot_control.dispatch.Setpoint (yaw, open-loop modes)
    mission.setpoint_at(stamp_ns)   # the same, stamped with its tick (as /pliobot/yaw_setpoint)
    mission.path_m()          # path mode: the waypoints as published once (closed: + the start)
"""

from __future__ import annotations

import bisect
import math

from pliobot_msgs_py.angles import wrap_rad

from pliobot_control.dispatch import Setpoint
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

    def setpoint(self, t_s: float) -> Setpoint:
        """The setpoint of tick t_s: psi_ref(t) in the yaw modes, the fixed steps in open loop.
        A path is not a per-tick setpoint: it is published once (`path_m`), and the controller
        follows it with its own PathGuidance (`Setpoint.path`)."""
        if self.spec.mode == "open_loop":
            return Setpoint.open_loop(self.spec.left_step_m, self.spec.right_step_m)
        if self.spec.mode == "path":
            raise ValueError("mission mode 'path' has no per-tick setpoint; follow path_m()")
        return Setpoint.yaw(self.yaw_setpoint_rad(t_s))

    def setpoint_at(self, stamp_ns: int) -> Setpoint:
        """`setpoint(stamp_ns * 1e-9)`, a yaw setpoint stamped with its tick (the mission node's
        /pliobot/yaw_setpoint; the controller pairs it with the state of that stamp)."""
        if self.publishes_yaw:
            return Setpoint.yaw(self.yaw_setpoint_rad(stamp_ns * 1e-9), stamp_ns)
        return self.setpoint(stamp_ns * 1e-9)

    def path_m(self) -> list[tuple[float, float]]:
        """The path's waypoints (x_m, y_m) as the mission publishes them: a closed path repeats
        its first point at the end; empty outside path mode."""
        if self.spec.mode != "path":
            return []
        points = [tuple(map(float, p)) for p in self.spec.waypoints_m]
        if self.spec.closed and points and points[0] != points[-1]:
            points.append(points[0])
        return points

    def done(self, t_s: float) -> bool:
        return t_s >= self.duration_s - 1e-12
