"""The simulated world: one PLioBot on the ground in its own pybullet client (paper Section 3.1).

    sim = Simulator(SimConfig.from_config())      # pliobot_sim.config
    state = sim.reset()                           # the robot standing on its neutral feet
    state = sim.step(rates_m_per_s)               # one control period with 8 displacement rates

Each step clamps the command (rate `sim.rate_saturation_m_per_s`, stroke the piezo's free stroke),
has the leg model move the legs to it (chosen once at reset by `sim.leg_compliance`,
pliobot_sim.legs), then runs `sim.substeps` Bullet steps, each after the leg model has applied the
ground's and the legs' wrench on the body. Rates of the wrong shape, NaN or inf raise ValueError
naming the actuator; a NaN state, a penetration beyond `sim.diverge_penetration_factor` x d or a
body speed beyond `sim.diverge_speed_m_per_s` raises SimDivergedError naming the tick and the
quantity.
docs/model.md describes the model, its checks and its limits.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.compiled import entry_point, field, record
from pliobot_msgs_py.names import ACTUATOR_NAMES
from pliobot_sim import _tick_kernels as tk
from pliobot_sim.bullet import connect, pb
from pliobot_sim.config import SimConfig
from pliobot_sim.legs.base import IDENTITY_ORIENTATION, CompiledContactLegs, LegModel
from pliobot_sim.legs.compliant import CompliantLegs
from pliobot_sim.legs.rigid import RigidLegs
from pliobot_sim.model import hinge as hinge_model
from pliobot_sim.model import piezo as piezo_model
from pliobot_sim.model.body import LEG_POINTS, hinge_stiffness_vector, leg_layout
from pliobot_sim.robot_build import RobotHandles, build_robot

_ZERO3 = (0.0, 0.0, 0.0)  # a pybullet 3-tuple, the kernels' example argument

LEG_MODELS: dict[str, type[LegModel]] = {"piezo": CompliantLegs, "rigid": RigidLegs}
"""The leg model of each `sim.leg_compliance` value."""


class SimDivergedError(RuntimeError):
    """The simulated state left the physically meaningful range; names the tick and quantity."""

    def __init__(self, tick: int, quantity: str, value):
        self.tick, self.quantity, self.value = tick, quantity, value
        super().__init__(f"simulation diverged at tick {tick}: {quantity} = {value!r}")


@dataclass
class SimState:
    time_s: float
    tick: int
    position_m: np.ndarray  # body frame origin = the body's centre of mass (robot_build)
    orientation_xyzw: np.ndarray
    linear_velocity_m_per_s: np.ndarray
    angular_velocity_rad_s: np.ndarray
    yaw_rad: float
    actuator_position_m: np.ndarray
    actuator_velocity_m_per_s: np.ndarray
    actuator_force_n: np.ndarray
    foot_position_m: np.ndarray  # (4, 3) sole centre D, world
    foot_normal_force_n: np.ndarray
    foot_tangential_force_n: np.ndarray
    max_penetration_m: float
    clamped_rate_count: int


class TickState(SimState):
    """A SimState over one tick's float64 buffer, as `Simulator.step` returns it: the buffer laid
    out by pliobot_sim/_tick_kernels' S_* slices, each array field a view of it made when first
    read (then kept), so a tick pays for the views its reader takes (a view costs about as much
    as a sixth of the kernel that fills the buffer; a controller reads two or three fields of
    twelve). It is a SimState in every other way: the same fields, values and types,
    dataclasses.fields and replace, repr, pickling."""

    _VIEWS = {
        "position_m": (tk.S_POS, None),
        "orientation_xyzw": (tk.S_ORN, None),
        "linear_velocity_m_per_s": (tk.S_LIN, None),
        "angular_velocity_rad_s": (tk.S_ANG, None),
        "actuator_position_m": (tk.S_P, None),
        "actuator_velocity_m_per_s": (tk.S_V, None),
        "actuator_force_n": (tk.S_F, None),
        "foot_position_m": (tk.S_FEET, (4, 3)),
        "foot_normal_force_n": (tk.S_FN, None),
        "foot_tangential_force_n": (tk.S_FT, (4, 2)),
    }

    @classmethod
    def of_buffer(
        cls, time_s: float, tick: int, buffer: np.ndarray, clamped_rate_count: int
    ) -> TickState:
        """The state of tick `tick` over its `buffer` (STATE_SIZE,), which it then owns. (Built
        field by field, SimState's own __init__ is kept: dataclasses.replace on a TickState
        gives a TickState of the fields it is given, views or not.)"""
        state = object.__new__(cls)
        state.time_s, state.tick, state._buffer = time_s, tick, buffer
        state.yaw_rad, state.max_penetration_m = float(buffer[tk.S_YAW]), float(buffer[tk.S_PEN])
        state.clamped_rate_count = clamped_rate_count
        return state

    def __getattr__(self, name: str):
        # called only for an attribute not yet set: an array field's first read
        try:
            where, shape = TickState._VIEWS[name]
            buffer = self.__dict__["_buffer"]
        except KeyError:
            raise AttributeError(
                f"{type(self).__name__!r} object has no attribute {name!r}"
            ) from None
        view = buffer[where] if shape is None else buffer[where].reshape(shape)
        self.__dict__[name] = view
        return view


class Simulator:
    """One PLioBot world on its own BulletClient; `step(rates)` advances one control period.

    `leg_model` replaces the class `sim.leg_compliance` names (LEG_MODELS), for a model under
    study or a test oracle; it is built at every reset as `leg_model(config, robot, client)`.
    """

    def __init__(
        self,
        config: SimConfig | None = None,
        gui: bool = False,
        leg_model: type[LegModel] | None = None,
    ):
        self.config = c = config if config is not None else SimConfig.from_config()
        self.gui = gui
        self.client = connect(pb.GUI if gui else pb.DIRECT)
        self.leg_model = leg_model if leg_model is not None else LEG_MODELS[c.sim.leg_compliance]
        self.stroke_m = piezo_model.free_stroke_m(c.piezo)
        self.hinge_stiffness = hinge_stiffness_vector(
            hinge_model.hinge_stiffnesses_nm_per_rad(c.hinges)
        )
        self.layout = leg_layout(c.kinematics, c.leg_dynamics, piezo_model.mass_kg(c.piezo))
        self.robot: RobotHandles | None = None
        self.legs: LegModel | None = None
        self.time_s = 0.0
        self.tick = 0
        self.time_split = False  # time Bullet and the legs' sub-steps apart (benchmarks)
        # The simulator's record (_tick_kernels.SIM_FIELDS) and its kernels, entered without
        # numba's per-call dispatch (pliobot_msgs_py.compiled); the fused tick's at reset.
        self.record = record(tk.SIM_FIELDS)
        self._p_cmd = field(self.record, "p_cmd")  # the displacements commanded (m), in place
        self._v = field(self.record, "v")  # their rates over the last tick (m/s), in place
        self._penetration_limit_m = c.sim.diverge_penetration_factor * c.contact.damping_depth_m
        for name, value in (
            ("rate_limit", c.sim.rate_saturation_m_per_s),
            ("stroke", self.stroke_m),
            ("ts", c.control_period_s),
            ("gravity", c.leg_dynamics.gravity_m_per_s2),
            ("speed_limit", c.sim.diverge_speed_m_per_s),
            ("penetration_limit", self._penetration_limit_m),
            ("d_offset", 12 * LEG_POINTS.index("D")),
        ):  # the sole centres in the legs' points
            field(self.record, name)[0] = value
        self._command = entry_point(tk.command, np.zeros(8), self.record)
        self._state_kernel = entry_point(
            tk.state,
            _ZERO3,
            IDENTITY_ORIENTATION,
            _ZERO3,
            _ZERO3,
            np.zeros((2, 108))[1],
            np.zeros(4),
            np.zeros(16),
            np.zeros((16, 2)),
            np.zeros(8),
            0.0,
            self.record,
            np.zeros(tk.STATE_SIZE),
        )
        self._fused = (
            None  # (tick_start, tick_end, motion record, legs record) for a compiled model
        )
        self.bullet_wall_s = 0.0
        self.contact_wall_s = 0.0
        self._base_read = None  # pybullet's base state as `_state` last read it

    # -- world ---------------------------------------------------------------------------------

    def reset(self) -> SimState:
        """Rebuild the world: the robot standing on its neutral feet, actuators at 0."""
        self._fused = None
        cl, c = self.client, self.config
        s = c.sim
        cl.resetSimulation()
        cl.setGravity(0.0, 0.0, -c.leg_dynamics.gravity_m_per_s2)
        cl.setPhysicsEngineParameter(
            fixedTimeStep=c.physics_dt_s,
            numSubSteps=0,
            numSolverIterations=s.solver_iterations,
            deterministicOverlappingPairs=1,
        )
        if self.gui:
            cl.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0)
        yaw = s.initial_yaw_rad
        orn = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
        r = self.robot = build_robot(
            cl, c.body, self.layout, self.hinge_stiffness, [0.0, 0.0, 0.0], orn, visual=self.gui
        )
        # Place the body so that the neutral soles touch z = 0 (plus the clearance).
        z_sole = -(r.mounts_m[0, 2] + float(self.layout.points["D"][1]))
        cl.resetBasePositionAndOrientation(
            r.body_id, [s.initial_x_m, s.initial_y_m, z_sole + s.initial_clearance_m], orn
        )
        self._id, self._cid = r.body_id, cl._client
        self._periods = (
            c.physics_dt_s,
            s.substeps,
            c.control_period_s,
        )  # sub-step (s), count, tick (s)
        self.legs = legs = self.leg_model(c, r, cl)
        self._points_end = legs.motion.points[
            1
        ]  # the legs' points at the tick's end (updated in place)
        self._p_cmd[:] = 0.0
        self._v[:] = 0.0
        self._force = np.zeros(8)  # the actuator forces of the last tick (N)
        records = legs.fused_records() if isinstance(legs, CompiledContactLegs) else None
        if records is not None:
            self._force = legs.motion.force  # tick_end writes them there
            self._fused = (
                entry_point(tk.tick_start, np.zeros(8), self.record, *records),
                entry_point(
                    tk.tick_end,
                    _ZERO3,
                    IDENTITY_ORIENTATION,
                    _ZERO3,
                    _ZERO3,
                    IDENTITY_ORIENTATION,
                    self.record,
                    *records,
                    np.zeros(tk.STATE_SIZE),
                ),
                *records,
            )
        self._clamped = 0
        self.time_s = 0.0
        self.tick = 0
        self.bullet_wall_s = 0.0
        self.contact_wall_s = 0.0
        state = self._state()
        if s.settle_s > 0.0:
            for _ in range(int(round(s.settle_s / c.control_period_s))):
                state = self.step(np.zeros(8))
        return state

    def close(self) -> None:
        if self.client is not None:
            try:
                self.client.disconnect()
            finally:
                self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def tick_fused(self) -> bool:
        """Whether `step` runs the fused tick (a compiled leg model, pliobot_sim/_tick_kernels
        tick_start and tick_end) rather than the leg model's methods one by one; set at reset."""
        return self._fused is not None

    @property
    def total_mass_kg(self) -> float:
        if self.robot is None:
            raise RuntimeError("total_mass_kg: the robot is built by reset(); call it first")
        return self.robot.total_mass_kg

    @property
    def leg_foot_stiffness_n_per_m(self) -> tuple[float, float] | None:
        """(fore-aft, vertical) stiffness of each foot on its leg (N/m); None for rigid legs."""
        return None if self.legs is None else self.legs.foot_stiffness_n_per_m

    @property
    def leg_foot_damping_n_s_per_m(self) -> tuple[float, float] | None:
        """(fore-aft, vertical) damping of each foot's leg (N s/m); None for rigid legs."""
        return None if self.legs is None else self.legs.foot_damping_n_s_per_m

    @property
    def actuator_work_j(self) -> float:
        """Work the actuators did on the ground through the feet since reset (J)."""
        return 0.0 if self.legs is None else self.legs.actuator_work_j

    # -- stepping ------------------------------------------------------------------------------

    def ramp_to(self, target_m, duration_s: float, hold_s: float = 0.0) -> SimState:
        """Move the actuators linearly to `target_m` (8,) over `duration_s`, then hold for `hold_s`.

        Used to put the feet on a gait's first targets before the gait starts (a gait started from
        the neutral stance asks the stance feet to jump by S, see test_sim_walking).
        """
        target = np.asarray(target_m, dtype=float)
        ts = self.config.control_period_s
        n = max(1, int(round(duration_s / ts)))
        start = self._p_cmd.copy()
        state = None
        for k in range(1, n + 1):
            state = self.step((start + (target - start) * k / n - self._p_cmd) / ts)
        for _ in range(int(round(hold_s / ts))):
            state = self.step(np.zeros(8))
        return state

    def _check_rates(self, rates) -> np.ndarray:
        array = np.ascontiguousarray(rates, dtype=float)
        if array.shape != (8,):
            raise ValueError(
                f"rates must have shape (8,) in order {', '.join(ACTUATOR_NAMES)}; "
                f"got shape {array.shape}"
            )
        return array

    def step(self, rates_m_per_s) -> SimState:
        """Advance one control period with the 8 displacement rates (actuator order)."""
        fused = self._fused
        if fused is None:
            if self.legs is None:
                raise RuntimeError("call reset() before step()")
            return self._step_method_by_method(self._check_rates(rates_m_per_s))
        rates = self._check_rates(rates_m_per_s)
        tick_start, tick_end, motion, legs_record = fused
        bad, clamped = tick_start(rates, self.record, motion, legs_record)
        if bad != tk.COMMAND_OK:
            self._reject(rates, bad)
        self._clamped += clamped
        legs, (dt, substeps, ts) = self.legs, self._periods
        if self.time_split:
            self._timed_substeps(legs.substep, dt)
        else:
            legs.substeps(dt, substeps, self._base_read)
        self.tick += 1
        self.time_s = self.tick * ts
        cid, body = self._cid, self._id
        pos, orn = pb.getBasePositionAndOrientation(body, cid)  # positional: parsed faster
        lin, ang = pb.getBaseVelocity(body, cid)
        self._base_read = (
            pos,
            orn,
            lin,
            ang,
        )  # the next tick's first sub-step starts from it (_state)
        out = np.empty(tk.STATE_SIZE)
        verdict = tick_end(
            pos, orn, lin, ang, legs.substep_orientation, self.record, motion, legs_record, out
        )
        state = TickState.of_buffer(self.time_s, self.tick, out, self._clamped)
        if verdict != tk.STATE_OK:
            self._check_divergence(state)
        return state

    def _reject(self, rates: np.ndarray, bad: int) -> None:
        """Raise for a tick the command kernel refused: a non-finite rate (nothing changed) or a
        displacement out of the linkage's reach (the kinematics names it)."""
        if bad >= 0:
            raise ValueError(
                f"rate of actuator {ACTUATOR_NAMES[bad]} is {float(rates[bad])!r} (must be finite)"
            )
        self.legs.motion.refuse(self._p_cmd)

    def _step_method_by_method(self, rates: np.ndarray) -> SimState:
        """`step` through the LegModel interface, for a leg model whose tick is not fused."""
        c, s, legs = self.config, self.config.sim, self.legs
        bad, clamped = self._command(rates, self.record)
        if bad != tk.COMMAND_OK:
            self._reject(rates, bad)
        self._clamped += clamped
        legs.start_tick(self._p_cmd, c.control_period_s)
        if self.time_split:
            self._timed_substeps(legs.substep, c.physics_dt_s)
        else:
            legs.substeps(c.physics_dt_s, s.substeps, self._base_read)
        self._base_read = None  # Bullet has stepped: read again
        self.tick += 1
        self.time_s = self.tick * c.control_period_s
        legs.finish_tick()
        self._force = legs.actuator_forces(
            self._p_cmd
        )  # the actuator tips follow the command exactly
        return self._state(check=True)

    def _timed_substeps(self, substep, dt: float) -> None:
        """The sub-steps with Bullet's and the legs' wall time added up apart."""
        clock, step_sim, cid = time.perf_counter, pb.stepSimulation, self.client._client
        bullet = contact = 0.0
        for j in range(self.config.sim.substeps):
            t0 = clock()
            substep(dt, j * dt)
            t1 = clock()
            step_sim(physicsClientId=cid)
            bullet += clock() - t1
            contact += t1 - t0
        self.bullet_wall_s += bullet
        self.contact_wall_s += contact

    # -- state ---------------------------------------------------------------------------------

    def foot_positions_leg_m(self) -> np.ndarray:
        """(4, 2) sole centres D in each leg's frame (x forward, y up, origin O), from the body's
        pose."""
        st = self._state()
        rot = np.array(pb.getMatrixFromQuaternion(st.orientation_xyzw)).reshape(3, 3)
        body = (st.foot_position_m - st.position_m) @ rot - self.robot.mounts_m
        return body[:, [0, 2]]

    def _state(self, check: bool = False) -> SimState:
        """The state now (pliobot_sim/_tick_kernels.state) through the LegModel interface; with
        `check`, SimDivergedError if it is outside the limits."""
        cid, body, legs = self.client._client, self._id, self.legs
        pos, orn = pb.getBasePositionAndOrientation(body, cid)  # positional: parsed faster
        lin, ang = pb.getBaseVelocity(body, cid)
        # Nothing moves the body between this read and the next tick's first sub-step (the
        # simulator alone steps its client), so that sub-step starts from it: 2 calls fewer a tick.
        # (Moving the body through `client` between two steps would go unseen by that sub-step.)
        self._base_read = (pos, orn, lin, ang)
        fn, ft = legs.corner_forces()
        contiguous = np.ascontiguousarray  # the kernel's entry reads float64 C arrays only
        out = np.empty(tk.STATE_SIZE)
        verdict = self._state_kernel(
            pos,
            orn,
            lin,
            ang,
            self._points_end,
            contiguous(legs.sole_rise_m, float),
            contiguous(fn, float),
            contiguous(ft, float),
            contiguous(self._force, float),
            float(legs.max_penetration_m),
            self.record,
            out,
        )
        state = TickState.of_buffer(self.time_s, self.tick, out, self._clamped)
        if check and verdict != tk.STATE_OK:
            self._check_divergence(state)
        return state

    def _check_divergence(self, st: SimState) -> None:
        """Raise SimDivergedError naming the first quantity outside its limit, if any."""
        s = self.config.sim
        for name, value in (
            ("position_m", st.position_m),
            ("orientation_xyzw", st.orientation_xyzw),
            ("linear_velocity_m_per_s", st.linear_velocity_m_per_s),
            ("actuator_position_m", st.actuator_position_m),
        ):
            if not np.all(np.isfinite(value)):
                raise SimDivergedError(st.tick, name, value)
        limit = self._penetration_limit_m
        if st.max_penetration_m > limit:
            raise SimDivergedError(
                st.tick, f"penetration_m (limit {limit:g})", st.max_penetration_m
            )
        speed = float(np.linalg.norm(st.linear_velocity_m_per_s))
        if speed > s.diverge_speed_m_per_s:
            raise SimDivergedError(
                st.tick, f"body speed_m_per_s (limit {s.diverge_speed_m_per_s:g})", speed
            )
