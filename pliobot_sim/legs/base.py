"""The interface every leg model implements; the simulator picks one at reset
(`sim.leg_compliance`).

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
foot). For a `CompiledContactLegs` that overrides none of them the simulator runs the same steps
fused, the tick's start and its end each one compiled call over the models' records
(`CompiledContactLegs.fused_records`, docs/decisions.md#fused-sim-tick).
A new model subclasses LegModel and is added to pliobot_sim.simulator.LEG_MODELS.
"""

from __future__ import annotations

import numpy as np

from pliobot_msgs_py.compiled import RecordScalar, field, record
from pliobot_sim.bullet import pb
from pliobot_sim.config import SimConfig
from pliobot_sim.legs.motion import LegMotion
from pliobot_sim.model.body import leg_point_masses, sole_corners_m
from pliobot_sim.robot_build import RobotHandles


class LegModel:
    """Prescribed legs on one pybullet body; subclasses add compliance and contact."""

    foot_stiffness_n_per_m: tuple[float, float] | None = (
        None  # (fore-aft, vertical) per foot; None: rigid
    )
    foot_damping_n_s_per_m: tuple[float, float] | None = None
    motion_class = LegMotion  # the test oracle swaps in its Python form

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        self.config, self.robot, self.client = config, robot, client
        self.body_id = robot.body_id
        self.motion = self.motion_class(
            config.kinematics,
            robot.layout,
            leg_point_masses(robot.layout, config.leg_dynamics),
            robot.mounts_m,
            robot.hinge_stiffness,
        )
        contact = config.contact
        self.sole_corners_m = sole_corners_m(
            contact.foot_length_m, contact.foot_width_m
        )  # (4, 3) from D
        self.sole_rise_m = np.zeros(
            4
        )  # each sole above its leg's commanded point (world vertical, m)
        self.max_penetration_m = (
            0.0  # the deepest sole corner in the ground during the last tick (m)
        )
        self.actuator_work_j = (
            0.0  # the actuators' work on the ground since reset (J), energy audit
        )

    def start_tick(self, p_end: np.ndarray, ts: float) -> None:
        self.max_penetration_m = 0.0
        self.motion.advance(p_end, ts)

    def substep(self, dt: float, tau: float) -> None:
        """Apply the sub-step's wrench on the body, `tau` s into the tick
        (pybullet clears it after each step)."""
        raise NotImplementedError

    def substeps(self, dt: float, count: int, base=None) -> None:
        """The tick's `count` sub-steps: `substep(dt, j dt)`, then one Bullet step, for each j.
        `base`, if given, is pybullet's base state now (pos, orn, lin, ang), already read: a model
        may use it for the first sub-step instead of reading it again."""
        step, cid = pb.stepSimulation, self.client._client
        for j in range(count):
            self.substep(dt, j * dt)
            step(physicsClientId=cid)

    def finish_tick(self) -> None:
        raise NotImplementedError

    def actuator_forces(self, p_cmd: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def foot_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Per foot, the normal force (4,) and the tangential force (4, 2), world, of the last
        sub-step."""
        raise NotImplementedError

    def corner_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """The 16 sole corners' normal force (16,) and tangential force (16, 2), world, of the
        last sub-step (foot-major: corners 4 i .. 4 i + 3 are foot i's)."""
        raise NotImplementedError

    def feet_body_m(self) -> np.ndarray:
        """(4, 3) the sole centres D the legs put at the tick's end (body frame)."""
        return self.motion.feet_body_m()


IDENTITY_ORIENTATION = (0.0, 0.0, 0.0, 1.0)


def ground_constants(config: SimConfig) -> tuple[float, ...]:
    """The ground's constants both contact kernels read as prm[0:GROUND_SIZE]
    (legs/_contact_kernel's P_KF .. P_CS): per-corner Eq. 31 stiffness, exponent, damping depth and
    per-corner damping, mu_s, mu_k, the stiction and transition velocities, the stick anchor's
    spring and damper."""
    s, cp = config.sim, config.contact
    return (
        cp.corner_fraction * cp.stiffness_si,
        cp.force_exponent,
        cp.damping_depth_m,
        cp.corner_fraction * cp.damping_max_n_s_per_m,
        cp.static_friction,
        cp.kinetic_friction,
        cp.stiction_velocity_m_per_s,
        cp.friction_velocity_m_per_s,
        s.stick_stiffness_n_per_m,
        s.stick_damping_n_s_per_m,
    )


class CompiledContactLegs(LegModel):
    """A leg model whose contact sub-step is one compiled kernel, called as

        kernel(pos, lin, ang, orn, tau, dt, motion.record, record) -> ((fx, fy, fz), (mx, my, mz))

    (the base's state from pybullet, its rotation computed in the kernel; the legs' motion and this
    model's constants and state as two records, pliobot_msgs_py.compiled; the wrench on the
    base's centre of mass and the moment about it, world, as pybullet takes them). The record's
    common fields are the corner forces `corner_fn` (16,), `corner_ft` (16, 2) and the per-foot
    wrench about D `foot_wrench` (4, 6), world; the soles' rise `sole_rise` (4,); the deepest sole
    corner this tick `pen`, the most Newton iterations a sole took since reset `newton` and the
    actuators' work on the ground since reset `work` (J), which the kernel keeps and
    `max_penetration_m`, `newton_iterations_max`, `actuator_work_j` read. A subclass names its own
    fields (`record_fields`), fills their views and sets `self.kernel`
    (pliobot_msgs_py.compiled.entry_point).

    The simulator runs such a model's tick fused (`fused_records`): its start, the legs' motion,
    and its end, the actuator forces and the state, each one compiled call. A subclass that
    overrides a per-tick method (TICK_METHODS) or moves its legs by another LegMotion is run
    method by method instead, as any LegModel is."""

    TICK_METHODS = (
        "start_tick",
        "substep",
        "substeps",
        "finish_tick",
        "actuator_forces",
        "corner_forces",
    )

    def __init__(self, config: SimConfig, robot: RobotHandles, client):
        f8 = np.float64
        self.record = rec = record(
            [
                ("corner_fn", f8, (16,)),
                ("corner_ft", f8, (16, 2)),
                ("foot_wrench", f8, (4, 6)),
                ("sole_rise", f8, (4,)),
                ("pen", f8, ()),
                ("work", f8, ()),
                ("newton", np.int64, ()),
                *self.record_fields(config, robot),
            ]
        )
        self._sole_rise = field(rec, "sole_rise")
        super().__init__(config, robot, client)
        self.corner_fn = field(rec, "corner_fn")
        self.corner_ft = field(rec, "corner_ft")
        self.foot_wrench = field(rec, "foot_wrench")  # per foot force, moment about D (world)
        self.kernel = None
        self.substep_orientation = (
            IDENTITY_ORIENTATION  # the last sub-step's (x, y, z, w): actuator forces
        )
        self._cid = client._client
        self._gravity_m_s2 = config.leg_dynamics.gravity_m_per_s2

    def record_fields(
        self, config: SimConfig, robot: RobotHandles
    ) -> list[tuple[str, type, tuple[int, ...]]]:
        """The subclass kernel's own fields of `record` (name, numpy type, shape)."""
        return []

    def fused_records(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(motion.record, record) for the simulator's fused tick, or None if this model's tick
        must go method by method (a subclass overrides one of TICK_METHODS, or its motion is not
        LegMotion itself: the test oracles)."""
        cls = type(self)
        if type(self.motion) is not LegMotion or any(
            getattr(cls, name) is not getattr(CompiledContactLegs, name)
            for name in self.TICK_METHODS
        ):
            return None
        return self.motion.record, self.record

    @property
    def sole_rise_m(self) -> np.ndarray:
        """Each sole above its leg's commanded point (world vertical, m): the record's view."""
        return self._sole_rise

    @sole_rise_m.setter
    def sole_rise_m(self, value) -> None:
        self._sole_rise[:] = value

    max_penetration_m = RecordScalar(
        "pen", float, "The deepest sole corner in the ground this tick (m)."
    )
    actuator_work_j = RecordScalar(
        "work", float, "The actuators' work on the ground since reset (J)."
    )
    newton_iterations_max = RecordScalar(
        "newton", int, "The most Newton iterations any sole's force balance has taken since reset."
    )

    def substep(self, dt: float, tau: float) -> None:
        cid, bid = self._cid, self.body_id
        pos, orn = pb.getBasePositionAndOrientation(bid, cid)
        lin, ang = pb.getBaseVelocity(bid, cid)
        force, torque = self.kernel(pos, lin, ang, orn, tau, dt, self.motion.record, self.record)
        self.substep_orientation = orn
        pb.applyExternalForce(bid, -1, force, pos, pb.WORLD_FRAME, cid)
        pb.applyExternalTorque(bid, -1, torque, pb.WORLD_FRAME, cid)

    def substeps(self, dt: float, count: int, base=None) -> None:
        """The tick's `count` sub-steps as `substep` then a Bullet step each, in one loop with
        the calls bound once and pybullet's arguments positional (parsed faster than keywords),
        the first sub-step on `base` (pybullet's base state as the simulator last read it) if given:
        per sub-step, Python does the five pybullet calls (read the pose and the velocity,
        apply the force and the torque, step) and the kernel's."""
        cid, bid = self._cid, self.body_id
        get_pose, get_velocity = pb.getBasePositionAndOrientation, pb.getBaseVelocity
        step = pb.stepSimulation
        apply_force, apply_torque, world = (
            pb.applyExternalForce,
            pb.applyExternalTorque,
            pb.WORLD_FRAME,
        )
        kernel, motion, rec = self.kernel, self.motion.record, self.record
        if base is None:
            pos, orn = get_pose(bid, cid)
            lin, ang = get_velocity(bid, cid)
        else:
            pos, orn, lin, ang = base
        for j in range(count):
            if j:
                pos, orn = get_pose(bid, cid)
                lin, ang = get_velocity(bid, cid)
            force, torque = kernel(pos, lin, ang, orn, j * dt, dt, motion, rec)
            apply_force(bid, -1, force, pos, world, cid)
            apply_torque(bid, -1, torque, world, cid)
            step(cid)
        self.substep_orientation = orn

    def finish_tick(self) -> None:
        pass

    def actuator_forces(self, p_cmd: np.ndarray) -> np.ndarray:
        return self.motion.actuator_forces(
            self.substep_orientation, self._gravity_m_s2, self.foot_wrench, p_cmd
        )

    def corner_forces(self) -> tuple[np.ndarray, np.ndarray]:
        return self.corner_fn, self.corner_ft

    def foot_forces(self) -> tuple[np.ndarray, np.ndarray]:
        fn, ft = self.corner_fn.tolist(), self.corner_ft.ravel().tolist()
        return (
            np.array([fn[k] + fn[k + 1] + fn[k + 2] + fn[k + 3] for k in range(0, 16, 4)]),
            np.array(
                [
                    [ft[k + c] + ft[k + 2 + c] + ft[k + 4 + c] + ft[k + 6 + c] for c in (0, 1)]
                    for k in range(0, 32, 8)
                ]
            ),
        )
