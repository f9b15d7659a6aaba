"""Rigid legs (`sim.leg_compliance: rigid`): the paper's prescribed legs,
the contact the only compliance.

The soles follow the kinematics exactly (docs/design.md section 4.5, the paper's Adams
model). Each sub-step, at the 16 sole corners: the normal force of Eq. 31, its damping taken by
backward Euler over the rigid robot (stable at any sub-step, where the explicit form needs
c dt / m_eff < 2); tangentially a stick anchor (spring and damper) capped at mu_s Fn, sliding with
the paper's mu(|v|) Fn beyond (Eq. 31). The frame plate's corners get the normal law with kinetic
friction. All of it runs in legs/_rigid_kernel.substep_rigid; its numpy form, the production path
before the kernel, is test/sim/reference_legs.py's NumpyRigidLegs.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_msgs_py.compiled import entry_point, field
from pliobot_sim.config import SimConfig
from pliobot_sim.legs import _rigid_kernel as rk
from pliobot_sim.legs.base import IDENTITY_ORIENTATION, CompiledContactLegs, ground_constants
from pliobot_sim.robot_build import RobotHandles


class RigidLegs(CompiledContactLegs):
    """Prescribed rigid legs; the 16 sole corners' contact state in the kernel's record."""

    def record_fields(
        self, config: SimConfig, robot: RobotHandles
    ) -> list[tuple[str, type, tuple[int, ...]]]:
        f8 = np.float64
        return [
            ("prm", f8, (rk.R_SIZE,)),
            ("sx", f8, (4,)),
            ("sy", f8, (4,)),
            ("box", f8, (len(robot.frame_corners_m), 3)),
            ("anchor", f8, (16, 2)),
            ("flags", np.uint8, (16, 2)),
        ]

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        super().__init__(config, robot, client)
        rec = self.record
        self.prm = prm = field(rec, "prm")
        prm[: rk.GROUND_SIZE] = ground_constants(config)
        prm[rk.R_MASS], prm[rk.R_G] = robot.total_mass_kg, config.leg_dynamics.gravity_m_per_s2
        prm[rk.R_ISM : rk.R_ISM + 4] = (
            1.0 / math.sqrt(robot.total_mass_kg),
            *(1.0 / np.sqrt(robot.base_inertia_kg_m2)),
        )
        self.box = field(rec, "box")
        self.box[:] = robot.frame_corners_m
        self.anchor = field(rec, "anchor")  # per sole corner: the stick anchor (world xy)
        self.flags = field(rec, "flags")  # per sole corner: anchored, sliding (0 / 1)
        field(rec, "sx")[:], field(rec, "sy")[:] = (
            self.sole_corners_m[:, 0],
            self.sole_corners_m[:, 1],
        )
        zeros3 = (0.0, 0.0, 0.0)
        self.kernel = entry_point(
            rk.substep_record,
            zeros3,
            zeros3,
            zeros3,
            IDENTITY_ORIENTATION,
            0.0,
            1e-4,
            self.motion.record,
            rec,
        )
