"""Gymnasium environments over the core loop (the simulator and the control law, no ROS).

    import gymnasium
    import pliobot_control.lab.gym  # registers the ids below
    env = gymnasium.make("PLioBot/YawTracking-v0")             # or any id of ENV_IDS
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Ids (ENV_IDS; each takes the keywords of `PLioBotEnv`: `scenario`, `duration_s`, `sim_overrides`):

- `PLioBot/YawTracking-v0`, `PLioBot/YawTracking-Rates-v0`: track the yaw setpoint schedule of a
  yaw scenario (default `steering-trot`: psi_ref 0 -> 180 deg in 30 deg steps every 2 s) while
  walking;
- `PLioBot/PathFollowing-v0`, `PLioBot/PathFollowing-Rates-v0`: follow the waypoints of a path
  scenario (default `path-square`; `path-straight`, `path-circle`, ...).

Actions. `action="steps"` (the ids without `-Rates`): the paper's control input, the left (legs
3, 4) and right (legs 1, 2) step lengths (m), a Box [-Smax, Smax]^2 (Smax the scenario's
`controller.max_step_m`, the bound the allocation clamps to, Eq. 48; a negative step walks
back). One env step is one stride, one gait cycle T = 1 / f: step k runs the ticks
round(k T / Ts) .. round((k+1) T / Ts) - 1, each answered by the controller's own open-loop tick
(dispatch.command with Setpoint.open_loop: gait, trajectory, leg IK, rate and stroke limits), as
the core loop runs an open-loop scenario. `action="rates"`: the eight actuator displacement rates
(m/s, ACTUATOR_NAMES order), a Box [-r, r]^8 with r the controller's `rate_limit_m_per_s`
(actions outside it are clipped to it; the simulator clamps again at its own saturation and
the stroke); one env step is one control period Ts.

Observation: a float64 Box, OBSERVATION_FIELDS then the task's (YAW_FIELDS or PATH_FIELDS), each
(name, unit, low, high): the body's position (world, m), yaw (rad, from the quaternion as the
controller reads it), tilt (rad), linear (m/s) and angular (rad/s) velocity (world), the eight
actuator displacements (m, within the piezo's free stroke) and rates (m/s), the gait phase of
leg 1 and the sim time (s); then the yaw setpoint psi_ref and the error wrap(psi_ref - psi)
(Eq. 49, rad), or the path guidance's setpoint (pure pursuit, pliobot_control.guidance), its
heading error (rad), the cross-track error (m, + left of the path) and the path remaining (m).

Reward, summed over the ticks of the env step (each tick's state after its command), and scaled
by the judge's own bounds (judge.BOUNDS), so 1 is a second spent at the bound:

- yaw: -(e / e_b)^2 Ts / 1 s, e the yaw error (deg, Eq. 49), e_b = YAW_ERROR_SCALE_DEG (the
  square's steady-state bound, 1.5 deg, Fig. 34);
- path: -(d / d_b)^2 Ts / 1 s + (progress made) / (v0 1 s), d the cross-track error, d_b =
  CROSS_TRACK_SCALE_M (the straight line's bound, 0.4 cm, Fig. 32), v0 = 2 S0 / T the nominal
  walking speed (Eqs. 37-38): walking the path at v0 earns 1 a second.

Termination: `terminated` when the robot tips over (judge.tipped_over, the report's test: tilt
beyond judge.TIPPED_TILT_DEG), when the simulator raises SimDivergedError (its own detection), or
(path) when the guidance reports the final waypoint reached; a tip or a divergence is charged
the worst the task's error term costs for every second left to the time limit (`worst_cost_per_s`:
yaw, the largest error there is, 180 deg; path, standing the path's extent off it and making no
progress), so tipping over never pays. `truncated` at the time limit, the scenario's duration (or
`duration_s`), counted by the env itself (no TimeLimit wrapper; `max_episode_steps` is unset).
`info`: `reason` ("running", "time limit", "tipped over", "arrived", the divergence), `t_s`.

Seeding: `reset(seed=s)` draws the start yaw offset from U(-r, r), r = START_YAW_RANGE_RAD (the
report's perturbed starts, robustness.PERTURBATIONS_MRAD), from the env's generator, and every
later reset without a seed draws the next; an env never seeded starts every episode at the
scenario's own start (offset 0), the start of `core_loop.run_core`. Each reset builds a fresh
simulator and controller, so an episode is a function of its start and its actions: two envs
with the same seed and actions give equal observations, bit for bit. Nothing reads a clock.
docs/gym.md has the details, the vector env and the example (pliobot_control.lab.gym_example).
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium
import numpy as np
from gymnasium import spaces

from pliobot_control.dispatch import Measurement, Setpoint, command
from pliobot_control.guidance import PathGuidance
from pliobot_control.lab.core_loop import NS_PER_S, controller_for, sim_config, simulator
from pliobot_control.lab.judge import BOUNDS, CM_PER_M, tipped_over
from pliobot_control.lab.metrics import tilt_rad
from pliobot_control.lab.robustness import PERTURBATIONS_MRAD
from pliobot_control.mission import MissionCore
from pliobot_control.pid import yaw_error_deg
from pliobot_control.scenario import Scenario, load_scenario
from pliobot_msgs_py.names import ACTUATOR_NAMES
from pliobot_sim.model import piezo, turning
from pliobot_sim.simulator import SimDivergedError

TASKS = ("yaw", "path")
ACTIONS = ("steps", "rates")
DEFAULT_SCENARIOS = {"yaw": "steering-trot", "path": "path-square"}
"""The scenario each task runs unless told: the trot ones, whose runs are exact (periodic)."""
TASK_MODES = {"yaw": ("yaw_schedule", "yaw_rate"), "path": ("path",)}
"""The mission modes a task's scenario may have."""

ENV_IDS = {
    "PLioBot/YawTracking-v0": {"task": "yaw", "action": "steps"},
    "PLioBot/YawTracking-Rates-v0": {"task": "yaw", "action": "rates"},
    "PLioBot/PathFollowing-v0": {"task": "path", "action": "steps"},
    "PLioBot/PathFollowing-Rates-v0": {"task": "path", "action": "rates"},
}

START_YAW_RANGE_RAD = max(abs(m) for m in PERTURBATIONS_MRAD) * 1e-3
"""Half-width of a seeded reset's start-yaw offset (rad): the report's perturbed starts."""
YAW_ERROR_SCALE_DEG = BOUNDS["square"].limit
"""The yaw error that costs 1 a second (deg): the square's steady-state bound (Fig. 34)."""
CROSS_TRACK_SCALE_M = BOUNDS["path-straight"].limit / CM_PER_M
"""The cross-track error that costs 1 a second (m): the straight line's bound (Fig. 32)."""
LARGEST_YAW_ERROR_DEG = 180.0
"""The largest yaw error there is: Eq. 49 wraps it to [-180, 180) deg."""

_INF = math.inf
OBSERVATION_FIELDS = (
    ("x", "m", -_INF, _INF),
    ("y", "m", -_INF, _INF),
    ("z", "m", -_INF, _INF),
    ("yaw", "rad", -math.pi, math.pi),
    ("tilt", "rad", 0.0, math.pi),
    ("vx", "m/s", -_INF, _INF),
    ("vy", "m/s", -_INF, _INF),
    ("vz", "m/s", -_INF, _INF),
    ("wx", "rad/s", -_INF, _INF),
    ("wy", "rad/s", -_INF, _INF),
    ("wz", "rad/s", -_INF, _INF),
    *((f"{name}_position", "m", "-stroke", "stroke") for name in ACTUATOR_NAMES),
    *((f"{name}_rate", "m/s", -_INF, _INF) for name in ACTUATOR_NAMES),
    ("gait_phase", "1", 0.0, 1.0),
    ("t", "s", 0.0, _INF),
)
"""Every task's observation, in order: (name, unit, low, high); `stroke` is the piezo's free
stroke at the maximum field (pliobot_sim.model.piezo.free_stroke_m), where the simulator clamps."""
YAW_FIELDS = (("yaw_setpoint", "rad", -math.pi, math.pi), ("yaw_error", "rad", -math.pi, math.pi))
PATH_FIELDS = (
    ("guidance_yaw_setpoint", "rad", -math.pi, math.pi),
    ("heading_error", "rad", -math.pi, math.pi),
    ("cross_track_error", "m", -_INF, _INF),
    ("remaining_path", "m", 0.0, _INF),
)
_BASE = len(OBSERVATION_FIELDS)


def observation_fields(task: str) -> tuple[tuple[str, str, object, object], ...]:
    """The observation's fields of `task`, in order: (name, unit, low, high)."""
    return OBSERVATION_FIELDS + (YAW_FIELDS if task == "yaw" else PATH_FIELDS)


def task_scenario(
    task: str,
    scenario: str | Scenario | None = None,
    duration_s: float | None = None,
    sim_overrides: dict | None = None,
) -> Scenario:
    """The scenario an env of `task` runs: `scenario` (a name, a path or a Scenario; None, the
    task's default) with `duration_s` and the flat `sim_overrides` (`sim.leg_compliance`, ...);
    ValueError of one line naming the input a task cannot run."""
    if task not in TASKS:
        raise ValueError(f"task {task!r} is not one of {TASKS}")
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(DEFAULT_SCENARIOS[task] if scenario is None else scenario)
    if scenario.mission.mode not in TASK_MODES[task]:
        raise ValueError(
            f"scenario {scenario.name!r}: mission mode {scenario.mission.mode!r} is not one of "
            f"{TASK_MODES[task]}, which the {task} task needs"
        )
    if duration_s is not None:
        if not (isinstance(duration_s, (int, float)) and 0.0 < duration_s <= 3600.0):
            raise ValueError(f"duration_s = {duration_s!r} must be a number in (0, 3600]")
        scenario = dataclasses.replace(scenario, duration_s=float(duration_s))
    if sim_overrides:
        scenario = dataclasses.replace(scenario, sim={**scenario.sim, **dict(sim_overrides)})
    return scenario


class PLioBotEnv(gymnasium.Env):
    """One PLioBot on the ground, stepped through the core loop's parts (module docstring)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        task: str = "yaw",
        action: str = "steps",
        scenario: str | Scenario | None = None,
        duration_s: float | None = None,
        sim_overrides: dict | None = None,
    ):
        if action not in ACTIONS:
            raise ValueError(f"action {action!r} is not one of {ACTIONS}")
        self.task, self.action = task, action
        self.scenario = task_scenario(task, scenario, duration_s, sim_overrides)
        self.config = self.scenario.controller_config()
        self.sim_config = sim_config(self.scenario.sim)
        self.control_period_s = float(self.sim_config.control_period_s)
        self._ts_ns = round(self.control_period_s * NS_PER_S)
        self.ticks = round(self.scenario.duration_s / self.control_period_s)
        self.period_s = 1.0 / self.config.frequency_hz
        self.config.check_frequency(self.control_period_s)
        stroke = float(piezo.free_stroke_m(self.sim_config.piezo))
        fields = observation_fields(task)
        bound = {"-stroke": -stroke, "stroke": stroke}
        self.observation_space = spaces.Box(
            np.array([bound.get(f[2], f[2]) for f in fields], dtype=np.float64),
            np.array([bound.get(f[3], f[3]) for f in fields], dtype=np.float64),
            dtype=np.float64,
        )
        if action == "steps":
            s_max = self.config.max_step_m
            self.action_space = spaces.Box(-s_max, s_max, shape=(2,), dtype=np.float64)
        else:
            r = self.config.rate_limit_m_per_s
            self.action_space = spaces.Box(-r, r, shape=(8,), dtype=np.float64)
        spec = self.scenario.mission
        if task == "path":
            self.nominal_speed_m_per_s = turning.side_velocity_m_per_s(
                self.config.base_step_m, self.period_s, 1.0 - self.config.swing_fraction
            )
            if not self.nominal_speed_m_per_s > 0.0:
                raise ValueError(
                    f"scenario {self.scenario.name!r}: controller.base_step_m = "
                    f"{self.config.base_step_m!r} walks nowhere; the path task needs S0 > 0"
                )
        self.worst_cost_per_s = self._worst_cost_per_s(spec)
        self._seeded = False
        self._sim = None
        self._state = None

    # -- gymnasium -------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new episode: a fresh simulator and controller from the scenario's start, its yaw
        offset by a draw from the env's generator once it has been seeded (module docstring).
        `options={"start_yaw_offset_rad": a}` sets the offset instead (any finite a, rad)."""
        super().reset(seed=seed)
        self._seeded = self._seeded or seed is not None
        offset = 0.0
        if options and "start_yaw_offset_rad" in options:
            offset = float(options["start_yaw_offset_rad"])
            if not math.isfinite(offset):
                raise ValueError(f"options start_yaw_offset_rad = {offset!r} must be finite")
        elif self._seeded:
            offset = float(self.np_random.uniform(-START_YAW_RANGE_RAD, START_YAW_RANGE_RAD))
        self.close()
        base_yaw = self.sim_config.sim.initial_yaw_rad
        overrides = dict(self.scenario.sim)
        if offset != 0.0:
            overrides["sim.initial_yaw_rad"] = base_yaw + offset
        self._sim = simulator(overrides)
        self._state = self._sim.reset()
        self._controller = controller_for(self.config, self._sim.config)
        spec = self.scenario.mission
        if self.task == "yaw":
            self._mission = MissionCore(spec, self.scenario.duration_s)
        else:
            self._guidance = PathGuidance(
                spec.waypoints_m, spec.guidance_config(), closed=spec.closed
            )
        self._tick = 0
        self._stride = 0
        self._ended = None
        self._progress_m = 0.0
        self._measure()
        info = {"reason": "running", "t_s": self._measurement.t_s, "start_yaw_offset_rad": offset}
        return self._observation(), info

    def step(self, action):
        if self._sim is None:
            raise RuntimeError("call reset() before step()")
        values = np.asarray(action, dtype=np.float64).reshape(-1)
        if values.shape != self.action_space.shape or not np.all(np.isfinite(values)):
            raise ValueError(
                f"action {values.tolist()!r}: need {self.action_space.shape[0]} finite values "
                f"({'left, right step m' if self.action == 'steps' else 'rates m/s'})"
            )
        cost = 0.0
        if self.action == "steps":
            self._stride += 1
            end = min(round(self._stride * self.period_s / self.control_period_s), self.ticks)
            setpoint = Setpoint.open_loop(float(values[0]), float(values[1]))
            while self._tick < end and self._ended is None:
                rates = command(self._controller, self._measurement, setpoint).rates_m_per_s
                cost += self._advance(rates)
        else:
            low, high = self.action_space.low, self.action_space.high
            cost += self._advance(np.clip(values, low, high))
        reason = self._ended
        terminated = reason is not None
        if terminated and reason != "arrived":  # tipped over or diverged
            cost += self.worst_cost_per_s * (self.ticks - self._tick) * self.control_period_s
        truncated = not terminated and self._tick >= self.ticks
        if truncated:
            reason = "time limit"
        info = {"reason": reason or "running", "t_s": self._measurement.t_s}
        return self._observation(), -cost, terminated, truncated, info

    def close(self):
        if self._sim is not None:
            self._sim.close()
            self._sim = None

    # -- the loop --------------------------------------------------------------------------

    def _advance(self, rates) -> float:
        """One tick with `rates`: the new state, its measurement, the tick's cost."""
        try:
            state = self._sim.step(rates)
        except SimDivergedError as error:
            self._ended = f"simulation diverged: {error}"
            return 0.0
        self._state = state
        self._tick += 1
        cost = self._measure()
        if tipped_over(state.orientation_xyzw):
            self._ended = "tipped over"
        return cost

    def _measure(self) -> float:
        """Read the state as the controller node does (dispatch.Measurement) and the task's
        values of it; the cost of the tick that reached it."""
        state = self._state
        self._measurement = m = Measurement.from_pose(
            state.tick * self._ts_ns,
            float(state.position_m[0]),
            float(state.position_m[1]),
            state.orientation_xyzw.tolist(),
            state.actuator_position_m,
        )
        ts = self.control_period_s
        if self.task == "yaw":
            setpoint = self._mission.yaw_setpoint_rad(m.t_s)
            error_deg = yaw_error_deg(setpoint, m.yaw_rad)
            self._task_values = (setpoint, math.radians(error_deg))
            return (error_deg / YAW_ERROR_SCALE_DEG) ** 2 * ts
        progress = self._progress_m
        out = self._guidance.update(m.x_m, m.y_m, m.yaw_rad)
        if out.done:
            self._ended = "arrived"
        self._progress_m = out.progress_m
        heading = math.radians(yaw_error_deg(out.yaw_setpoint_rad, m.yaw_rad))
        self._task_values = (
            out.yaw_setpoint_rad,
            heading,
            out.cross_track_error_m,
            out.remaining_m,
        )
        return (out.cross_track_error_m / CROSS_TRACK_SCALE_M) ** 2 * ts - (
            out.progress_m - progress
        ) / self.nominal_speed_m_per_s

    def _observation(self) -> np.ndarray:
        s, m = self._state, self._measurement
        obs = np.empty(self.observation_space.shape, dtype=np.float64)
        obs[0:3] = s.position_m
        obs[3] = m.yaw_rad
        obs[4] = tilt_rad(*s.orientation_xyzw.tolist())
        obs[5:8] = s.linear_velocity_m_per_s
        obs[8:11] = s.angular_velocity_rad_s
        obs[11:19] = s.actuator_position_m
        obs[19:27] = s.actuator_velocity_m_per_s
        obs[27] = self._controller.gait.cycle_phase(m.t_s)
        obs[28] = m.t_s
        obs[_BASE:] = self._task_values
        return obs

    def _worst_cost_per_s(self, spec) -> float:
        """What the task's error term costs a second at its worst (module docstring): yaw, the
        largest error; path, the diagonal of the box round the path and the start off it, and
        no progress."""
        if self.task == "yaw":
            return (LARGEST_YAW_ERROR_DEG / YAW_ERROR_SCALE_DEG) ** 2
        s = self.sim_config.sim
        points = np.vstack([np.asarray(spec.waypoints_m, float), [[s.initial_x_m, s.initial_y_m]]])
        extent = float(np.hypot(*(points.max(axis=0) - points.min(axis=0))))
        return (extent / CROSS_TRACK_SCALE_M) ** 2 + 1.0


def _register() -> None:
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=f"{__name__}:PLioBotEnv", kwargs=kwargs)


_register()

__all__ = ["ENV_IDS", "PLioBotEnv", "observation_fields", "task_scenario"]
