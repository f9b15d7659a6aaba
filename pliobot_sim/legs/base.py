"""The interface every leg model implements; the simulator picks one at reset (`sim.leg_compliance`).

A leg model owns what lies between the commanded actuator displacements and the ground: the legs'
prescribed motion (legs.motion.LegMotion), the compliance between the body and the soles, and the
contact law at the soles' corners and the frame plate's corners (the paper's Eq. 31, normal force
and friction; docs/design.md section 4.4). Each tick the simulator calls

    start_tick(p_end, ts)       the legs' motion over the tick to the displacements p_end
    substeps(dt, count)         the tick's sub-steps: before each Bullet step, substep(dt, tau)
                                applies the ground's and the legs' wrench
    finish_tick()               after the last sub-step
    actuator_forces(p_cmd)      the actuator forces along that motion

and reads `motion.points` (the legs' points at the tick's end), `sole_rise_m`, `corner_forces()`
and `max_penetration_m` for the state (`feet_body_m()` and `foot_forces()` give the same per
foot).
A new model subclasses LegModel and is added to pliobot_sim.simulator.LEG_MODELS.
"""

from __future__ import annotations

import numpy as np

from pliobot_sim.bullet import pb
from pliobot_sim.config import SimConfig
from pliobot_sim.legs.motion import LegMotion
from pliobot_sim.model.body import leg_point_masses, sole_corners_m
from pliobot_sim.robot_build import RobotHandles


class LegModel:
    """Prescribed legs on one pybullet body; subclasses add compliance and contact."""

    foot_stiffness_n_per_m: tuple[float, float] | None = None   # (fore-aft, vertical) per foot; None: rigid
    foot_damping_n_s_per_m: tuple[float, float] | None = None
    motion_class = LegMotion                                    # the test oracle swaps in its Python form

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        self.config, self.robot, self.client = config, robot, client
        self.body_id = robot.body_id
        self.motion = self.motion_class(config.kinematics, robot.layout,
                                        leg_point_masses(robot.layout, config.leg_dynamics), robot.mounts_m,
                                        robot.hinge_stiffness)
        contact = config.contact
        self.sole_corners_m = sole_corners_m(contact.foot_length_m, contact.foot_width_m)  # (4, 3) from D
        self.sole_rise_m = np.zeros(4)        # each sole above its leg's commanded point (world vertical, m)
        self.max_penetration_m = 0.0          # the deepest sole corner in the ground during the last tick (m)
        self.actuator_work_j = 0.0            # the actuators' work on the ground since reset (J), energy audit

    def start_tick(self, p_end: np.ndarray, ts: float) -> None:
        self.max_penetration_m = 0.0
        self.motion.advance(p_end, ts)

    def substep(self, dt: float, tau: float) -> None:
        """Apply the sub-step's wrench on the body, `tau` s into the tick (pybullet clears it after each step)."""
        raise NotImplementedError

    def substeps(self, dt: float, count: int) -> None:
        """The tick's `count` sub-steps: `substep(dt, j dt)`, then one Bullet step, for each j."""
        step, cid = pb.stepSimulation, self.client._client
        for j in range(count):
            self.substep(dt, j * dt)
            step(physicsClientId=cid)

    def finish_tick(self) -> None:
        raise NotImplementedError

    def actuator_forces(self, p_cmd: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def foot_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Per foot, the normal force (4,) and the tangential force (4, 2), world, of the last sub-step."""
        raise NotImplementedError

    def corner_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """The 16 sole corners' normal force (16,) and tangential force (16, 2), world, of the
        last sub-step (foot-major: corners 4 i .. 4 i + 3 are foot i's)."""
        raise NotImplementedError

    def feet_body_m(self) -> np.ndarray:
        """(4, 3) the sole centres D the legs put at the tick's end (body frame)."""
        return self.motion.feet_body_m()
