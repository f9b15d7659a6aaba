"""Piezo-compliant legs (`sim.leg_compliance: piezo`, the default): each foot massless on its leg.

Every sole sits on its leg's stiffness through the piezo's series spring,
leg_dynamics.foot_stiffness('piezo') at the neutral pose (vertical k_z, fore-aft k_x), with a
Kelvin-Voigt damper in parallel, c = 2 zeta sqrt(k M / n) (`sim.leg_damping_ratio` zeta,
`sim.leg_damping_stance_feet` n). Each sub-step, per sole: the rise e above the leg's commanded
point solves k_z e + c_z de/dt = sum of the four corners' Eq. 31 normal forces (backward Euler,
bracketed Newton); per corner, the massless sole sits between the leg's fore-aft spring and the
ground's stick spring and damper, capped at mu_s Fn, sliding with the paper's mu(|v|) Fn beyond
(Eq. 31). The frame plate's corners get the normal law with kinetic friction. All of it runs in
legs/_contact_kernel.substep_compliant; docs/model.md gives the reasoning and its checks.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_msgs_py.compiled import entry_point, field
from pliobot_sim.config import SimConfig
from pliobot_sim.legs import _contact_kernel as kn
from pliobot_sim.legs.base import IDENTITY_ORIENTATION, CompiledContactLegs, ground_constants
from pliobot_sim.model import hinge as hinge_model
from pliobot_sim.model import piezo as piezo_model
from pliobot_sim.model.leg_dynamics import LegDynamics
from pliobot_sim.robot_build import RobotHandles


def leg_foot_stiffness_n_per_m(config: SimConfig) -> tuple[float, float]:
    """(k_x, k_z): the foot's fore-aft and vertical stiffness on its leg and piezo, the inverse of
    the diagonal of leg_dynamics' compliance at the neutral pose."""
    c = config
    ld = LegDynamics(
        c.kinematics,
        c.leg_dynamics,
        hinge_model.hinge_stiffnesses_nm_per_rad(c.hinges),
        piezo_model.mass_kg(c.piezo),
        piezo_model.series_stiffness_n_per_m(c.piezo),
    )
    compliance = np.linalg.inv(ld.foot_stiffness("piezo"))
    return 1.0 / compliance[0, 0], 1.0 / compliance[1, 1]


class CompliantLegs(CompiledContactLegs):
    """The default leg model; its state lives in the kernel's record (legs/_contact_kernel.py)."""

    def record_fields(
        self, config: SimConfig, robot: RobotHandles
    ) -> list[tuple[str, type, tuple[int, ...]]]:
        f8, u1 = np.float64, np.uint8
        return [
            ("prm", f8, (kn.P_SIZE,)),
            ("box", f8, (len(robot.frame_corners_m), 3)),
            ("corner", f8, (16, 7)),
            ("flags", u1, (16, 2)),
            *kn.SCRATCH_FIELDS,
        ]

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        super().__init__(config, robot, client)
        s, cp = config.sim, config.contact
        k_x, k_z = leg_foot_stiffness_n_per_m(config)
        self.foot_stiffness_n_per_m = (k_x, k_z)
        m_eff = robot.total_mass_kg / s.leg_damping_stance_feet
        self.foot_damping_n_s_per_m = tuple(
            2.0 * s.leg_damping_ratio * math.sqrt(k * m_eff) for k in (k_x, k_z)
        )
        c_x, c_z = self.foot_damping_n_s_per_m
        rec = self.record
        self.prm = prm = field(rec, "prm")
        prm[: kn.GROUND_SIZE] = ground_constants(config)
        # the leg's tangential stiffness per corner: the fore-aft one (the lateral one is not
        # modelled, assumed the same); no corner of a sole reaches below its centre D by more than
        # the half-diagonal
        for i, v in (
            (kn.P_KX, k_x / 4.0),
            (kn.P_CX, c_x / 4.0),
            (kn.P_KZ, k_z),
            (kn.P_CZ, c_z),
            (kn.P_REACH, math.hypot(cp.foot_length_m / 2, cp.foot_width_m / 2)),
            (kn.P_MASS, robot.total_mass_kg),
        ):
            prm[i] = v
        prm[kn.P_SX : kn.P_SX + 4] = self.sole_corners_m[:, 0]
        prm[kn.P_SY : kn.P_SY + 4] = self.sole_corners_m[:, 1]
        self.box = field(rec, "box")
        self.box[:] = robot.frame_corners_m
        self.corner = field(
            rec, "corner"
        )  # per sole corner: anchor xy, sole xy, leg deflection xy, slip speed
        self.flags = field(rec, "flags")  # per sole corner: anchored, sliding (0 / 1)
        self.foot_e = self.sole_rise_m  # the soles' rise e: the kernel updates it in place
        zeros3 = (0.0, 0.0, 0.0)
        self.kernel = entry_point(
            kn.substep_record,
            zeros3,
            zeros3,
            zeros3,
            IDENTITY_ORIENTATION,
            0.0,
            1e-4,
            self.motion.record,
            rec,
        )
