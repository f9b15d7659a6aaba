"""Study (not a test), beyond the paper: open-loop trot against the gait frequency.

The legs are compliant (the piezo's series spring through the 1/lm transmission): the body on two
legs has modes near 23 Hz fore-aft and 38 Hz vertical with lm = 0.4 mm (46 / 77 Hz at the earlier
0.8 mm; leg_dynamics.foot_stiffness('piezo') and the robot's mass; printed below). A trot at f Hz
strides at f and switches its support at 2f: at 0.8 mm the paper's 40 Hz put the support
switching on the vertical mode; at 0.4 mm both excitations lie above the modes. This sweep shows
what that does: how often two or more feet carry the robot, the speed against 2 S f (Eq. 37), the
yaw drift of a nominally straight gait and whether it stays upright.

Columns: f; support = fraction of ticks with at least two feet loaded (normal force > 10 % of
the weight / 4); speed ratio = forward displacement per time / (2 S f) over the upright part;
|yaw| drift = |yaw change| / time over that part; t > 10 deg = first time the tilt passes 10 deg.
Each run starts as in test_sim_walking (0.1 s ramp to the first targets, 0.1 s hold).

Run: .venv/bin/python test/studies/bench_gait_frequency.py [seconds] [step_mm] [f,f,...]
"""

import math
import multiprocessing
import sys

import numpy as np

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for
from pliobot_control.lab.open_loop import START_S, roll_pitch
from pliobot_sim.config import SimConfig
from pliobot_sim.model.leg_dynamics import LegDynamics
from pliobot_sim.simulator import SimDivergedError, Simulator

FREQUENCIES_HZ = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0)


def run(args):
    frequency_hz, step_m, seconds = args
    sim = Simulator(SimConfig.from_config())
    st = sim.reset()
    weight = sim.total_mass_kg * sim.config.leg_dynamics.gravity_m_per_s2
    ctl = controller_for(
        ControllerConfig.from_config(gait="trot", frequency_hz=frequency_hz), sim.config
    )
    _, xs, ys = ctl.foot_targets(START_S, [step_m] * 4)
    st = sim.ramp_to(ctl.driving.actuator_targets(xs, ys), START_S / 2, START_S / 2)
    ctl.reset(st.time_s, st.actuator_position_m)
    t0, x0, yaw0 = st.time_s, st.position_m[0], st.yaw_rad
    yaw_prev, yaw_unwrapped = yaw0, yaw0
    supported = ticks = 0
    tipped_at = None
    x_up, yaw_up, t_up = x0, yaw0, t0
    try:
        for _ in range(int(round(seconds / sim.config.control_period_s))):
            st = sim.step(ctl.update_open_loop(st.time_s, step_m, step_m, st.actuator_position_m))
            yaw_unwrapped += math.remainder(st.yaw_rad - yaw_prev, 2 * math.pi)
            yaw_prev = st.yaw_rad
            roll, pitch = roll_pitch(st.orientation_xyzw)
            if tipped_at is None:
                if max(abs(roll), abs(pitch)) > math.radians(10.0):
                    tipped_at = st.time_s - t0
                else:
                    x_up, yaw_up, t_up = st.position_m[0], yaw_unwrapped, st.time_s
                    ticks += 1
                    supported += int(np.sum(st.foot_normal_force_n > 0.1 * weight / 4) >= 2)
    except SimDivergedError as error:
        tipped_at = tipped_at if tipped_at is not None else f"diverged: {error}"
    sim.close()
    duration = t_up - t0
    speed = (x_up - x0) / duration if duration > 0 else float("nan")
    return (
        frequency_hz,
        supported / max(ticks, 1),
        speed / (2 * step_m * frequency_hz),
        math.degrees(abs(yaw_up - yaw0)) / duration if duration > 0 else float("nan"),
        tipped_at,
    )


def body_modes_hz() -> tuple[float, float]:
    """Fore-aft and vertical modes of the rigid body on two piezo-compliant legs."""
    stiffness = LegDynamics.from_config().foot_stiffness("piezo")
    sim = Simulator(SimConfig.from_config())
    sim.reset()
    mass = sim.total_mass_kg
    sim.close()
    return tuple(math.sqrt(2.0 * stiffness[i, i] / mass) / (2 * math.pi) for i in (0, 1))


def main():
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 4.0
    step_m = float(sys.argv[2]) * 1e-3 if len(sys.argv) > 2 else 1e-3
    freqs = tuple(float(f) for f in sys.argv[3].split(",")) if len(sys.argv) > 3 else FREQUENCIES_HZ
    fore_aft, vertical = body_modes_hz()
    with multiprocessing.Pool(2) as pool:
        rows = pool.map(run, [(f, step_m, seconds) for f in freqs])
    print(
        f"open-loop trot, quintic, S = {step_m * 1e3:g} mm, {seconds:g} s per run; "
        f"body on two legs: {fore_aft:.0f} Hz fore-aft, {vertical:.0f} Hz vertical"
    )
    print(
        f"{'f Hz':>6}{'2f Hz':>7}{'support':>9}"
        f"{'speed ratio':>13}{'|yaw| deg/s':>13}{'t>10deg s':>11}"
    )
    for f, support, ratio, yaw_rate, tipped in rows:
        t_text = (
            "never"
            if tipped is None
            else (f"{tipped:.3f}" if isinstance(tipped, float) else tipped)
        )
        print(f"{f:>6.0f}{2 * f:>7.0f}{support:>9.2f}{ratio:>13.2f}{yaw_rate:>13.2f}{t_text:>11}")


if __name__ == "__main__":
    main()
