"""Simulator API: input checks, determinism, independence of instances, the leg model chosen at
reset."""

import dataclasses
import math

import numpy as np
import pytest

from pliobot_msgs_py.params import ParameterError, config_files, load_params
from pliobot_sim.config import (
    NODE_NAME,
    SimConfig,
    SimParams,
    default_parameters,
    sim_config_from_params,
)
from pliobot_sim.legs.compliant import CompliantLegs, leg_foot_stiffness_n_per_m
from pliobot_sim.legs.rigid import RigidLegs
from pliobot_sim.model import hinge, piezo
from pliobot_sim.model.leg_dynamics import LegDynamics
from pliobot_sim.simulator import SimDivergedError, Simulator


def _run(sim, ticks, rate=0.02):
    st = sim.reset()
    for _k in range(ticks):
        rates = np.zeros(8)
        rates[1::2] = rate * math.sin(2 * math.pi * 40 * st.time_s)
        st = sim.step(rates)
    return st


def test_bad_rates_name_the_actuator():
    sim = Simulator()
    sim.reset()
    with pytest.raises(ValueError, match="shape"):
        sim.step(np.zeros(7))
    bad = np.zeros(8)
    bad[5] = np.nan
    with pytest.raises(ValueError, match="leg3_p2"):
        sim.step(bad)
    bad[5] = 0.0
    bad[0] = np.inf
    with pytest.raises(ValueError, match="leg1_p1"):
        sim.step(bad)
    sim.close()


def test_rates_beyond_limit_are_clamped_and_counted():
    sim = Simulator()
    sim.reset()
    st = sim.step(np.full(8, 10.0))
    assert st.clamped_rate_count == 8
    c = sim.config
    assert np.all(
        np.abs(st.actuator_position_m) <= c.sim.rate_saturation_m_per_s * c.control_period_s + 1e-9
    )
    sim.close()


def test_two_simulators_identical_and_independent():
    a, b = Simulator(), Simulator()
    sa = _run(a, 50)
    sb = _run(b, 50)
    np.testing.assert_array_equal(sa.position_m, sb.position_m)
    np.testing.assert_array_equal(sa.foot_normal_force_n, sb.foot_normal_force_n)
    # interleaved stepping of a third instance does not disturb a fresh run of the first
    c = Simulator()
    c.reset()
    st = a.reset()
    for _ in range(50):
        c.step(np.full(8, 0.05))
        st = a.step(np.zeros(8) if False else _rates(st))
    np.testing.assert_array_equal(st.position_m, sa.position_m)
    for s in (a, b, c):
        s.close()


def _rates(st):
    rates = np.zeros(8)
    rates[1::2] = 0.02 * math.sin(2 * math.pi * 40 * st.time_s)
    return rates


def test_parameter_range_error_names_parameter():
    with pytest.raises(ParameterError, match="sim.substeps"):
        SimParams(substeps=0)


def test_the_run_config_is_the_files_values():
    """`SimConfig.from_config()` is what the sim node runs: each declared parameter is its
    file's value, read here independently (a code default of leg_damping_ratio 0 once ran a bare
    Simulator undamped while the nodes ran config/sim.yaml's 0.2); the run's timing is
    config/timing.yaml's, and the legs' stroke is the run's piezo's."""
    files = load_params(
        config_files("sim", "body", "leg", "hinges", "piezo", "contact", "timing", "nodes"),
        NODE_NAME,
    )
    declared = default_parameters()
    assert sorted(declared) == sorted(files)
    for name, value in files.items():
        assert declared[name] == (tuple(value) if isinstance(value, list) else value), name
    physics = sim_config_from_params({k: v for k, v in files.items() if not k.startswith("node.")})
    bare = SimConfig.from_config()
    for part in ("sim", "body", "leg_dynamics", "contact", "hinges", "piezo", "timing"):
        assert getattr(bare, part) == getattr(physics, part), part
    assert bare.kinematics.geometry == physics.kinematics.geometry
    assert bare.sim.leg_damping_ratio == files["sim.leg_damping_ratio"] > 0.0
    assert bare.control_period_s == files["timing.control_period_s"]
    assert bare.physics_dt_s == files["timing.control_period_s"] / files["sim.substeps"]
    assert bare.kinematics.stroke_limit_m == piezo.free_stroke_m(bare.piezo)
    with Simulator(bare) as sim:
        sim.reset()
        assert min(sim.legs.foot_damping_n_s_per_m) > 0.0


def test_a_run_with_another_piezo_or_period_follows_it():
    """Halve the drive field and double Ts in the flat parameters: the plant's stroke limit
    and the legs' follow the piezo, the physics step the period (no value read from the files
    behind the run's back)."""
    flat = {k: v for k, v in default_parameters().items() if not k.startswith("node.")}
    base = sim_config_from_params(flat)
    half = flat["piezo.max_field_v_per_m"] / 2
    ts = 2 * flat["timing.control_period_s"]
    run = sim_config_from_params(
        {**flat, "piezo.max_field_v_per_m": half, "timing.control_period_s": ts}
    )
    assert run.kinematics.stroke_limit_m == piezo.free_stroke_m(run.piezo)
    assert run.kinematics.stroke_limit_m == pytest.approx(
        base.kinematics.stroke_limit_m / 2, rel=1e-12
    )
    assert (run.control_period_s, run.physics_dt_s) == (ts, ts / run.sim.substeps)
    with Simulator(run) as sim:
        assert sim.stroke_m == run.kinematics.stroke_limit_m


def test_one_gravity_for_the_world_and_the_legs():
    """`leg_dynamics.gravity_m_per_s2` is the only gravity: the world falls at it, and the compliant
    legs stand on the Lagrangian leg's stiffness linearised under it."""
    flat = {k: v for k, v in default_parameters().items() if not k.startswith("node.")}
    moon = sim_config_from_params({**flat, "leg_dynamics.gravity_m_per_s2": 1.62})
    with Simulator(moon) as sim:
        sim.reset()
        assert sim.client.getPhysicsEngineParameters()["gravityAccelerationZ"] == -1.62
    leg = LegDynamics(
        moon.kinematics,
        moon.leg_dynamics,
        hinge.hinge_stiffnesses_nm_per_rad(moon.hinges),
        piezo.mass_kg(moon.piezo),
        piezo.series_stiffness_n_per_m(moon.piezo),
    )
    expected = 1.0 / np.diag(np.linalg.inv(leg.foot_stiffness("piezo")))
    np.testing.assert_allclose(leg_foot_stiffness_n_per_m(moon), expected, rtol=1e-12)
    earth = leg_foot_stiffness_n_per_m(SimConfig.from_config())
    assert not np.allclose(earth, expected, rtol=1e-6, atol=0.0)  # gravity reaches the legs
    assert "gravity_m_s2" not in {f.name for f in dataclasses.fields(SimParams)}


def test_divergence_raises_naming_tick():
    sim = Simulator(SimConfig.from_config(diverge_speed_m_per_s=1e-6))
    sim.reset()
    with pytest.raises(SimDivergedError, match="tick 1"):
        sim.step(np.zeros(8))
    sim.close()


def test_leg_model_follows_leg_compliance():
    """`sim.leg_compliance` picks the leg model at reset; rigid legs have no foot stiffness."""
    with Simulator() as sim:
        sim.reset()
        assert type(sim.legs) is CompliantLegs and len(sim.leg_foot_stiffness_n_per_m) == 2
    with Simulator(SimConfig.from_config(leg_compliance="rigid")) as sim:
        sim.reset()
        assert type(sim.legs) is RigidLegs and sim.leg_foot_stiffness_n_per_m is None
    with pytest.raises(ParameterError, match="sim.leg_compliance"):
        SimConfig.from_config(leg_compliance="soft")


def test_body_carries_its_computed_inertia():
    """Bullet holds the base's mass and inertia (a body without a collision shape starts with
    zero inertia; pybullet 3.2.7 drops localInertiaDiagonal passed with damping arguments)."""
    with Simulator() as sim:
        sim.reset()
        info = sim.client.getDynamicsInfo(sim.robot.body_id, -1)
        assert info[0] == sim.total_mass_kg
        np.testing.assert_allclose(info[2], sim.robot.base_inertia_kg_m2, rtol=1e-12)
