"""The Python oracle of the simulator's compiled tick (pliobot_sim/_tick_kernels.py).

`ReferenceSimulator` is pliobot_sim.simulator.Simulator with its per-tick arithmetic in numpy and
Python floats, as it was before the tick was compiled: the command clamped with np.clip, the
state assembled from pybullet's tuples, the sole centres turned into the world by numpy's
matmul, the feet's forces summed from the leg model's foot_forces(), the divergence checked in
Python. test_tick_kernels.py runs it beside the compiled Simulator and compares every state.
Not a production path.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_msgs_py.names import ACTUATOR_NAMES
from pliobot_sim.bullet import pb
from pliobot_sim.simulator import SimDivergedError, SimState, Simulator


class ReferenceSimulator(Simulator):
    """Simulator.step and its state, in numpy (the form the compiled tick replaces)."""

    def _check_rates(self, rates) -> np.ndarray:
        array = np.asarray(rates, dtype=float)
        if array.shape != (8,):
            raise ValueError(
                f"rates must have shape (8,) in order {', '.join(ACTUATOR_NAMES)}; "
                f"got shape {array.shape}"
            )
        bad = ~np.isfinite(array)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(
                f"rate of actuator {ACTUATOR_NAMES[i]} is {array[i]!r} (must be finite)"
            )
        return array

    def step(self, rates_m_per_s) -> SimState:
        if self.robot is None:
            raise RuntimeError("call reset() before step()")
        s = self.config.sim
        rates = self._check_rates(rates_m_per_s)
        ts = self.config.control_period_s
        limited = np.clip(rates, -s.rate_saturation_m_per_s, s.rate_saturation_m_per_s)
        target = self._p_cmd + limited * ts
        clipped = np.clip(target, -self.stroke_m, self.stroke_m)
        self._clamped += int(np.count_nonzero((limited != rates) | (clipped != target)))
        eff_rate = (clipped - self._p_cmd) / ts
        self._p_cmd = clipped
        legs = self.legs
        legs.start_tick(clipped, ts)
        dt = self.config.physics_dt_s
        for j in range(s.substeps):
            legs.substep(dt, j * dt)
            pb.stepSimulation(physicsClientId=self.client._client)
        self.tick += 1
        self.time_s = self.tick * ts
        legs.finish_tick()
        self._v = eff_rate
        self._p = clipped.copy()
        self._force = legs.actuator_forces(clipped)
        state = self._reference_state()
        self._reference_check_divergence(state)
        return state

    def _reference_state(self) -> SimState:
        cl = self.client
        pos, orn = cl.getBasePositionAndOrientation(self._id)
        lin, ang = cl.getBaseVelocity(self._id)
        x, y, z, w = orn
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        rot = np.array(cl.getMatrixFromQuaternion(orn)).reshape(3, 3)
        fn, ft = self.legs.foot_forces()
        feet = self.legs.feet_body_m() @ rot.T + pos
        feet[:, 2] += self.legs.sole_rise_m
        return SimState(
            time_s=self.time_s,
            tick=self.tick,
            position_m=np.array(pos),
            orientation_xyzw=np.array(orn),
            linear_velocity_m_per_s=np.array(lin),
            angular_velocity_rad_s=np.array(ang),
            yaw_rad=yaw,
            actuator_position_m=self._p.copy(),
            actuator_velocity_m_per_s=self._v.copy(),
            actuator_force_n=self._force.copy(),
            foot_position_m=feet,
            foot_normal_force_n=fn,
            foot_tangential_force_n=ft,
            max_penetration_m=self.legs.max_penetration_m,
            clamped_rate_count=self._clamped,
        )

    def _reference_check_divergence(self, st: SimState) -> None:
        s, cp = self.config.sim, self.config.contact
        for name, value in (
            ("position_m", st.position_m),
            ("orientation_xyzw", st.orientation_xyzw),
            ("linear_velocity_m_per_s", st.linear_velocity_m_per_s),
            ("actuator_position_m", st.actuator_position_m),
        ):
            if not np.all(np.isfinite(value)):
                raise SimDivergedError(st.tick, name, value)
        limit = s.diverge_penetration_factor * cp.damping_depth_m
        if st.max_penetration_m > limit:
            raise SimDivergedError(
                st.tick, f"penetration_m (limit {limit:g})", st.max_penetration_m
            )
        speed = float(np.linalg.norm(st.linear_velocity_m_per_s))
        if speed > s.diverge_speed_m_per_s:
            raise SimDivergedError(
                st.tick, f"body speed_m_per_s (limit {s.diverge_speed_m_per_s:g})", speed
            )
