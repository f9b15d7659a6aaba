"""A scenario through the cores alone: simulator, mission, controller and guidance, no ROS.

The same ticks as the lockstep node graph: the state of tick k (stamped t_k = k Ts) answered by
the command of tick k, the mission's setpoint of t_k paired with it, the tick's law chosen by
`pliobot_control.dispatch.command` (the node's own), the inputs paired by the controller node's
own stamp join (pliobot_control.stamp_join) and the numbers passed as the messages carry them
(float64). So a run here gives, bit for bit, the pose stream of `pliobot-run` in one process
(test_core_loop), at the cores' speed, for studies that need many runs (parameter sweeps,
robustness checks). It records nothing and reads no clock; use the node graph for recordings and
ROS tools.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from pliobot_control.controller import LocomotionController, PlantLimits
from pliobot_control.dispatch import Measurement, Setpoint, command
from pliobot_control.guidance import PathGuidance
from pliobot_control.lab.metrics import tilt_rad
from pliobot_control.lab.run_data import RunData
from pliobot_control.mission import MissionCore
from pliobot_control.scenario import Scenario
from pliobot_control.stamp_join import ODOM, SETPOINT, STATE, StampJoin
from pliobot_msgs_py.angles import yaw_from_quaternion
from pliobot_msgs_py.units import NS_PER_S
from pliobot_sim.config import SimConfig, sim_config_from_params
from pliobot_sim.config import default_parameters as sim_defaults
from pliobot_sim.simulator import SimDivergedError, SimState, Simulator

JOIN_WINDOW_TICKS = 1
"""How far ahead of the last tick answered the core loop's join takes an input (ticks): each
tick's inputs are offered right after the previous tick's answer, one tick ahead."""


@dataclasses.dataclass
class CoreRun:
    """What a core run produced: one entry per tick 0..N (N = duration / Ts)."""

    scenario: str
    completed: bool
    reason: str
    time_s: np.ndarray  # (N+1,)
    position_m: np.ndarray  # (N+1, 3) body frame origin, world
    orientation_xyzw: np.ndarray  # (N+1, 4)
    yaw_rad: np.ndarray  # (N+1,) from the quaternion, as the controller reads it
    final_state: SimState
    setpoint_t_s: np.ndarray  # (N,) or (0,): the mission's yaw setpoints (yaw modes)
    yaw_setpoint_rad: np.ndarray
    rates_t_s: np.ndarray  # (N,) the commands, stamped with the tick they answer
    actuator_rates_m_per_s: np.ndarray  # (N, 8)
    actuator_position_m: np.ndarray  # (N+1, 8) as the sim reports them (actuator_states)
    foot_normal_force_n: np.ndarray  # (N+1, 4) as the sim reports them (foot_contacts)
    foot_height_m: np.ndarray  # (N+1, 4) sole centre above the ground
    path_xy_m: np.ndarray  # (K, 2) the path as the mission publishes it (closed: + start)

    def to_run_data(self) -> RunData:
        """The run as RunData, as `recording.load_run` reads a recording of it, so
        `judge.summarize` judges a core run like a recorded one."""
        q = self.orientation_xyzw
        return RunData(
            t_s=self.time_s,
            x_m=self.position_m[:, 0],
            y_m=self.position_m[:, 1],
            z_m=self.position_m[:, 2],
            yaw_rad=self.yaw_rad,
            tilt_rad=np.array([tilt_rad(*row) for row in q.tolist()]),
            setpoint_t_s=self.setpoint_t_s,
            yaw_setpoint_rad=self.yaw_setpoint_rad,
            rates_t_s=self.rates_t_s,
            actuator_rates_m_per_s=self.actuator_rates_m_per_s,
            path_xy_m=self.path_xy_m,
            states_t_s=self.time_s,
            actuator_position_m=self.actuator_position_m,
            contacts_t_s=self.time_s,
            foot_normal_force_n=self.foot_normal_force_n,
            foot_height_m=self.foot_height_m,
            source=f"core run of {self.scenario}",
        )


def sim_config(sim_overrides=None) -> SimConfig:
    """The sim node's SimConfig (its config files) with flat sim overrides (`section.field`)."""
    flat = {k: v for k, v in sim_defaults().items() if not k.startswith("node.")}
    flat.update(sim_overrides or {})
    return sim_config_from_params(flat)


def simulator(sim_overrides=None) -> Simulator:
    """The sim node's Simulator (its config files) with flat sim overrides (`section.field`)."""
    return Simulator(sim_config(sim_overrides))


def controller_for(config, sim_config) -> LocomotionController:
    """The controller with `config` on the plant of `sim_config` (a run's SimConfig): the sim's
    leg kinematics, its control period and its piezo's free stroke, as the controller node builds
    it from the same parameters (pliobot_control.controller_params.robot_configs)."""
    return LocomotionController(
        config, sim_config.kinematics, PlantLimits.of(sim_config.timing, sim_config.piezo)
    )


def run_core(scenario: Scenario, on_tick: Callable[[SimState], None] | None = None) -> CoreRun:
    """Run `scenario` (pliobot_control.scenario.load_scenario) through the cores; `on_tick`, if
    given, sees every state (for extra measurements)."""
    sim = simulator(scenario.sim)
    controller_config = scenario.controller_config()
    try:
        state = sim.reset()
        ts_ns = round(sim.config.control_period_s * NS_PER_S)
        core = controller_for(controller_config, sim.config)
        mission = MissionCore(scenario.mission, scenario.duration_s)
        spec = scenario.mission
        path = (
            Setpoint.path(
                PathGuidance(spec.waypoints_m, spec.guidance_config(), closed=spec.closed)
            )
            if spec.mode == "path"
            else None
        )
        ticks = round(scenario.duration_s / sim.config.control_period_s)
        join = StampJoin(ts_ns, JOIN_WINDOW_TICKS, paired=mission.publishes_yaw)
        states = [state]
        yaws = []  # each state's yaw, as the controller read it
        setpoints, commands = [], []
        completed, reason = True, "ok"
        for _ in range(ticks):
            if on_tick is not None:
                on_tick(state)
            stamp_ns = state.tick * ts_ns  # the stamp, as the nodes compute it
            # The tick's messages, as the controller node joins them by stamp.
            join.offer(
                ODOM,
                stamp_ns,
                (
                    float(state.position_m[0]),
                    float(state.position_m[1]),
                    state.orientation_xyzw.tolist(),
                ),
            )
            join.offer(STATE, stamp_ns, state.actuator_position_m)
            if mission.publishes_yaw:
                join.offer(SETPOINT, stamp_ns, mission.setpoint_at(stamp_ns).yaw_rad)
            tick = join.pop_ready()
            measurement = Measurement.from_pose(tick.stamp_ns, *tick.odom, tick.state)
            yaws.append(measurement.yaw_rad)
            if path is not None:
                setpoint = path
            elif join.paired:
                setpoint = Setpoint.yaw(tick.setpoint, tick.stamp_ns)
                setpoints.append((measurement.t_s, setpoint.yaw_rad))
            else:
                setpoint = mission.setpoint_at(stamp_ns)
            rates = command(core, measurement, setpoint).rates_m_per_s  # (8,) float64, as sent
            commands.append(rates.tolist())
            try:
                state = sim.step(rates)
            except SimDivergedError as error:
                completed, reason = False, f"simulation diverged: {error}"
                break
            states.append(state)
        if on_tick is not None and completed:
            on_tick(state)
    finally:
        sim.close()
    if len(yaws) < len(states):  # the last state's, which no tick answered
        yaws.append(yaw_from_quaternion(*states[-1].orientation_xyzw.tolist()))
    set_array = np.array(setpoints, dtype=float).reshape(-1, 2)
    time_s = np.array([s.tick * ts_ns * 1e-9 for s in states])  # the stamps, as published
    return CoreRun(
        scenario=scenario.name,
        completed=completed,
        reason=reason,
        time_s=time_s,
        position_m=np.array([s.position_m for s in states]),
        orientation_xyzw=np.array([s.orientation_xyzw for s in states]),
        yaw_rad=np.array(yaws, dtype=float),
        final_state=state,
        setpoint_t_s=set_array[:, 0],
        yaw_setpoint_rad=set_array[:, 1],
        rates_t_s=time_s[: len(commands)],
        actuator_rates_m_per_s=np.array(commands, dtype=float).reshape(-1, 8),
        actuator_position_m=np.array([s.actuator_position_m for s in states]),
        foot_normal_force_n=np.array([s.foot_normal_force_n for s in states]),
        foot_height_m=np.array([s.foot_position_m[:, 2] for s in states]),
        path_xy_m=np.array(mission.path_m(), dtype=float).reshape(-1, 2),
    )


def run_core_many(scenarios, processes: int = 2) -> list[CoreRun]:
    """Several core runs, `processes` at a time (each run is single-threaded)."""
    import multiprocessing

    with multiprocessing.Pool(processes) as pool:
        return pool.map(run_core, list(scenarios))


__all__ = ["CoreRun", "run_core", "run_core_many", "sim_config", "simulator"]
