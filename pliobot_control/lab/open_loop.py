"""Open-loop gaits through the controller core and the simulator, without ROS.

`open_loop(sim, left_m, right_m, seconds)` starts a gait the way every walking test and study
does: the robot stands on its neutral feet, the actuators ramp in START_S / 2 to the gait's first
targets and hold for START_S / 2 (a gait started from the neutral stance would ask the stance
feet to jump by S in one tick), then the gait runs open loop. It returns numpy histories.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for
from pliobot_sim.simulator import Simulator

START_S = 0.2


def gait_period_s() -> float:
    """The gait period 1 / f of config/controller.yaml as it is now (the paper's 40 Hz)."""
    return 1.0 / ControllerConfig.from_config().frequency_hz


def roll_pitch(q):
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return roll, pitch


def open_loop(sim, left_m, right_m, seconds, gait="pace", trajectory="quintic", record=None):
    """Start the gait as the module says, run it open loop; returns a dict of histories."""
    st = sim.reset()
    ctl = controller_for(ControllerConfig.from_config(gait=gait, trajectory=trajectory), sim.config)
    steps = [right_m, right_m, left_m, left_m]
    _, xs, ys = ctl.foot_targets(START_S, steps)
    st = sim.ramp_to(ctl.driving.actuator_targets(xs, ys), START_S / 2, START_S / 2)
    ctl.reset(st.time_s, st.actuator_position_m)
    h = {k: [] for k in ("t", "pos", "yaw", "roll", "pitch", "feet_leg", "cmd_leg", "pen")}
    h["t"].append(st.time_s), h["pos"].append(st.position_m), h["yaw"].append(st.yaw_rad)
    for _ in range(int(round(seconds / sim.config.control_period_s))):
        rates = ctl.update_open_loop(st.time_s, left_m, right_m, st.actuator_position_m)
        st = sim.step(rates)
        r, p = roll_pitch(st.orientation_xyzw)
        h["t"].append(st.time_s), h["pos"].append(st.position_m), h["yaw"].append(st.yaw_rad)
        h["roll"].append(r), h["pitch"].append(p), h["pen"].append(st.max_penetration_m)
        if record:
            h["feet_leg"].append(sim.foot_positions_leg_m())
            h["cmd_leg"].append(np.array(ctl.last.feet_m))
    out = {k: np.array(v) for k, v in h.items()}
    out["yaw"] = np.unwrap(out["yaw"])
    return out


def window(h, seconds):
    """Index of the state `seconds` after the gait start."""
    return int(round(seconds / (h["t"][1] - h["t"][0])))


def foot_tracking(trajectory, seconds=None):
    """Simulated vs commanded foot path of every leg in its leg frame (walking, pace, S = 2 mm),
    over `seconds` (None: four gait periods)."""
    seconds = 4 * gait_period_s() if seconds is None else seconds
    sim = Simulator()
    h = open_loop(sim, 2e-3, 2e-3, seconds, trajectory=trajectory, record=True)
    sim.close()
    sim_feet, cmd = (
        h["feet_leg"],
        h["cmd_leg"],
    )  # (n, 4, 2); cmd is the target for the end of the tick
    err = np.linalg.norm(sim_feet - cmd, axis=2)
    return sim_feet, cmd, float(np.sqrt(np.mean(err**2))), float(err.max())
