"""Standing: the robot settles on its four feet under the paper's contact law."""

import numpy as np
import pytest

from pliobot_sim.model import contact
from pliobot_sim.model.leg_dynamics import LegDynamics
from pliobot_sim.simulator import Simulator

G = 9.81


@pytest.fixture(scope="module")
def standing():
    sim = Simulator()
    sim.reset()
    for _ in range(300):  # settle 0.3 s (the contact mode is ~160 Hz with Table 5 damping)
        st = sim.step(np.zeros(8))
    z0, t0 = st.position_m[2], st.time_s
    for _ in range(2000):  # then 2 s standing
        st = sim.step(np.zeros(8))
    yield sim, st, z0, t0
    sim.close()


def test_height_drift_below_1um_per_s(standing):
    sim, st, z0, t0 = standing
    drift = abs(st.position_m[2] - z0) / (st.time_s - t0)
    assert drift < 1e-6, drift


def test_normal_forces_sum_to_weight(standing):
    sim, st, _, _ = standing
    weight = sim.total_mass_kg * G
    # 1%: the standing requirement; at rest the only vertical forces are gravity and the feet.
    assert abs(st.foot_normal_force_n.sum() - weight) / weight < 0.01


def test_penetration_matches_static_law(standing):
    sim, st, _, _ = standing
    params = sim.config.contact
    expected = [contact.static_penetration_m(f, params) for f in st.foot_normal_force_n]
    depth = -st.foot_position_m[:, 2]  # sole centre D; the feet stand flat (pitch ~2e-4 rad)
    # 2%: the sole tilts with the body pitch (0.23 mrad x 0.5 mm = 0.1 um of a 20 um depth).
    np.testing.assert_allclose(depth, expected, rtol=0.02)


def test_total_mass_about_one_gram(standing):
    sim, _, _, _ = standing
    assert 0.9e-3 < sim.total_mass_kg < 1.1e-3


def test_compliant_foot_deflection_is_load_over_leg_stiffness(standing):
    """The compliant legs' sole rises by e = Fn / k_leg (force balance of the massless foot).

    k_leg is leg_dynamics.foot_stiffness('piezo') (29 N/m vertical): the lifted-leg stiffness and
    frequency check cannot be made independently here, since the default model takes the leg's
    stiffness from that Lagrangian model and has no leg mass (test_lifted_leg makes it).
    """
    sim, st, _, _ = standing
    k_z = sim.leg_foot_stiffness_n_per_m[1]
    np.testing.assert_allclose(sim.legs.sole_rise_m * k_z, st.foot_normal_force_n, rtol=1e-3)


def test_actuator_forces_match_lagrangian_statics(standing):
    """Standing actuator forces by virtual work vs leg_dynamics' locked statics with the same foot
    force (an independent computation: Lagrangian potential gradients and the analytic Jacobian)."""
    sim, st, _, _ = standing
    ld = LegDynamics.from_config()
    for leg in range(4):
        p = st.actuator_position_m[2 * leg : 2 * leg + 2]
        foot = (st.foot_tangential_force_n[leg, 0], st.foot_normal_force_n[leg])  # leg frame x, y
        expected = ld.actuator_force_locked(p, foot)
        # 2%: the body's ~0.3 deg pitch tilts gravity and the foot force against the leg frame,
        # and the sole's moment about D (corner loads) enters the simulator's virtual work only.
        np.testing.assert_allclose(
            st.actuator_force_n[2 * leg : 2 * leg + 2], expected, rtol=0.02, atol=2e-4
        )


def test_front_and_rear_feet_carry_equal_shares(standing):
    """The centre of mass stands over the feet's centre (the paper's G, model.body.feet_centre_m):
    the moment balance about it, with the front and rear feet W/2 = 8 mm either side, gives the
    front pair the weight's share 1/2 + offset / W, so the 0.05 mm allowed is 0.3 % of the
    weight (feet symmetric about the frame's centre put the centre of mass 1.29 mm ahead of
    them: 58 % on the front pair)."""
    sim, st, _, _ = standing
    fn = st.foot_normal_force_n
    front = (fn[0] + fn[2]) / fn.sum()  # legs 1 and 3
    left = (fn[2] + fn[3]) / fn.sum()  # legs 3 and 4
    assert front == pytest.approx(0.5, abs=0.05e-3 / 16e-3)
    assert left == pytest.approx(0.5, abs=1e-6)  # the body is mirror-symmetric
    feet = st.foot_position_m[:, :2].mean(axis=0)
    np.testing.assert_allclose(st.position_m[:2], feet, atol=0.05e-3)
