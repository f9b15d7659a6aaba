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

The tick after the allocation is one compiled kernel (pliobot_control/_tick_kernel.py,
constants packed once per config): the gait phases, the trajectory (`trajectory.unit_shape`),
the foot targets, the leg's IK and the limits (`driving.limit_rates`); its values are those of
the plain oracle, test/control/reference_controller.py, to the last bit (test/control/
test_controller.py, test_tick_kernel.py). A foot point out of the leg's reach comes back as the
kernel's return code and is named by the leg's own `actuators_from_foot`, which raises the
ValueError. The yaw error, PID and allocation before it stay Python: the PID's gains and state
are public attributes that callers set between ticks. test/benchmarks/bench_controller.py times
the tick.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from pliobot_control import _tick_kernel as tk
from pliobot_control.allocation import allocate, allocate_sides, saturating_control_m
from pliobot_control.driving import DrivingSignals
from pliobot_control.gait import GAIT_OFFSETS, Gait
from pliobot_control.pid import PID, yaw_error_deg
from pliobot_control.trajectory import (
    KINDS,
    MAX_LANDING_FRACTION,
    UnitTrajectory,
    foot_offset,
    swing_instants,
)
from pliobot_msgs_py.compiled import entry_point
from pliobot_msgs_py.params import (
    ParameterError,
    config_files,
    declared_in,
    from_params,
    load,
    load_params,
    param,
    require_positive,
    require_range,
)
from pliobot_msgs_py.timing import TimingParams
from pliobot_sim.model import piezo

GAIN_PROFILES = ("straight", "steering")
"""Gain sets in config/controller.yaml: `controller` holds the paper's straight-line / square /
circle gains; `controller_gains_steering` the paper's multi-angle steering gains."""


@dataclasses.dataclass(frozen=True)
@declared_in("controller", "controller")
class ControllerConfig:
    """Controller parameters (config/controller.yaml, section `controller`); SI, unit in the name.

    Not parameters: the PID's anti-windup level (a property below), and what follows from the
    plant the controller drives (`PlantLimits`: the control period, the amplitude limit), which
    `LocomotionController` computes when it is built, checking `frequency_hz` against the period.
    """

    frequency_hz: float = param(
        "The gait frequency f: gait cycles per second, at most one cycle "
        "every two control periods.",
        0.0,
        low_open=True,
    )
    gait: str = param(
        "The gait: which legs swing together (pace: same side; trot: diagonal).",
        choices=tuple(GAIT_OFFSETS),
    )
    trajectory: str = param("The foot trajectory's blend (Eqs. 44-46).", choices=KINDS)
    base_step_m: float = param(
        "The base step S0 (Eq. 48): every leg's step at zero yaw error.", -0.01, 0.01
    )
    max_step_m: float = param(
        "The step limit Smax (Eq. 48): no leg's step exceeds it in size.", 0.0, 0.01, low_open=True
    )
    lift_m: float = param("The foot's lift height h in swing.", 0.0, 0.005)
    retraction_ratio: float = param(
        "The retraction S1 / S: how far the swing foot draws back first, per unit step.", 0.0, 1.0
    )
    swing_fraction: float = param(
        "The swing time tf / T: the share of the gait cycle a foot is in the air.",
        0.0,
        1.0,
        low_open=True,
        high_open=True,
    )
    landing_fraction: float = param(
        "The landing segment's share of the swing: the foot's last, slow descent "
        "(0: none, the paper's descent).",
        0.0,
        MAX_LANDING_FRACTION,
        high_open=True,
    )
    landing_height_ratio: float = param(
        "The height the landing segment starts from, as a share of the lift h.", 0.0, 1.0
    )
    start_phase: float = param(
        "The gait's phase at t = 0, added to every leg's (0: the paper's, pair one starts "
        "its swing).",
        0.0,
        1.0,
        high_open=True,
    )
    kp_m_per_deg: float = param("The yaw PID's proportional gain Kp (Eq. 47).", 0.0, 1.0)
    ki_m_per_deg_s: float = param("The yaw PID's integral gain Ki (Eq. 47).", 0.0, 1.0)
    kd_m_s_per_deg: float = param("The yaw PID's derivative gain Kd (Eq. 47).", 0.0, 1.0)
    rate_limit_m_per_s: float = param(
        "The largest actuator rate the controller commands.", 0.0, 10.0, low_open=True
    )
    stroke_fraction: float = param(
        "The share of the piezo's free stroke that the amplitude limit lets each actuator use.",
        0.0,
        1.0,
        low_open=True,
    )
    turn_efficiency: float = param(
        "The turn efficiency eta: Eq. 48 allocates u / eta, for a robot "
        "turning at eta of Eq. 39's yaw rate.",
        0.0,
        1.0,
        low_open=True,
    )

    def __post_init__(self):
        require_range("base_step_m", self.base_step_m, -self.max_step_m, self.max_step_m)

    @property
    def landing(self) -> dict:
        """The landing segment as the trajectory functions take it (keywords)."""
        return {
            "landing_fraction": self.landing_fraction,
            "landing_height_ratio": self.landing_height_ratio,
        }

    def make_gait(self) -> Gait:
        """The gait these parameters walk: which legs swing together, f and the start phase."""
        return Gait(self.gait, self.frequency_hz, self.start_phase)

    def make_trajectory(self) -> UnitTrajectory:
        """The foot trajectory's shape per unit step and lift (Eqs. 44-46 and the landing)."""
        return UnitTrajectory(
            self.trajectory, self.retraction_ratio, self.swing_fraction, **self.landing
        )

    @property
    def max_control_m(self) -> float:
        """The PID's output saturation u_max (anti-windup level): Smax + |S0|, beyond which
        neither side's clamped step changes (Eq. 48), so it follows the base step."""
        return saturating_control_m(self.base_step_m, self.max_step_m)

    def amplitude_limit_m(self, plant: PlantLimits) -> float:
        """|P| per actuator that the driving signals allow on `plant`: `stroke_fraction` of the
        plant's free stroke (its piezo's at the maximum field, pliobot_sim.model.piezo)."""
        return self.stroke_fraction * plant.free_stroke_m

    def check_frequency(self, control_period_s: float) -> None:
        """ParameterError naming `controller.frequency_hz` unless a gait cycle spans at least two
        control periods Ts (f <= 1 / (2 Ts))."""
        require_range(
            "controller.frequency_hz",
            self.frequency_hz,
            0.0,
            max_frequency_hz(control_period_s),
            low_open=True,
        )

    @classmethod
    def from_config(
        cls, paths: Iterable[Path | str] | None = None, gains: str = "straight", **overrides
    ) -> ControllerConfig:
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


def max_frequency_hz(control_period_s: float) -> float:
    """The highest gait frequency on a control period Ts: two ticks a cycle, 1 / (2 Ts)."""
    return 0.5 / control_period_s


@dataclasses.dataclass(frozen=True)
class PlantLimits:
    """What the controller takes from the plant it drives, the run's: the control period Ts (the
    tick the simulator steps by, `TimingParams`) and the actuators' free stroke (the run's piezo,
    pliobot_sim.model.piezo.free_stroke_m). Build it from the run's configs with `of`."""

    control_period_s: float
    free_stroke_m: float

    def __post_init__(self):
        require_positive("control_period_s", self.control_period_s)
        require_positive("free_stroke_m", self.free_stroke_m)

    @classmethod
    def of(cls, timing: TimingParams, piezo_params: piezo.PiezoParams) -> PlantLimits:
        """The limits of the plant whose timing and piezo are these (a run's SimConfig's)."""
        return cls(float(timing.control_period_s), float(piezo.free_stroke_m(piezo_params)))

    @classmethod
    def from_config(cls) -> PlantLimits:
        """The limits of the plant of config/timing.yaml and config/piezo.yaml as they are now."""
        return cls.of(load(TimingParams), load(piezo.PiezoParams))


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
    def of(cls, config: ControllerConfig) -> TurnAllocation:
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
    yaw_error_deg: float  # nan in open loop
    u_m: float  # PID output (nan in open loop)
    steps_m: tuple  # (4,) S1..S4
    phases: tuple  # (4,) leg phases at t + Ts
    feet_m: tuple  # (4, 2) foot targets (x, y), leg frame
    actuator_targets_m: tuple  # (8,) IK displacements before limiting
    commanded_m: tuple  # (8,) positions the limited rates reach at t + Ts
    amplitude_limited: int  # actuators clamped to the stroke this tick
    rate_limited: int  # actuators clamped to the max rate this tick
    pid_saturated: bool


class LocomotionController:
    """Yaw-tracking locomotion controller; deterministic, time passed in, never a clock."""

    def __init__(self, config: ControllerConfig, leg, plant: PlantLimits):
        """`config` the law's parameters, `leg` the legs' kinematics (LegKinematics), `plant` the
        limits of the plant driven (the run's control period and free stroke); ParameterError
        when `config.frequency_hz` is too high for the period or the trajectory leaves the reach."""
        config.check_frequency(plant.control_period_s)
        if leg.stroke_limit_m != plant.free_stroke_m:
            raise ParameterError(
                f"the legs' stroke limit {leg.stroke_limit_m!r} m is not the "
                f"plant's free stroke {plant.free_stroke_m!r} m: build both "
                "from the run's piezo"
            )
        self.config = config
        self.leg = leg
        self.plant = plant
        self.control_period_s = plant.control_period_s
        self.gait = config.make_gait()
        self.trajectory = config.make_trajectory()
        self.allocation = TurnAllocation.of(config)
        self.pid = PID(
            config.kp_m_per_deg,
            config.ki_m_per_deg_s,
            config.kd_m_s_per_deg,
            self.control_period_s,
            self.allocation.max_u_m,
        )
        self.driving = DrivingSignals(
            leg, self.control_period_s, config.amplitude_limit_m(plant), config.rate_limit_m_per_s
        )
        neutral = np.asarray(leg.neutral_foot_m, dtype=float)
        self._neutral_x = float(neutral[0])
        self._neutral_y = float(neutral[1])
        p = np.asarray(leg.actuators_from_foot(neutral[0], neutral[1]), dtype=float).reshape(2)
        self.neutral_actuators_m = tuple(p.tolist()) * 4
        self._commanded = list(self.neutral_actuators_m)
        self._record = None
        self._check_reach()
        self._constants = tk.pack(
            self.gait.frequency_hz,
            float(self.control_period_s),
            self.gait.offsets,
            self._neutral_x,
            self._neutral_y,
            float(config.lift_m),
            self.driving.amplitude_limit_m,
            self.driving.max_step_m,
            self.driving.inv_ts,
            self.trajectory.constants,
            leg.ik_constants(),
        )
        self._kernel = entry_point(
            tk.tick, 0.0, (0.0,) * 4, (0.0,) * 8, self._constants, np.empty(tk.OUT_SIZE)
        )
        self._feet = entry_point(
            tk.foot_points, 0.0, (0.0,) * 4, self._constants, np.empty(tk.OUT_SIZE)
        )
        self.reset()

    def _check_reach(self) -> None:
        """Refuse a config whose trajectory at |S| = Smax leaves the leg's reach (IK would raise
        mid-run); stroke excess is not refused here: the amplitude limit handles it."""
        c = self.config
        # a dense grid plus t1, tw, t2, tf exactly, where the path has its extremes
        instants = swing_instants(c.swing_fraction, c.landing_fraction)
        phase = np.union1d(np.arange(256) / 256.0, instants)
        for step in (c.max_step_m, -c.max_step_m):
            dx, dy = foot_offset(
                phase,
                step,
                c.trajectory,
                c.lift_m,
                c.retraction_ratio,
                c.swing_fraction,
                **c.landing,
            )
            try:
                self.leg.actuators_from_foot(self._neutral_x + dx, self._neutral_y + dy)
            except ValueError as error:
                raise ParameterError(
                    f"parameters 'max_step_m' = {c.max_step_m!r}, 'lift_m' = {c.lift_m!r}, "
                    f"'retraction_ratio' = {c.retraction_ratio!r} put the foot out of the leg's "
                    f"reach: {error}"
                ) from None

    def reset(self, t_s: float = 0.0, actuator_positions_m: Sequence[float] | None = None) -> None:
        """Clear the PID; take the actuators to be at `actuator_positions_m` (8,), or, if None,
        at the neutral pose (robot standing on its neutral feet, P = IK(neutral foot))."""
        self.pid.reset()
        self._commanded = self._positions(actuator_positions_m, self.neutral_actuators_m)
        self.t_s = float(t_s)
        self._record = None

    @property
    def last(self) -> TickRecord | None:
        """The last `update` / `update_open_loop` tick's internals (None after `reset`); built
        when asked for, from the values the tick kept."""
        record = self._record
        if record is None or record.__class__ is TickRecord:
            return record
        t_s, error, u, steps, out, n_amp, n_rate, saturated = record
        values = out.tolist()
        xs, ys = values[tk.O_XS : tk.O_XS + 4], values[tk.O_YS : tk.O_YS + 4]
        self._record = record = TickRecord(
            t_s,
            error,
            u,
            steps,
            tuple(values[tk.O_PHASES : tk.O_PHASES + 4]),
            tuple(zip(xs, ys)),
            tuple(values[tk.O_TARGETS : tk.O_TARGETS + 8]),
            tuple(values[tk.O_COMMANDED : tk.O_COMMANDED + 8]),
            n_amp,
            n_rate,
            saturated,
        )
        return record

    @last.setter
    def last(self, record: TickRecord | None) -> None:
        self._record = record

    def update(
        self,
        t_s: float,
        yaw_rad: float,
        yaw_setpoint_rad: float,
        actuator_positions_m: Sequence[float] | None = None,
        base_step_m: float | None = None,
    ) -> np.ndarray:
        """Closed loop: yaw (rad, measured at t_s) and setpoint -> (8,) rates (m/s).

        `base_step_m` replaces S0 for this tick (path guidance slows down near the end).
        """
        error = yaw_error_deg(yaw_setpoint_rad, yaw_rad)
        pid = self.pid
        u = pid.update(error)
        steps = self.allocation.steps(
            u, self.config.base_step_m if base_step_m is None else base_step_m
        )
        return self._drive(t_s, steps, actuator_positions_m, error, u, pid.saturated)

    def update_open_loop(
        self,
        t_s: float,
        left_step_m: float,
        right_step_m: float,
        actuator_positions_m: Sequence[float] | None = None,
    ) -> np.ndarray:
        """Open loop: left (legs 3, 4) and right (legs 1, 2) step amplitudes -> (8,) rates."""
        steps = allocate_sides(left_step_m, right_step_m, self.config.max_step_m)
        return self._drive(t_s, steps, actuator_positions_m, math.nan, math.nan, False)

    def replace_config(self, config: ControllerConfig) -> None:
        """New gains, steps or limits between ticks (a parameter change), keeping the PID's
        integral and previous error and the commanded actuator positions."""
        error_sum, error_prev, first = self.pid.error_sum, self.pid.error_prev, self.pid._first
        commanded = list(self._commanded)
        self.__init__(config, self.leg, self.plant)
        self.pid.error_sum, self.pid.error_prev, self.pid._first = error_sum, error_prev, first
        self._commanded = commanded

    def hold_neutral(
        self, t_s: float, actuator_positions_m: Sequence[float] | None = None
    ) -> np.ndarray:
        """Rates that bring the actuators back to the neutral stance (rate-limited), then hold."""
        current = self._positions(actuator_positions_m, self._commanded)
        rates, commanded, n_amp, n_rate = self.driving.limit(self.neutral_actuators_m, current)
        self._commanded = commanded
        self.t_s = t_s
        return np.array(rates)

    def foot_targets(self, t_s: float, steps_m: Sequence[float]):
        """Leg-frame foot targets at time t_s for step amplitudes (4,): (phases, xs, ys), the
        tick kernel's (`_tick_kernel.foot_points`)."""
        out = np.empty(tk.OUT_SIZE)
        self._feet(float(t_s), tuple(float(s) for s in steps_m), self._constants, out)
        values = out.tolist()
        return (
            tuple(values[tk.O_PHASES : tk.O_PHASES + 4]),
            values[tk.O_XS : tk.O_XS + 4],
            values[tk.O_YS : tk.O_YS + 4],
        )

    def _drive(self, t_s, steps, actuator_positions_m, error, u, saturated) -> np.ndarray:
        if actuator_positions_m is None:
            current = self._commanded
        else:
            current = self._positions(actuator_positions_m, None)
        out = np.empty(tk.OUT_SIZE)
        n_amp, n_rate = self._kernel(t_s, steps, tuple(current), self._constants, out)
        if n_amp < 0:
            self._out_of_reach(-1 - n_amp, out)
        self._commanded = out[tk.O_COMMANDED : tk.O_COMMANDED + 8].tolist()
        self.t_s = t_s
        self._record = (t_s, error, u, steps, out, n_amp, n_rate, saturated)
        return out[tk.O_RATES : tk.O_RATES + 8].copy()

    def _out_of_reach(self, leg_index: int, out: np.ndarray) -> None:
        """Raise the ValueError naming leg `leg_index`'s foot point, which the kernel found out
        of reach: the leg's own IK raises it."""
        x, y = float(out[tk.O_XS + leg_index]), float(out[tk.O_YS + leg_index])
        self.leg.actuators_from_foot(x, y)
        raise ValueError(
            f"foot point (x, y) = ({x!r}, {y!r}) m of leg {leg_index + 1} is out "
            f"of the tick kernel's reach"
        )

    @staticmethod
    def _positions(positions, default) -> list[float]:
        if positions is None:
            return list(default)
        if (
            positions.__class__ is np.ndarray
            and positions.dtype.kind == "f"
            and positions.ndim == 1
        ):
            values = positions.tolist()  # the same floats as float(p) for each p, at once
        else:
            values = [float(p) for p in positions]
        if len(values) != 8:
            raise ValueError(f"actuator_positions_m must have 8 values, got {len(values)}")
        return values
