"""Why the paper's pace hops on our robot, and how much double support stops it (beyond the paper).

In pace one side's pair carries the robot while the other pair swings, for the swing time
sigma T (the paper's trajectories: T/2, no double support). The centre of mass, d (half the
track) beside that line and z above the ground, tips the body about it from rest with

    alpha = m g d / (I_xx + m (d^2 + z^2)),

and the swinging feet, 2 d from the line, fall delta = d alpha (sigma T)^2 in that time. They
touch down that much early, and the rest of their position-driven downstroke presses their legs
(vertical foot stiffness k each) in by up to delta. When the two pressed legs push with more than
the robot's weight, 2 k delta > m g, they throw the body up: the pace hops (the report's table
'How the robot stands'). The largest swing fraction that keeps 2 k delta <= m g is

    sigma* = sqrt(m g / (2 k d alpha)) / T,

with the rest of the cycle, (1/2 - sigma) T twice, on four feet (pliobot_control.trajectory's
swing_fraction). The bound is a sufficient rule of thumb, not a threshold: the simulator hops at
the paper's 1/2 and at 1.15 sigma*, and not at sigma* (test_pace). No clock, no pybullet import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pliobot_msgs_py.params import require_positive, require_range


@dataclass(frozen=True)
class PaceBody:
    """What the tipping needs of a robot, SI: from `from_simulator` or by hand."""

    mass_kg: float
    roll_inertia_kg_m2: float        # I_xx about the centre of mass
    half_track_m: float              # d: the feet's |y| from the centre of mass
    com_height_m: float              # z above the ground, standing
    leg_vertical_stiffness_n_per_m: float  # k at one foot
    gravity_m_s2: float              # g, the simulator's (no second copy of its value here)

    def __post_init__(self):
        for name in ("mass_kg", "half_track_m", "com_height_m", "leg_vertical_stiffness_n_per_m",
                     "gravity_m_s2"):
            require_positive(name, getattr(self, name))
        require_range("roll_inertia_kg_m2", self.roll_inertia_kg_m2, 0.0)


def tipping_acceleration_rad_s2(body: PaceBody) -> float:
    """alpha = m g d / (I_xx + m (d^2 + z^2)): the body's angular acceleration about one side's
    foot line, from rest, when the other side's feet leave the ground."""
    m, d, z = body.mass_kg, body.half_track_m, body.com_height_m
    return m * body.gravity_m_s2 * d / (body.roll_inertia_kg_m2 + m * (d * d + z * z))


def free_side_drop_m(body: PaceBody, support_time_s: float) -> float:
    """delta = d alpha t^2: how far the free side's feet (2 d from the line) fall in t."""
    t = require_positive("support_time_s", support_time_s)
    return body.half_track_m * tipping_acceleration_rad_s2(body) * t * t


def no_flight_swing_fraction(body: PaceBody, period_s: float) -> float:
    """sigma* = sqrt(m g / (2 k d alpha)) / T: the largest swing fraction whose early landing
    presses the two landing legs with no more than the weight (2 k delta(sigma* T) = m g)."""
    t_star = math.sqrt(body.mass_kg * body.gravity_m_s2
                       / (2.0 * body.leg_vertical_stiffness_n_per_m * body.half_track_m
                          * tipping_acceleration_rad_s2(body)))
    return t_star / require_positive("period_s", period_s)


def from_simulator(sim) -> PaceBody:
    """The PaceBody of a pliobot_sim.simulator.Simulator's robot, read at its reset pose (feet on
    the ground; the standing sag, ~0.2 mm of 10.4, is left out). Needs the compliant legs."""
    state = sim.reset()
    if sim.leg_foot_stiffness_n_per_m is None:
        raise ValueError("from_simulator: the robot has rigid legs (sim.leg_compliance: rigid); "
                         "the hop rule needs a leg stiffness")
    feet_y = [abs(float(y - state.position_m[1])) for y in state.foot_position_m[:, 1]]
    return PaceBody(mass_kg=sim.total_mass_kg,
                    roll_inertia_kg_m2=float(sim.robot.base_inertia_kg_m2[0]),
                    half_track_m=sum(feet_y) / len(feet_y),
                    com_height_m=float(state.position_m[2] - state.foot_position_m[:, 2].mean()),
                    leg_vertical_stiffness_n_per_m=float(sim.leg_foot_stiffness_n_per_m[1]),
                    gravity_m_s2=sim.config.leg_dynamics.gravity_m_per_s2)
