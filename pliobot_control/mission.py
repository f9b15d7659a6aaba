"""Mission core: a scenario's setpoints as functions of sim time (no ROS, no clock).

    mission = MissionCore(scenario.mission, scenario.duration_s)
    mission.setpoint(t_s)     # the tick's Setpoint (yaw, open-loop modes)
    mission.setpoint_at(stamp_ns)   # the same, stamped with its tick (as /pliobot/yaw_setpoint)
    mission.path_m()          # path mode: the waypoints as published once (closed: + the start)

The data flows from here: `MissionSpec` (a scenario's `mission` section, which
pliobot_control.scenario reads) in, `Setpoint` (what one tick asks of the controller, which
pliobot_control.dispatch answers) out. Neither loads the controller: the mission node imports
this module alone.
"""

from __future__ import annotations

import bisect
import dataclasses
import math

from pliobot_control.guidance import GuidanceConfig, PathGuidance
from pliobot_msgs_py.angles import wrap_rad
from pliobot_msgs_py.limits import MAX_PATH_POSES, PATH_EXTENT_M
from pliobot_msgs_py.params import ParameterError, require_range, spec_of

MODES = ("yaw_schedule", "yaw_rate", "open_loop", "path")
"""The mission modes a scenario names (`mission.mode`)."""
SETPOINT_MODES = ("yaw", "open_loop", "path")
"""The kinds of setpoint a tick is given (`Setpoint.mode`)."""
GUIDANCE_FIELDS = tuple(f.name for f in dataclasses.fields(GuidanceConfig))
"""The path guidance's parameters, which a mission may set (GuidanceConfig's fields)."""


@dataclasses.dataclass(frozen=True)
class MissionSpec:
    """The `mission` section. Angles in degrees as users write them; converted at use.

    The path-mode guidance fields left out (None) are the run's guidance config's
    (config/guidance.yaml when the scenario is loaded: `with_guidance`)."""

    mode: str = "yaw_schedule"
    yaw_schedule_deg: tuple[tuple[float, ...], ...] = ((0.0, 0.0),)
    yaw_rate_deg_s: float = 0.0
    initial_yaw_deg: float = 0.0
    left_step_m: float = 0.0
    right_step_m: float = 0.0
    waypoints_m: tuple[tuple[float, ...], ...] = ()
    closed: bool = False
    lookahead_m: float | None = None  # path mode: None is the run's guidance config's
    arrival_tolerance_m: float | None = None
    slowdown_distance_m: float | None = None
    min_step_scale: float | None = None
    max_heading_error_rad: float | None = None

    def __post_init__(self):
        if self.mode not in MODES:
            raise ParameterError(f"parameter 'mission.mode' = {self.mode!r} is not one of {MODES}")
        previous = -math.inf
        for i, entry in enumerate(self.yaw_schedule_deg):
            if len(entry) != 2:
                raise ParameterError(
                    f"parameter 'mission.yaw_schedule_deg[{i}]' = {entry!r} must be [t_s, yaw_deg]"
                )
            if entry[0] < 0.0 or entry[0] <= previous:
                raise ParameterError(
                    f"parameter 'mission.yaw_schedule_deg[{i}]' time "
                    f"{entry[0]!r} must be >= 0 and increasing"
                )
            previous = entry[0]
        require_range("mission.yaw_rate_deg_s", self.yaw_rate_deg_s, -360.0, 360.0)
        for name in ("left_step_m", "right_step_m"):
            require_range(f"mission.{name}", getattr(self, name), -0.01, 0.01)
        if len(self.waypoints_m) > MAX_PATH_POSES:
            raise ParameterError(
                f"parameter 'mission.waypoints_m' has {len(self.waypoints_m)} "
                f"waypoints, more than the {MAX_PATH_POSES} a path may have"
            )
        for i, point in enumerate(self.waypoints_m):
            if len(point) != 2:
                raise ParameterError(
                    f"parameter 'mission.waypoints_m[{i}]' = {point!r} must be [x_m, y_m]"
                )
            for value in point:
                require_range(f"mission.waypoints_m[{i}]", value, -PATH_EXTENT_M, PATH_EXTENT_M)
        if self.mode == "path" and not self.waypoints_m:
            raise ParameterError("parameter 'mission.waypoints_m' is empty in path mode")
        for name in GUIDANCE_FIELDS:
            value = getattr(self, name)
            if value is not None:
                spec_of(GuidanceConfig, name).check(f"mission.{name}", value)

    def with_guidance(self, config: GuidanceConfig) -> MissionSpec:
        """This mission with each guidance field it leaves out (None) taken from `config`."""
        return dataclasses.replace(
            self,
            **{
                name: getattr(config, name)
                for name in GUIDANCE_FIELDS
                if getattr(self, name) is None
            },
        )

    def guidance_config(self) -> GuidanceConfig:
        """The path guidance's config; ParameterError naming a field this mission leaves out
        (resolve them with `with_guidance`, as loading a scenario does)."""
        missing = [name for name in GUIDANCE_FIELDS if getattr(self, name) is None]
        if missing:
            raise ParameterError(
                f"parameter 'mission.{missing[0]}' has no value: resolve the "
                "mission against the run's guidance config (with_guidance)"
            )
        return GuidanceConfig(**{name: getattr(self, name) for name in GUIDANCE_FIELDS})


@dataclasses.dataclass(frozen=True, slots=True)
class Setpoint:
    """What the mission asks of one tick; build it with `yaw`, `open_loop` or `path`."""

    mode: str
    yaw_rad: float = math.nan  # yaw: psi_ref
    left_step_m: float = 0.0  # open_loop: legs 3, 4
    right_step_m: float = 0.0  # open_loop: legs 1, 2
    guidance: PathGuidance | None = None  # path: the follower of the latched path
    stamp_ns: int | None = None  # yaw: the tick it is for (None: any tick)

    def __post_init__(self):
        if self.mode not in SETPOINT_MODES:
            raise ValueError(f"setpoint mode {self.mode!r} is not one of {SETPOINT_MODES}")

    @classmethod
    def yaw(cls, yaw_rad: float, stamp_ns: int | None = None) -> Setpoint:
        return cls("yaw", yaw_rad=yaw_rad, stamp_ns=None if stamp_ns is None else int(stamp_ns))

    @classmethod
    def open_loop(cls, left_step_m: float, right_step_m: float) -> Setpoint:
        return cls("open_loop", left_step_m=left_step_m, right_step_m=right_step_m)

    @classmethod
    def path(cls, guidance: PathGuidance | None) -> Setpoint:
        return cls("path", guidance=guidance)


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
            return wrap_rad(
                math.radians(self.spec.initial_yaw_deg + self.spec.yaw_rate_deg_s * t_s)
            )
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
