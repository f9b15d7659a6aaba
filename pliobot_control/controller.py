"""Locomotion controller core (paper Section 2.3.2, Figs. 22-23): yaw -> 8 actuator rates per tick.

Injected parts, `reset(t)` / `update(t, ...)`, no clock: the yaw error (Eq. 49) feeds the PID
(Eq. 47), whose output u sets the four step amplitudes (Eq. 48, through `TurnAllocation`); the
gait gives each leg's phase from sim time, the trajectory its foot target (Eqs. 44-46) around
the leg's neutral foot point, the leg IK the actuator displacements, and the driving module the
limited rates. `pliobot_control.dispatch.command` chooses the tick's law by mission mode.

Timing: `update(t_k, ...)` answers the state measured at t_k with rates held over
[t_k, t_k + Ts], so the targets are the trajectory at t_k + Ts: integrating the rates puts the
actuators on the trajectory at every tick (no one-tick lag). Step amplitudes act at once (as in
the paper's Simulink model); a jump of S in stance moves the foot target, and the rate limit
spreads the jump over a few ticks.

The hot path uses plain floats and the `math` module: for 4 legs that is cheaper than small numpy
arrays (see test/benchmarks/bench_controller.py).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from pliobot_msgs_py.params import (
    ParameterError, config_files, from_params, load_params, require_range,
)

from pliobot_control.allocation import allocate, allocate_sides, saturating_control_m
from pliobot_control.driving import DrivingSignals
from pliobot_control.gait import GAIT_OFFSETS, Gait
from pliobot_control.pid import PID, yaw_error_deg
from pliobot_control.trajectory import (
    KINDS, SWING_END_PHASE, UnitTrajectory, foot_offset, swing_instants,
)

GAIN_PROFILES = ("straight", "steering")
"""Gain sets in config/controller.yaml: `controller` holds the paper's straight-line / square /
circle gains; `controller_gains_steering` the paper's multi-angle steering gains."""


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Controller parameters (config/controller.yaml, section `controller`); SI, unit in the name."""

    control_period_s: float = 0.001
    frequency_hz: float = 40.0
    gait: str = "pace"
    trajectory: str = "quintic"
    base_step_m: float = 1.0e-3
    max_step_m: float = 2.0e-3
    lift_m: float = 1.0e-3
    retraction_ratio: float = 0.275
    swing_fraction: float = SWING_END_PHASE   # the paper's tf = T/2
    kp_m_per_deg: float = 1.5e-4
    ki_m_per_deg_s: float = 8.0e-6
    kd_m_s_per_deg: float = 1.0e-10
    max_control_m: float = 3.0e-3
    max_rate_m_per_s: float = 0.15
    stroke_limit_m: float = 1.6e-4
    turn_efficiency: float = 1.0

    def __post_init__(self):
        require_range("control_period_s", self.control_period_s, 0.0, 0.1, low_open=True)
        require_range("frequency_hz", self.frequency_hz, 0.0, 0.5 / self.control_period_s,
                      low_open=True)  # at least 2 ticks per gait cycle
        if self.gait not in GAIT_OFFSETS:
            raise ParameterError(f"parameter 'gait' = {self.gait!r} is not one of "
                                 f"{tuple(GAIT_OFFSETS)}")
        if self.trajectory not in KINDS:
            raise ParameterError(f"parameter 'trajectory' = {self.trajectory!r} is not one of "
                                 f"{KINDS}")
        require_range("max_step_m", self.max_step_m, 0.0, 0.01, low_open=True)
        require_range("base_step_m", self.base_step_m, -self.max_step_m, self.max_step_m)
        require_range("lift_m", self.lift_m, 0.0, 0.005)
        require_range("retraction_ratio", self.retraction_ratio, 0.0, 1.0)
        require_range("swing_fraction", self.swing_fraction, 0.0, 1.0, low_open=True)
        if self.swing_fraction == 1.0:
            raise ParameterError("parameter 'swing_fraction' = 1.0 leaves no stance: it must be "
                                 "below 1")
        for name in ("kp_m_per_deg", "ki_m_per_deg_s", "kd_m_s_per_deg"):
            require_range(name, getattr(self, name), 0.0, 1.0)
        require_range("max_control_m", self.max_control_m, 0.0,
                      saturating_control_m(self.base_step_m, self.max_step_m), low_open=True)
        require_range("max_rate_m_per_s", self.max_rate_m_per_s, 0.0, 10.0, low_open=True)
        require_range("stroke_limit_m", self.stroke_limit_m, 0.0, 0.01, low_open=True)
        require_range("turn_efficiency", self.turn_efficiency, 0.0, 1.0, low_open=True)

    @classmethod
    def from_config(cls, paths: Iterable[Path | str] | None = None, gains: str = "straight",
                    **overrides) -> "ControllerConfig":
        """Load config/controller.yaml (or `paths`, later files winning), choose a gain profile,
        then apply keyword overrides (scenario values)."""
        if gains not in GAIN_PROFILES:
            raise ParameterError(f"gain profile {gains!r} is not one of {GAIN_PROFILES}")
        params = load_params(config_files("controller") if paths is None else paths)
        values = {k: v for k, v in params.items() if k.startswith("controller.")}
        if gains == "steering":
            for key, value in params.items():
                if key.startswith("controller_gains_steering."):
                    values["controller." + key.split(".", 1)[1]] = value
        values.update({f"controller.{k}": v for k, v in overrides.items()})
        return from_params(cls, values, "controller")


@dataclasses.dataclass(frozen=True)
class TurnAllocation:
    """Eq. 48 with the turn efficiency eta (`turn_efficiency`; the paper's is 1): the PID's u is a
    step difference in Eq. 39's units, the steps are S1 = S2 = S0 + u / eta (right) and
    S3 = S4 = S0 - u / eta (left), so that a robot turning at eta of Eq. 39's rate keeps the
    paper's loop gain; the PID saturates at eta max_control_m, where the steps stop changing."""

    turn_efficiency: float
    max_control_m: float
    max_step_m: float

    @classmethod
    def of(cls, config: ControllerConfig) -> "TurnAllocation":
        return cls(config.turn_efficiency, config.max_control_m, config.max_step_m)

    @property
    def max_u_m(self) -> float:
        """|u| at which the PID saturates."""
        return self.max_control_m * self.turn_efficiency

    def steps(self, u_m: float, base_step_m: float) -> tuple[float, float, float, float]:
        """(S1, S2, S3, S4) for the PID output u and base step S0."""
        return allocate(u_m / self.turn_efficiency, base_step_m, self.max_step_m)


@dataclasses.dataclass
class TickRecord:
    """One tick's internals, for logging (tuples of floats; shapes noted)."""

    t_s: float
    yaw_error_deg: float               # nan in open loop
    u_m: float                         # PID output (nan in open loop)
    steps_m: tuple                     # (4,) S1..S4
    phases: tuple                      # (4,) leg phases at t + Ts
    feet_m: tuple                      # (4, 2) foot targets (x, y), leg frame
    actuator_targets_m: tuple          # (8,) IK displacements before limiting
    commanded_m: tuple                 # (8,) positions the limited rates reach at t + Ts
    amplitude_limited: int             # actuators clamped to the stroke this tick
    rate_limited: int                  # actuators clamped to the max rate this tick
    pid_saturated: bool


class LocomotionController:
    """Yaw-tracking locomotion controller; deterministic, time passed in, never a clock."""

    def __init__(self, config: ControllerConfig, leg):
        self.config = config
        self.leg = leg
        self.gait = Gait(config.gait, config.frequency_hz)
        self.trajectory = UnitTrajectory(config.trajectory, config.retraction_ratio,
                                         config.swing_fraction)
        self.allocation = TurnAllocation.of(config)
        self.pid = PID(config.kp_m_per_deg, config.ki_m_per_deg_s, config.kd_m_s_per_deg,
                       config.control_period_s, self.allocation.max_u_m)
        self.driving = DrivingSignals(leg, config.control_period_s, config.stroke_limit_m,
                                      config.max_rate_m_per_s)
        neutral = np.asarray(leg.neutral_foot_m, dtype=float)
        self._neutral_x = float(neutral[0])
        self._neutral_y = float(neutral[1])
        p = np.asarray(leg.actuators_from_foot(neutral[0], neutral[1]), dtype=float).reshape(2)
        self.neutral_actuators_m = tuple(p.tolist()) * 4
        self._commanded = list(self.neutral_actuators_m)
        self.last: TickRecord | None = None
        self._check_reach()
        self.reset()

    def _check_reach(self) -> None:
        """Refuse a config whose trajectory at |S| = Smax leaves the leg's reach (IK would raise
        mid-run); stroke excess is not refused here: the amplitude limit handles it."""
        c = self.config
        # a dense grid plus t1, tw, t2, tf exactly, where the path has its extremes
        phase = np.union1d(np.arange(256) / 256.0, swing_instants(c.swing_fraction))
        for step in (c.max_step_m, -c.max_step_m):
            dx, dy = foot_offset(phase, step, c.trajectory, c.lift_m, c.retraction_ratio,
                                 c.swing_fraction)
            try:
                self.leg.actuators_from_foot(self._neutral_x + dx, self._neutral_y + dy)
            except ValueError as error:
                raise ParameterError(
                    f"parameters 'max_step_m' = {c.max_step_m!r}, 'lift_m' = {c.lift_m!r}, "
                    f"'retraction_ratio' = {c.retraction_ratio!r} put the foot out of the leg's "
                    f"reach: {error}") from None

    def reset(self, t_s: float = 0.0, actuator_positions_m: Sequence[float] | None = None) -> None:
        """Clear the PID; take the actuators to be at `actuator_positions_m` (8,), or, if None,
        at the neutral pose (robot standing on its neutral feet, P = IK(neutral foot))."""
        self.pid.reset()
        self._commanded = self._positions(actuator_positions_m, self.neutral_actuators_m)
        self.t_s = float(t_s)
        self.last = None

    def update(self, t_s: float, yaw_rad: float, yaw_setpoint_rad: float,
               actuator_positions_m: Sequence[float] | None = None,
               base_step_m: float | None = None) -> np.ndarray:
        """Closed loop: yaw (rad, measured at t_s) and setpoint -> (8,) rates (m/s).

        `base_step_m` replaces S0 for this tick (path guidance slows down near the end).
        """
        error = yaw_error_deg(yaw_setpoint_rad, yaw_rad)
        u = self.pid.update(error)
        steps = self.allocation.steps(
            u, self.config.base_step_m if base_step_m is None else base_step_m)
        return self._drive(t_s, steps, actuator_positions_m, error, u, self.pid.saturated)

    def update_open_loop(self, t_s: float, left_step_m: float, right_step_m: float,
                         actuator_positions_m: Sequence[float] | None = None) -> np.ndarray:
        """Open loop: left (legs 3, 4) and right (legs 1, 2) step amplitudes -> (8,) rates."""
        steps = allocate_sides(left_step_m, right_step_m, self.config.max_step_m)
        return self._drive(t_s, steps, actuator_positions_m, math.nan, math.nan, False)

    def replace_config(self, config: ControllerConfig) -> None:
        """New gains, steps or limits between ticks (a parameter change), keeping the PID's
        integral and previous error and the commanded actuator positions."""
        error_sum, error_prev, first = self.pid.error_sum, self.pid.error_prev, self.pid._first
        commanded = list(self._commanded)
        self.__init__(config, self.leg)
        self.pid.error_sum, self.pid.error_prev, self.pid._first = error_sum, error_prev, first
        self._commanded = commanded

    def hold_neutral(self, t_s: float, actuator_positions_m: Sequence[float] | None = None
                     ) -> np.ndarray:
        """Rates that bring the actuators back to the neutral stance (rate-limited), then hold."""
        current = self._positions(actuator_positions_m, self._commanded)
        rates, commanded, n_amp, n_rate = self.driving.limit(self.neutral_actuators_m, current)
        self._commanded = commanded
        self.t_s = t_s
        return np.array(rates)

    def foot_targets(self, t_s: float, steps_m: Sequence[float]):
        """Leg-frame foot targets at time t_s for step amplitudes (4,): (phases, xs, ys)."""
        phases = self.gait.phases(t_s)
        shape = self.trajectory.shape
        lift = self.config.lift_m
        nx, ny = self._neutral_x, self._neutral_y
        xs = [0.0] * 4
        ys = [0.0] * 4
        cache: dict[float, tuple[float, float]] = {}
        for i in range(4):
            phase = phases[i]
            f = cache.get(phase)
            if f is None:  # legs of a gait pair share a phase: evaluate it once
                f = cache[phase] = shape(phase)
            xs[i] = nx + steps_m[i] * f[0]
            ys[i] = ny + lift * f[1]
        return phases, xs, ys

    def _drive(self, t_s, steps, actuator_positions_m, error, u, saturated) -> np.ndarray:
        phases, xs, ys = self.foot_targets(t_s + self.config.control_period_s, steps)
        targets = self.driving.actuator_targets(xs, ys)
        current = self._positions(actuator_positions_m, self._commanded)
        rates, commanded, n_amp, n_rate = self.driving.limit(targets, current)
        self._commanded = commanded
        self.t_s = t_s
        self.last = TickRecord(t_s, error, u, steps, phases, tuple(zip(xs, ys)), tuple(targets),
                               tuple(commanded), n_amp, n_rate, saturated)
        return np.array(rates)

    @staticmethod
    def _positions(positions, default) -> list[float]:
        if positions is None:
            return list(default)
        values = [float(p) for p in positions]
        if len(values) != 8:
            raise ValueError(f"actuator_positions_m must have 8 values, got {len(values)}")
        return values
