"""Benchmark of the simulator (not a test): real-time factor (sim s per wall s) standing and walking
for each leg model and sub-step, the wall time split between Bullet's stepSimulation, the leg
model's sub-steps (the contact) and the per-tick rest (rates, legs' motion, actuator forces, state,
controller), the kernels' first-call compile time (cold, in a fresh cache, and from the on-disk
cache), then the 20 s open-loop pace and the differential-stride turn.

Walking = open-loop trot at 40 Hz, S = 1 mm, through the controller core (trot, not pace: a pace
tips over within 0.07 s and a robot lying on its frame is cheaper than one walking); its cost is
included: it is what a closed loop pays (bench_controller.py gives it alone).

Run: .venv/bin/python test/benchmarks/bench_sim.py [pace_seconds]
"""

import math
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for
from pliobot_control.lab.open_loop import gait_period_s, open_loop, window
from pliobot_sim.config import SimConfig
from pliobot_sim.model.turning import side_velocity_m_per_s, yaw_rate_rad_per_s
from pliobot_sim.simulator import SimDivergedError, Simulator

RUN_S = 0.3
REPEATS = 5
REPO = pathlib.Path(__file__).resolve().parents[2]

# one process: import, build, reset, first step (compiles or loads the kernels), second step
_FIRST_STEP = """
import sys, time
t0 = time.perf_counter()
import numpy as np
from pliobot_sim.config import SimConfig
from pliobot_sim.simulator import Simulator
sim = Simulator(SimConfig.from_config(leg_compliance=sys.argv[1]))
sim.reset()
t1 = time.perf_counter()
sim.step(np.zeros(8))
t2 = time.perf_counter()
sim.step(np.zeros(8))
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def timed(sim, walking):
    st = sim.reset()
    ctl = controller_for(ControllerConfig.from_config(gait="trot"), sim.config)
    ctl.reset(st.time_s, st.actuator_position_m)
    sim.bullet_wall_s = sim.contact_wall_s = 0.0
    sim.time_split = True  # Bullet's and the legs' shares (costs ~1 us a sub-step)
    t0 = time.perf_counter()
    try:
        for _ in range(int(round(RUN_S / sim.config.control_period_s))):
            rates = (
                ctl.update_open_loop(st.time_s, 1e-3, 1e-3, st.actuator_position_m)
                if walking
                else np.zeros(8)
            )
            st = sim.step(rates)
    except SimDivergedError as error:
        return None, str(error)
    wall = time.perf_counter() - t0
    return (RUN_S / wall, sim.bullet_wall_s / wall, sim.contact_wall_s / wall), None


def first_step_times(leg_compliance, cache_dir):
    """(import + reset, first step, second step) wall s of a fresh process using `cache_dir` as
    numba's cache (the first step compiles into an empty one, loads from a filled one)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_STEP, leg_compliance],
        cwd=REPO,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return [float(v) for v in out.split()[-3:]]


def main():
    pace_s = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    cases = [
        ("compliant (piezo)", dict(substeps=2)),
        ("compliant (piezo)", dict(substeps=4)),
        ("compliant (piezo)", dict(substeps=8)),
        ("rigid", dict(substeps=4, leg_compliance="rigid")),
    ]
    print(f"RTF = sim s / wall s, median of {REPEATS} runs of {RUN_S} s; split of the wall time")
    print(
        f"{'legs':<20}{'dt ms':>7}{'case':>10}{'RTF':>8}"
        f"{'Bullet %':>10}{'contact %':>11}{'rest %':>9}"
    )
    for name, overrides in cases:
        sim = Simulator(SimConfig.from_config(**overrides))
        sim.reset()
        sim.step(np.zeros(8))  # the kernels' first call (compile or cache load) is not timed
        for walking in (False, True):
            rows, err = [], None
            for _ in range(REPEATS):
                row, err = timed(sim, walking)
                if row is None:
                    break
                rows.append(row)
            case = "walking" if walking else "standing"
            dt_ms = sim.config.physics_dt_s * 1e3
            if err:
                print(f"{name:<20}{dt_ms:>7.3f}{case:>10}   {err}")
                continue
            rtf, bullet, contact = (statistics.median(r[i] for r in rows) for i in range(3))
            print(
                f"{name:<20}{dt_ms:>7.3f}{case:>10}{rtf:>8.2f}"
                f"{100 * bullet:>10.1f}{100 * contact:>11.1f}{100 * (1 - bullet - contact):>9.1f}"
            )
        sim.close()

    print("\nfirst steps in a fresh process (s): import + build + reset, first step, second step")
    with tempfile.TemporaryDirectory() as cache:
        for label, legs in (
            ("piezo, cold cache", "piezo"),
            ("piezo, cached", "piezo"),
            ("rigid, cached", "rigid"),
        ):
            setup, first, second = first_step_times(legs, cache)
            print(f"  {label:<18} {setup:7.3f} {first:7.3f} {second:9.5f}")

    sim = Simulator()
    sim.reset()
    print(
        f"\ndefault model: total mass {sim.total_mass_kg * 1e3:.4f} g, base inertia "
        f"{np.array2string(sim.robot.base_inertia_kg_m2, precision=3)} kg m^2 (I_xz dropped "
        f"{sim.robot.base_product_xz_kg_m2:.2g}), leg foot stiffness x, z "
        f"{sim.leg_foot_stiffness_n_per_m[0]:.1f}, {sim.leg_foot_stiffness_n_per_m[1]:.1f} N/m"
    )
    t0 = time.perf_counter()
    try:
        h = open_loop(sim, 2e-3, 2e-3, pace_s)
        status = "no divergence"
    except SimDivergedError as error:
        h, status = None, f"DIVERGED: {error}"
    wall = time.perf_counter() - t0
    print(f"pace S=2 mm, {pace_s:.0f} s: {status}, wall {wall:.1f} s (RTF {pace_s / wall:.2f})")
    if h is not None:
        k = window(h, 4 * gait_period_s())
        v4 = (h["pos"][k, 0] - h["pos"][0, 0]) / (4 * gait_period_s())
        v_all = (h["pos"][-1, 0] - h["pos"][0, 0]) / pace_s
        tilt = np.maximum(np.abs(h["roll"]), np.abs(h["pitch"]))
        tip = int(np.argmax(tilt > math.radians(60))) if np.any(tilt > math.radians(60)) else None
        ideal = side_velocity_m_per_s(2e-3, gait_period_s())
        tip_text = "never" if tip is None else f"{h['t'][tip + 1] - h['t'][0]:.3f} s"
        print(
            f"  speed first 4 cycles {v4 * 1e3:.1f} mm/s, whole run {v_all * 1e3:.1f} mm/s "
            f"vs 2S/T {ideal * 1e3:.0f} mm/s "
            f"(slip ratio {v4 / ideal:.2f} / {v_all / ideal:.2f}); tipped over (> 60 deg) at "
            f"{tip_text}; max penetration "
            f"{h['pen'].max() * 1e6:.0f} um; final height {h['pos'][-1, 2] * 1e3:.2f} mm"
        )
    h = open_loop(sim, 0.2e-3, 2e-3, 4 * gait_period_s(), gait="trot")
    k = window(h, 4 * gait_period_s())
    rate = (h["yaw"][k] - h["yaw"][0]) / (4 * gait_period_s())
    pred = yaw_rate_rad_per_s(0.2e-3, 2e-3, gait_period_s(), 2 * sim.config.body.leg_mount_y_m)
    print(
        f"turn Sl=0.2 mm Sr=2 mm (trot), 4 cycles: yaw rate {math.degrees(rate):.1f} deg/s "
        "vs Eq. 39 "
        f"{math.degrees(pred):.1f} deg/s (ratio {rate / pred:.3f})"
    )
    sim.close()


if __name__ == "__main__":
    main()
