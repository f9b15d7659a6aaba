"""The paper's pace, first swing: the simulator against pliobot_sim.model.pace's closed form.

    swing = first_swing("rigid")          # the open-loop pace's first half cycle, per tick
    swing.landing, swing.roll_before_rad, swing.impulse_n_s, swing.model_impulse_n_s

The open-loop pace (S = 2 mm, the paper's quintic, 40 Hz) starts as every walking run does
(pliobot_control.lab.open_loop): the right pair (legs 1, 2) swings first while the left pair
stands. Measured per tick until the left pair lifts at T/2: the roll, the free feet's heights
and loads, the body's vertical and roll velocity; from them the landing tick, the roll on the
last tick before it and the free pair's landing impulse (from the body's momentum: J_B + J_A =
m dv_z + m g dt, J_B - J_A = -I_xx d(omega_x) / d, A the support pair). test_pace holds them
against the closed form; the report prints them (its pace paragraph).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for, simulator
from pliobot_control.lab.open_loop import START_S, roll_pitch
from pliobot_sim.model import pace

STEP_M = 2e-3
"""The open-loop runs' S (the paper's 0.2 cm)."""


@dataclasses.dataclass(frozen=True)
class FirstSwing:
    """One leg model's first pace swing: the simulator's ticks and the closed form's figures."""

    leg_model: str
    body: pace.PaceBody
    lift: pace.SwingLift
    landing: pace.Landing  # the closed form's (sliding stance feet)
    t_s: np.ndarray  # (n,) time after the gait's start, per tick
    roll_rad: np.ndarray  # (n,) > 0: the free (right) side down
    free_heights_m: np.ndarray  # (n, 2) the right feet's sole heights
    free_forces_n: np.ndarray  # (n, 2) their normal forces
    vertical_velocity_m_per_s: np.ndarray  # (n,)
    roll_rate_rad_s: np.ndarray  # (n,)

    @property
    def landed_at_s(self) -> float | None:
        """The first tick on which both free feet carry load again after leaving the ground."""
        off = np.nonzero(np.all(self.free_forces_n == 0.0, axis=1))[0]
        if not len(off):
            return None
        again = np.nonzero(np.all(self.free_forces_n[off[0] :] > 0.0, axis=1))[0]
        return float(self.t_s[off[0] + again[0]]) if len(again) else None

    @property
    def last_before(self) -> int:
        """Index of the last tick before the closed form's landing."""
        return int(np.nonzero(self.t_s < self.landing.time_s)[0][-1])

    @property
    def roll_before_rad(self) -> float:
        return float(self.roll_rad[self.last_before])

    def roll_closed_form_rad(self, feet: str) -> float:
        """alpha t^2 / 2 on the last tick before the landing."""
        t = float(self.t_s[self.last_before])
        return 0.5 * pace.tipping_acceleration_rad_s2(self.body, feet) * t * t

    @property
    def impulse_n_s(self) -> float:
        """The free pair's impulse from the last tick before the landing to the last before T/2."""
        a, b = self.last_before, len(self.t_s) - 1
        body = self.body
        heave = body.mass_kg * (
            self.vertical_velocity_m_per_s[b] - self.vertical_velocity_m_per_s[a]
        ) + body.weight_n * (self.t_s[b] - self.t_s[a])
        roll = (
            -body.roll_inertia_kg_m2
            * (self.roll_rate_rad_s[b] - self.roll_rate_rad_s[a])
            / body.half_track_m
        )
        return 0.5 * (heave + roll)

    @property
    def model_impulse_n_s(self) -> float:
        """`pace.landing_force`'s pair impulse over the same window."""
        times, force = pace.landing_force(self.body, self.lift, self.landing)
        return 2.0 * float(np.sum(force[times <= self.t_s[-1]]) * (times[1] - times[0]))

    @property
    def model_peak_force_n(self) -> float:
        return float(pace.landing_force(self.body, self.lift, self.landing)[1].max())


def first_swing(leg_model: str) -> FirstSwing:
    """The open-loop pace's first half cycle in `leg_model` ('piezo' or 'rigid'), per tick."""
    sim = simulator({"sim.leg_compliance": leg_model})
    try:
        body = pace.from_simulator(sim)
        state = sim.reset()
        config = ControllerConfig.from_config(gait="pace", trajectory="quintic")
        controller = controller_for(config, sim.config)
        _, xs, ys = controller.foot_targets(START_S, [STEP_M] * 4)
        state = sim.ramp_to(controller.driving.actuator_targets(xs, ys), START_S / 2, START_S / 2)
        controller.reset(state.time_s, state.actuator_position_m)
        half = 0.5 / config.frequency_hz
        ts = sim.config.control_period_s
        t0, rows = state.time_s, []
        for _ in range(int(math.floor(half / ts + 1e-9))):
            state = sim.step(
                controller.update_open_loop(state.time_s, STEP_M, STEP_M, state.actuator_position_m)
            )
            rows.append(
                (
                    state.time_s - t0,
                    roll_pitch(state.orientation_xyzw)[0],
                    state.foot_position_m[:2, 2].copy(),
                    state.foot_normal_force_n[:2].copy(),
                    float(state.linear_velocity_m_per_s[2]),
                    float(state.angular_velocity_rad_s[0]),
                )
            )
    finally:
        sim.close()
    lift = pace.SwingLift(
        pace.paper_lift(config.trajectory),
        config.lift_m,
        config.swing_fraction / config.frequency_hz,
    )
    columns = list(zip(*rows))
    return FirstSwing(
        leg_model,
        body,
        lift,
        pace.landing(body, lift),
        np.array(columns[0]),
        np.array(columns[1]),
        np.array(columns[2]),
        np.array(columns[3]),
        np.array(columns[4]),
        np.array(columns[5]),
    )
