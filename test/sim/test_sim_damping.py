"""Legs' Kelvin-Voigt damping (`sim.leg_damping_ratio`, reduced model with piezo-compliant feet).

The damper sits in parallel with each leg spring, on the massless sole's velocity relative to the
leg's commanded point, solved implicitly (backward Euler) in the sole's force balance.
"""

import math

import numpy as np
import pytest

from pliobot_sim.config import SimConfig
from pliobot_sim.simulator import Simulator

G = 9.81


def test_damping_coefficient_is_zeta_of_the_two_stance_feet_mode():
    """c = 2 zeta sqrt(k m_eff), m_eff = M / 2: independent recomputation from the stiffness."""
    sim = Simulator(SimConfig.from_config(leg_damping_ratio=0.3))
    sim.reset()
    m_eff = sim.total_mass_kg / 2
    for k, c in zip(sim.leg_foot_stiffness_n_per_m, sim.leg_foot_damping_n_s_per_m):
        assert c == pytest.approx(2 * 0.3 * math.sqrt(k * m_eff), rel=1e-12)
    sim.close()


def drop(zeta, ticks=400):
    """1 mm drop, actuators still: the base's energy (kinetic + potential) over time."""
    sim = Simulator(SimConfig.from_config(leg_damping_ratio=zeta, initial_clearance_m=1e-3))
    st = sim.reset()
    m, inertia = sim.total_mass_kg, sim.robot.base_inertia_kg_m2

    def energy(s):
        v, w = s.linear_velocity_m_per_s, s.angular_velocity_rad_s
        return 0.5 * m * v @ v + 0.5 * (w * w) @ inertia + m * G * s.position_m[2]

    e, z = [energy(st)], [st.position_m[2]]
    for _ in range(ticks):
        st = sim.step(np.zeros(8))
        e.append(energy(st))
        z.append(st.position_m[2])
    work = sim.actuator_work_j
    sim.close()
    return np.array(e), np.array(z), work


@pytest.mark.parametrize("zeta", [0.0, 0.2, 1.0])
def test_drop_creates_no_energy(zeta):
    """No actuator work (the legs hold still), so the base's energy can never exceed its start:
    base + stored (leg, contact and stick springs, all >= 0) = start - dissipated. Tolerance
    1e-9 J (1e-4 of the 10 uJ drop energy) for Bullet's integration of free flight."""
    e, _, work = drop(zeta)
    assert abs(work) < 1e-12
    assert e.max() - e[0] < 1e-9


def test_leg_damping_stops_the_bounce():
    """After the first landing the undamped legs throw the robot back up by ~0.98 mm (measured:
    it compresses 0.42 mm below rest and returns nearly all of the 1 mm drop; the Table 5 contact
    damping acts in series with the soft legs, within d = 30 um); zeta = 0.2 compresses 0.27 mm
    and rebounds 0.14 mm, 0.53 of the compression, as a linear oscillator at zeta = 0.2 keeps
    exp(-pi zeta / sqrt(1 - zeta^2)) = 0.53 per half period. Asserted: the damped rebound is
    below 0.3 of the undamped one and below its own compression (the leg damper dissipates)."""
    rebound, compression = {}, {}
    for zeta in (0.0, 0.2):
        _, z, _ = drop(zeta)
        first = int(np.argmin(z[:100]))  # deepest point of the first landing
        compression[zeta] = z[-1] - z[first]
        rebound[zeta] = z[first:].max() - z[-1]
    print(
        f"\nafter the 1 mm drop: zeta 0 compresses {compression[0.0] * 1e6:.0f} um, rebounds "
        f"{rebound[0.0] * 1e6:.0f} um; "
        f"zeta 0.2 {compression[0.2] * 1e6:.0f} / {rebound[0.2] * 1e6:.0f} um"
    )
    assert rebound[0.2] < 0.3 * rebound[0.0]
    assert rebound[0.2] < compression[0.2] < compression[0.0]


def test_standing_equilibrium_unchanged_by_damping():
    """At rest the damper carries no load: the sole's rise is Fn / k_leg and the normal forces
    sum to the weight (within 1%, the standing requirement), as without damping."""
    sim = Simulator(SimConfig.from_config(leg_damping_ratio=0.5))
    sim.reset()
    for _ in range(300):
        st = sim.step(np.zeros(8))
    weight = sim.total_mass_kg * G
    assert abs(st.foot_normal_force_n.sum() - weight) / weight < 0.01
    np.testing.assert_allclose(
        sim.legs.sole_rise_m * sim.leg_foot_stiffness_n_per_m[1], st.foot_normal_force_n, rtol=1e-3
    )
    sim.close()
