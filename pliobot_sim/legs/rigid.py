"""Rigid legs (`sim.leg_compliance: rigid`): the paper's prescribed legs, the contact the only compliance.

The soles follow the kinematics exactly (docs/design.md section 4.5, the paper's Adams
model). Each sub-step, at the 16 sole corners: the normal force of Eq. 31, its damping taken by
backward Euler over the rigid robot (stable at any sub-step, where the explicit form needs
c dt / m_eff < 2); tangentially a stick anchor (spring and damper) capped at mu_s Fn, sliding with
the paper's mu(|v|) Fn beyond (Eq. 31). The frame plate's corners get the normal law with kinetic
friction. All of it runs in legs/_rigid_kernel.substep_rigid; its numpy form, the production path
until 2026-12-17, is test/sim/reference_legs.py's NumpyRigidLegs.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_sim.model.compiled import entry_point
from pliobot_sim.config import SimConfig
from pliobot_sim.legs import _rigid_kernel as rk
from pliobot_sim.legs.base import IDENTITY_ORIENTATION, CompiledContactLegs, ground_constants
from pliobot_sim.robot_build import RobotHandles


class RigidLegs(CompiledContactLegs):
    """Prescribed rigid legs; the 16 sole corners' contact state in the kernel's arrays."""

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        super().__init__(config, robot, client)
        prm = np.zeros(rk.R_SIZE)
        prm[:rk.GROUND_SIZE] = ground_constants(config)
        prm[rk.R_MASS], prm[rk.R_G] = robot.total_mass_kg, config.leg_dynamics.gravity_m_per_s2
        prm[rk.R_ISM:rk.R_ISM + 4] = (1.0 / math.sqrt(robot.total_mass_kg),
                                      *(1.0 / np.sqrt(robot.base_inertia_kg_m2)))
        self.prm = prm
        self.box = np.array(robot.frame_corners_m)
        self.anchor = np.zeros((16, 2))               # per sole corner: the stick anchor (world xy)
        self.flags = np.zeros((16, 2), dtype=bool)    # anchored, sliding
        sx, sy = np.array(self.sole_corners_m[:, 0]), np.array(self.sole_corners_m[:, 1])
        self.kernel_arrays = (prm, sx, sy, self.motion.feet_tick, self.motion.leg_wrench, self.box, self.anchor,
                              self.flags, self.corner_fn, self.corner_ft, self.foot_wrench)
        zeros3 = (0.0, 0.0, 0.0)
        self.kernel = entry_point(rk.substep_rigid, zeros3, zeros3, zeros3, IDENTITY_ORIENTATION, 0.0, 1e-4,
                                  *self.kernel_arrays, 0.0)
