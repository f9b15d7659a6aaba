"""Open-loop gaits through the controller core: pace, differential-stride turn, foot tracking
(docs/design.md 5).

Every run starts the same way: the robot stands (neutral feet), the actuators ramp in 0.1 s to the
gait's first targets and hold 0.1 s, then the gait starts at t = 0.2 s (a gait started from the
neutral stance asks the stance feet to jump by S in one tick, which kicks the robot).

What the default model shows (figures printed by these tests and by test/benchmarks/bench_sim.py;
the reasons in pliobot_sim/simulator.py and config/leg.yaml): with the transmission lm = 0.4 mm
the body-on-two-legs modes (23 Hz fore-aft, 38 Hz vertical) sit below the gait's 40 Hz strides
and 80 Hz support alternation, so both gaits walk upright: pace at S = 2 mm rocks by ~12 deg of
roll (no double support: the free side falls and lands early, pliobot_sim.model.pace) but does
not tip over; trot at S = 1 mm tilts < 1 deg. (At the earlier lm = 0.8 mm the modes sat on the
excitation: pace tipped within 0.2 s and trot bounced chaotically; docs/report/sensitivity.md.)
The first 25 ms of pace agree within 0.3 deg of roll between sub-steps of 0.25, 0.125 and
0.0625 ms (test below). Speeds and yaw rates are measured over the first 0.1 s (four gait cycles).
"""

import math

import numpy as np
import pytest

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for, simulator
from pliobot_control.lab.open_loop import (
    foot_tracking,
    gait_period_s,
    open_loop,
    window,
)
from pliobot_control.lab.robustness import feet_at_x
from pliobot_sim.config import SimConfig
from pliobot_sim.model.turning import (
    side_velocity_m_per_s,
    skid_yaw_rate_rad_per_s,
    yaw_rate_rad_per_s,
)
from pliobot_sim.simulator import Simulator


@pytest.fixture(scope="module")
def pace():
    sim = Simulator()
    h = open_loop(sim, 2e-3, 2e-3, 2.0)
    yield sim, h
    sim.close()


def test_pace_2s_runs_and_moves_forward(pace):
    sim, h = pace
    k = window(h, 4 * gait_period_s())  # four cycles
    speed = (h["pos"][k, 0] - h["pos"][0, 0]) / (4 * gait_period_s())
    v_ideal = side_velocity_m_per_s(2e-3, gait_period_s())  # 2 S / T (Eq. 37)
    tilt = np.degrees(np.maximum(np.abs(h["roll"]), np.abs(h["pitch"])))
    print(
        f"\npace S=2 mm: speed over 4 cycles {speed * 1e3:.1f} mm/s "
        f"vs 2S/T = {v_ideal * 1e3:.0f} mm/s "
        f"(slip ratio {speed / v_ideal:.2f}); max |roll| in 4 cycles "
        f"{math.degrees(np.max(np.abs(h['roll'][:k]))):.1f} deg, "
        f"max tilt over 2 s {tilt.max():.1f} deg; "
        f"2 s end x {1e3 * (h['pos'][-1, 0] - h['pos'][0, 0]):.1f} mm, "
        f"max penetration {1e6 * h['pen'].max():.0f} um"
    )
    assert len(h["t"]) == 2001  # 2 s without SimDivergedError
    assert np.all(np.isfinite(h["pos"]))
    assert speed > 0.0  # forward progress
    assert tilt.max() < 60.0  # upright (judge.TIPPED_TILT_DEG)


def test_pace_early_motion_independent_of_substep():
    """Halving the sub-step twice: the first 25 ms (one gait cycle) agree; so does the tip."""
    runs = {}
    for substeps in (4, 8, 16):
        sim = Simulator(SimConfig.from_config(substeps=substeps))
        runs[substeps] = open_loop(sim, 2e-3, 2e-3, 0.025)
        sim.close()
    k = window(runs[4], 0.025)
    for substeps in (8, 16):
        a, b = runs[4], runs[substeps]
        droll = math.degrees(abs(a["roll"][k - 1] - b["roll"][k - 1]))
        dz = abs(a["pos"][k, 2] - b["pos"][k, 2])
        print(
            f"\nsub-steps 4 vs {substeps}: roll at 25 ms {math.degrees(a['roll'][k - 1]):.2f} vs "
            f"{math.degrees(b['roll'][k - 1]):.2f} deg, "
            f"height {a['pos'][k, 2] * 1e3:.3f} vs {b['pos'][k, 2] * 1e3:.3f} mm"
        )
        # Measured: roll -7.92 / -7.78 / -7.68 deg at 4 / 8 / 16 sub-steps, height within 5 um
        # (with the centre of mass over the feet: -2.74 / -2.58 / -2.58 deg, 16 um)
        # (before the compliant sole was solved to convergence: -12.0 / -10.3 / -9.0 deg). The
        # tolerances are the previous model's; the present spread is ~10x smaller.
        assert droll < 3.5
        assert dz < 0.35e-3


@pytest.mark.parametrize("feet_x_mm", [8.0, 6.0])
def test_trot_turn_rate_follows_the_sliding_diagonal(feet_x_mm):
    """Open-loop trot turns (left: Sl 0.2, Sr 2 mm; in place: 2, -2 mm), 0.5-2 s: the yaw rate is
    Eq. 39's times turning.skid_efficiency(L, W) = L^2 / (L^2 + W^2), the rate of a diagonal
    stance pair whose feet slide (Eq. 39 has no slip; our feet move only fore-aft relative to the
    body, so a turn must slide them sideways). The closed form is the rate of feet that slide
    through the whole stance; feet that stick for part of it turn less. Feet at x +-8 mm from the
    centre of mass (W 16 mm, L 14 mm): eta 0.434, measured 0.77 (left) / 0.85 (in
    place) of it; at +-6 mm: eta 0.576, measured 0.84 / 0.85. (With the centre of mass 1.29 mm
    ahead of the feet, an earlier body, the body rocked and the feet slid more: 0.95 / 0.93.)
    Held within 0.7-1.1 of the closed form, so both the level and its change with the wheelbase
    (x1.33 predicted) are checked; the rate is ~1 / eta too high for Eq. 39 alone."""
    sim = simulator(dict(feet_at_x(feet_x_mm * 1e-3)))
    body = sim.config.body
    track, wheelbase = 2 * body.leg_mount_y_m, body.leg_mount_front_x_m - body.leg_mount_rear_x_m
    for s_l, s_r in ((0.2e-3, 2e-3), (2e-3, -2e-3)):
        h = open_loop(sim, s_l, s_r, 2.0, gait="trot")
        a, b = window(h, 0.5), window(h, 2.0)
        rate = np.polyfit(h["t"][a:b], h["yaw"][a:b], 1)[0]
        eq39 = yaw_rate_rad_per_s(s_l, s_r, gait_period_s(), track)
        skid = skid_yaw_rate_rad_per_s(s_l, s_r, gait_period_s(), track, wheelbase)
        print(
            f"\ntrot Sl {s_l * 1e3:.1f} Sr {s_r * 1e3:.1f} mm, feet x +-{feet_x_mm:.0f} mm: "
            f"{math.degrees(rate):.0f} deg/s = {rate / eq39:.3f} of Eq. 39, "
            f"{rate / skid:.3f} of the sliding diagonal (eta {skid / eq39:.3f})"
        )
        assert 0.7 < rate / skid < 1.1
    sim.close()


def test_trot_1mm_walks_2s():
    """Trot S = 1 mm, 2 s open loop: no divergence, forward progress, and the tilt of the first
    4 cycles bounded. Bound: the stance feet push with up to mu_s Fn ~ the weight at h = 10.4 mm
    below the centre of mass on a diagonal support line, a tipping moment ~ m g h 0.66 on
    ~1.5e-7 kg m^2 about the line, i.e. up to ~2 deg per half cycle before the other pair lands,
    so ~4 deg if two kicks add; the bound 5 deg catches a return of the old energy-creating
    numerics (tens of degrees within 0.1 s). Measured with the default legs (lm 0.4 mm, zeta
    0.2): 0.37 deg in 4 cycles, 0.4 deg over 2 s (printed); with the earlier 0.8 mm legs 1.1 and
    1.7 deg, and undamped legs tipped within 0.2 s (at 0.4 mm undamped trot tips too: the
    damping sweep in config/sim.yaml's leg_damping_ratio comment)."""
    sim = Simulator()
    h = open_loop(sim, 1e-3, 1e-3, 2.0, gait="trot")
    sim.close()
    assert len(h["t"]) == 2001 and np.all(np.isfinite(h["pos"]))  # 2 s without SimDivergedError
    k = window(h, 4 * gait_period_s())
    tilt = np.degrees(np.maximum(np.abs(h["roll"]), np.abs(h["pitch"])))
    speed = (h["pos"][k, 0] - h["pos"][0, 0]) / (4 * gait_period_s())
    over = np.nonzero(tilt > 10.0)[0]
    tip = "never" if over.size == 0 else f"{h['t'][over[0] + 1] - h['t'][0]:.3f} s"
    print(
        f"\ntrot S=1 mm: speed over 4 cycles {speed * 1e3:.1f} mm/s vs 2S/T "
        f"{side_velocity_m_per_s(1e-3, gait_period_s()) * 1e3:.0f} mm/s; "
        f"max tilt 4 cycles {tilt[:k].max():.2f} deg, "
        f"2 s {tilt.max():.1f} deg; tilt > 10 deg after {tip}"
    )
    assert tilt[:k].max() < 5.0
    assert speed > 0.0


def test_trot_speed_follows_eq37_across_steps():
    """Open-loop trot, once started (0.5-2 s): the forward speed is Eq. 37's 2 S / T up to the
    feet's slip, and grows with S. Measured v / (2S/T) = 1.18, 0.99, 0.89 at S = 0.5, 1, 2 mm
    (Eq. 37 has no slip; ours loses 11 % of the stride at S = 2 mm and gains 18 % at 0.5 mm,
    causes not separated); asserted within 0.8-1.25 and increasing."""
    speeds = []
    for step in (0.5e-3, 1e-3, 2e-3):
        sim = Simulator()
        h = open_loop(sim, step, step, 2.0, gait="trot")
        sim.close()
        a, b = window(h, 0.5), window(h, 2.0)
        speeds.append((h["pos"][b, 0] - h["pos"][a, 0]) / (h["t"][b] - h["t"][a]))
        ratio = speeds[-1] / side_velocity_m_per_s(step, gait_period_s())
        print(
            f"\ntrot S = {step * 1e3:.1f} mm: {speeds[-1] * 1e3:.1f} mm/s, v / (2S/T) = {ratio:.3f}"
        )
        assert 0.8 < ratio < 1.25
    assert speeds[0] < speeds[1] < speeds[2]


@pytest.mark.parametrize("trajectory", ["quintic", "cycloid"])
def test_foot_tracking(trajectory):
    """The foot follows its command up to the piezo-compliant leg's deflection under the ground
    force, whose scale is the static one on two stance feet, M g / 2 / K_yy (K the Lagrangian
    foot stiffness, leg_dynamics): 168 um on 29 N/m. Measured RMS 1.0x (quintic) and 1.08x
    (cycloid) of it over 4 cycles of pace (landing loads raise it, unloaded swings lower it);
    asserted within 0.5x-1.5x, so rigid feet (no deflection) or a wrong stiffness fail it."""
    from pliobot_sim.model.leg_dynamics import LegDynamics

    sim = Simulator()
    sim.reset()
    static = (
        sim.total_mass_kg
        * sim.config.leg_dynamics.gravity_m_per_s2
        / 2
        / LegDynamics.from_config().foot_stiffness("piezo")[1, 1]
    )
    sim.close()
    sim_feet, cmd, rms, worst = foot_tracking(trajectory)
    print(
        f"\nfoot tracking {trajectory}: RMS {rms * 1e6:.1f} um, max {worst * 1e6:.1f} um, "
        f"{rms / static:.2f} of the two-feet static deflection {static * 1e6:.0f} um"
    )
    assert 0.5 * static < rms < 1.5 * static
    # the commanded path is the trajectory itself: its span is the step and the lift
    assert np.ptp(cmd[:, 0, 0]) == pytest.approx(
        2e-3 * (1 + 2 * 0.275 * (trajectory == "quintic")), rel=0.05
    )


@pytest.mark.parametrize("gait", ["trot", "pace"])
def test_gait_started_on_the_other_pair_is_the_mirror_image(gait):
    """The robot is mirror-symmetric (left legs the right legs' mirror images), and either gait
    maps onto itself under mirror plus half a period (trot {1,4} <-> {3,2}, pace {1,2} <-> {3,4}),
    so the same gait started on the other pair must walk the mirror image: x, z equal, y and yaw
    opposite. Independent of every physical figure, this catches a leg mounted, mirrored or
    indexed wrongly (in the contact, friction anchors, compliance or kinematics). Checked over
    0.2 s from the neutral stance, long enough for a motion 1e6 times the rounding errors (the
    abrupt start kicks y and yaw) and short enough that the gait's chaos has not yet grown the
    rounding errors."""
    runs = []
    for shift_s in (0.0, gait_period_s() / 2):
        sim = Simulator()
        st = sim.reset()
        ctl = controller_for(ControllerConfig.from_config(gait=gait), sim.config)
        ctl.reset(st.time_s + shift_s, st.actuator_position_m)
        rows = []
        for _ in range(200):
            st = sim.step(
                ctl.update_open_loop(st.time_s + shift_s, 2e-3, 2e-3, st.actuator_position_m)
            )
            rows.append([*st.position_m, st.yaw_rad])
        sim.close()
        runs.append(np.array(rows))
    a, b = runs
    mirrored = b * np.array([1.0, -1.0, 1.0, -1.0])
    print(
        f"\n{gait}: max |y| {1e3 * np.abs(a[:, 1]).max():.2f} mm, max |yaw| "
        f"{math.degrees(np.abs(a[:, 3]).max()):.1f} deg; mirror error "
        f"{np.abs(a[:, :3] - mirrored[:, :3]).max():.1e} m, "
        f"{np.abs(a[:, 3] - mirrored[:, 3]).max():.1e} rad"
    )
    assert np.abs(a[:, 1]).max() > 1e-4 and np.abs(a[:, 3]).max() > 5e-3  # a motion worth mirroring
    np.testing.assert_allclose(a[:, :3], mirrored[:, :3], rtol=0, atol=1e-7)
    np.testing.assert_allclose(a[:, 3], mirrored[:, 3], rtol=0, atol=1e-6)
