"""Rigid legs (`sim.leg_compliance: rigid`): the paper's prescribed legs, the contact the only compliance.

The soles follow the kinematics exactly (docs/design.md section 4.5, the paper's Adams
model). Each sub-step, at the 16 sole corners: the normal force of Eq. 31, its damping taken by
backward Euler over the rigid robot (`implicit_normal_velocity`: stable at any sub-step, where the
explicit form needs c dt / m_eff < 2); tangentially a stick anchor (spring and damper) capped at
mu_s Fn, sliding with the paper's mu(|v|) Fn beyond (Eq. 31). The frame plate's corners get the
normal law with kinetic friction. Vectorised numpy over the corners; docs/model.md says why this
model is not compiled like the compliant one.
"""

from __future__ import annotations

import math

import numpy as np
from pliobot_sim.bullet import pb

from pliobot_sim.config import SimConfig
from pliobot_sim.legs.base import LegModel
from pliobot_sim.model import contact as contact_law
from pliobot_sim.robot_build import RobotHandles


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ~5x more for small n)."""
    ax, ay, az = a[:, 0], a[:, 1], a[:, 2]
    bx, by, bz = b[:, 0], b[:, 1], b[:, 2]
    return np.column_stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx))


class RigidLegs(LegModel):
    """Prescribed rigid legs; the 16 sole corners' contact state in numpy arrays."""

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        super().__init__(config, robot, client)
        self._sx = np.tile(self.sole_corners_m[:, 0], 4)    # (16,) corner offsets in the sole
        self._sy = np.tile(self.sole_corners_m[:, 1], 4)
        self._anchor = np.zeros((16, 2))
        self._anchored = np.zeros(16, dtype=bool)
        self._sliding = np.zeros(16, dtype=bool)
        self._u = np.empty((16, 4))
        mass = robot.total_mass_kg
        self._inv_sqrt_m = np.array([1.0 / math.sqrt(mass), *(1.0 / np.sqrt(robot.base_inertia_kg_m2))])
        self._eye4 = np.eye(4)
        self._rot = np.eye(3)
        self._fn = np.zeros(16)
        self._ft = np.zeros((16, 2))
        self._foot_force_w = np.zeros((4, 3))
        self._foot_moment_w = np.zeros((4, 3))

    def start_tick(self, p_end: np.ndarray, ts: float) -> None:
        super().start_tick(p_end, ts)
        ft, lw = self.motion.feet_tick, self.motion.leg_wrench
        self._foot_d0, self._foot_dd = ft[:, 0:3].copy(), ft[:, 3:6].copy()
        self._phi0, self._dphi = ft[:, 6].copy(), ft[:, 7].copy()
        self._leg_force_b, self._leg_moment_b = lw[0:3].copy(), lw[3:6].copy()

    def substep(self, dt: float, tau: float) -> None:
        """Corners from the base state and the prescribed feet (tau s into the tick); the summed
        wrench of the 16 corners, the frame's corners and the legs' reaction on the centre of mass."""
        cl, bid = self.client, self.body_id
        pos, orn = cl.getBasePositionAndOrientation(bid)
        lin, ang = cl.getBaseVelocity(bid)
        rot = np.array(cl.getMatrixFromQuaternion(orn)).reshape(3, 3)
        phi = np.repeat(self._phi0 + self._dphi * tau, 4)
        dphi = np.repeat(self._dphi, 4)
        cos, sin, sx = np.cos(phi), np.sin(phi), self._sx
        # The sole turns with the lower leg about the hinge axis (-y): x -> x cos(phi) + z sin(phi).
        rel_b = np.column_stack((sx * cos, self._sy, sx * sin))
        rel_rate_b = np.column_stack((-sx * sin * dphi, np.zeros(16), sx * cos * dphi))
        corner_b = np.repeat(self._foot_d0 + self._foot_dd * tau, 4, axis=0) + rel_b
        arm = corner_b @ rot.T                                                     # base COM -> corner, world
        corners = arm + pos
        vel = (np.asarray(lin) + cross_rows(np.broadcast_to(ang, (16, 3)), arm)
               + (np.repeat(self._foot_dd, 4, axis=0) + rel_rate_b) @ rot.T)
        force = self._corner_forces(corners, vel, arm, rot, dt)
        total = rot @ self._leg_force_b
        moment = rot @ self._leg_moment_b
        box = self.robot.frame_corners_m @ rot.T                                  # frame plate corners
        low = box[:, 2] + pos[2] < 0.0
        if low.any():  # a tipped robot rests on its frame: Eq. 31, kinetic friction
            cp = self.config.contact
            arm_b = box[low]
            v_b = np.asarray(lin) + cross_rows(np.broadcast_to(ang, arm_b.shape), arm_b)
            depth = -(arm_b[:, 2] + pos[2])
            x = np.minimum(depth / cp.damping_depth_m, 1.0)
            c = cp.corner_fraction * cp.damping_max_n_s_per_m * x * x * (3.0 - 2.0 * x)
            c = np.minimum(c, self.robot.total_mass_kg / (8.0 * dt))  # implicit-Euler bound
            fn_b = np.maximum(cp.corner_fraction * cp.stiffness_si * depth ** cp.force_exponent - c * v_b[:, 2], 0.0)
            speed = np.sqrt(v_b[:, 0] ** 2 + v_b[:, 1] ** 2)
            mu = contact_law.friction_coefficient(speed, cp)
            scale = mu * fn_b / np.maximum(speed, 1e-12)
            f_b = np.column_stack((-scale * v_b[:, 0], -scale * v_b[:, 1], fn_b))
            total = total + f_b.sum(axis=0)
            moment = moment + cross_rows(arm_b, f_b).sum(axis=0)
        if force is not None:
            total = total + force.sum(axis=0)
            moment = moment + cross_rows(arm, force).sum(axis=0)
            self._foot_force_w = force.reshape(4, 4, 3).sum(axis=1)
            self._foot_moment_w = cross_rows(rel_b @ rot.T, force).reshape(4, 4, 3).sum(axis=1)
        else:
            self._foot_force_w[:] = 0.0
            self._foot_moment_w[:] = 0.0
        self._rot = rot
        world = pb.WORLD_FRAME
        cl.applyExternalForce(bid, -1, total.tolist(), pos, world)
        cl.applyExternalTorque(bid, -1, moment.tolist(), world)

    def _corner_forces(self, corners, vel, arm, rot, dt: float):
        """Corner forces (16, 3), world, of Eq. 31 (normal) and the stick anchor / mu(|v|) law
        (tangential), or None if no corner touches; updates the anchors and the penetration."""
        cp, s = self.config.contact, self.config.sim
        depth = -corners[:, 2]
        touching = depth > 0.0
        if not touching.any():
            self._anchored[:] = False
            self._fn = np.zeros(16)
            self._ft = np.zeros((16, 2))
            return None
        frac = cp.corner_fraction
        dpos = np.maximum(depth, 0.0)
        spring = frac * cp.stiffness_si * dpos ** cp.force_exponent                 # Eq. 31, k delta^e
        c = frac * contact_law.step(dpos, 0.0, 0.0, cp.damping_depth_m, cp.damping_max_n_s_per_m)
        vz = self.implicit_normal_velocity(arm, rot, vel[:, 2], spring, c, dt)
        fn = np.maximum(spring - c * vz, 0.0) * touching                            # ddelta/dt = -vz
        pen = float(depth.max())
        if pen > self.max_penetration_m:
            self.max_penetration_m = pen
        on = fn > 0.0
        new = on & ~self._anchored
        self._anchor[new] = corners[new, :2]
        self._sliding[new] = False
        self._anchored = on
        ft = np.zeros((16, 2))
        idx = np.nonzero(on)[0]
        stick_k = s.stick_stiffness_n_per_m
        if idx.size:
            xy, vxy = corners[idx, :2], vel[idx, :2]
            tang = -stick_k * (xy - self._anchor[idx]) - s.stick_damping_n_s_per_m * vxy
            cap = cp.static_friction * fn[idx]
            mag = np.sqrt(np.einsum("ij,ij->i", tang, tang))
            # a sliding corner keeps sliding (the paper's mu(|v|)) until |v| < vt
            keep = self._sliding[idx] & (np.sqrt(np.einsum("ij,ij->i", vxy, vxy)) >= cp.friction_velocity_m_per_s)
            slide = (mag > cap) | keep
            self._sliding[:] = False
            self._sliding[idx] = slide
            if slide.any():
                speed = np.sqrt(np.einsum("ij,ij->i", vxy[slide], vxy[slide]))
                mu = np.maximum(contact_law.friction_coefficient(speed, cp), cp.kinetic_friction)
                direction = np.where(speed[:, None] > 0.0, -vxy[slide] / np.maximum(speed, 1e-300)[:, None],
                                     tang[slide] / mag[slide, None])
                f_slide = (mu * fn[idx][slide])[:, None] * direction
                tang[slide] = f_slide
                self._anchor[idx[slide]] = xy[slide] + f_slide / stick_k
            ft[idx] = tang
        self._fn = fn
        self._ft = ft
        return np.column_stack((ft, fn))

    def implicit_normal_velocity(self, arm, rot, vz, spring, c, dt):
        """Corner normal velocities v+ at the end of the sub-step with the damping taken implicitly.

        The vertical velocities of the rigid robot respond to vertical corner forces f through
        A = U U^T, U_i = [1/sqrt(m), (R^T (r_i x z)) / sqrt(I)] (m total mass, I the base's principal
        moments, r_i from the centre of mass). Backward Euler on the damping, f = spring - C v+,
        gives (1 + dt A C) v+ = v + dt (A spring - g), solved with the push-through identity through
        a 4 x 4 system: as C dt grows every damped mode is stopped in one sub-step, never reversed.
        """
        u = self._u
        u[:, 0] = self._inv_sqrt_m[0]
        ang = np.column_stack((arm[:, 1], -arm[:, 0], np.zeros(16)))  # r x z
        u[:, 1:] = (ang @ rot) * self._inv_sqrt_m[1:]
        b = vz + dt * (u @ (u.T @ spring) - self.config.leg_dynamics.gravity_m_per_s2)
        cu = c[:, None] * u
        y = np.linalg.solve(self._eye4 + dt * (u.T @ cu), cu.T @ b)
        return b - dt * (u @ y)

    def finish_tick(self) -> None:
        pass

    def actuator_forces(self, p_cmd: np.ndarray) -> np.ndarray:
        wrench = np.hstack((self._foot_force_w, self._foot_moment_w))
        return self.motion.actuator_forces(tuple(self._rot.ravel().tolist()),
                                           self.config.leg_dynamics.gravity_m_per_s2, wrench, p_cmd)

    def corner_forces(self) -> tuple[np.ndarray, np.ndarray]:
        return self._fn, self._ft

    def foot_forces(self) -> tuple[np.ndarray, np.ndarray]:
        return self._fn.reshape(4, 4).sum(axis=1), self._ft.reshape(4, 4, 2).sum(axis=1)
