"""The pace hop rule (pliobot_sim.model.pace) in closed form and against the simulator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pliobot_control.lab import judge
from pliobot_control.lab.core_loop import run_core, simulator
from pliobot_control.scenario import load_scenario
from pliobot_msgs_py.params import ParameterError
from pliobot_sim.model import pace

G = 9.81


def _body(**changes):
    base = dict(mass_kg=1e-3, roll_inertia_kg_m2=2e-8, half_track_m=7e-3, com_height_m=10e-3,
                leg_vertical_stiffness_n_per_m=30.0, gravity_m_s2=G)
    return pace.PaceBody(**{**base, **changes})


def test_a_point_mass_on_the_ground_line_falls_freely():
    """I = 0 and z = 0: the centre of mass, d from the line, falls at g (alpha = g / d), so the
    free feet at 2 d fall g t^2 whatever d is."""
    for d in (3e-3, 7e-3, 13e-3):
        body = _body(roll_inertia_kg_m2=0.0, com_height_m=1e-12, half_track_m=d)
        assert pace.tipping_acceleration_rad_s2(body) == pytest.approx(G / d, rel=1e-9)
        assert pace.free_side_drop_m(body, 0.0125) == pytest.approx(G * 0.0125**2, rel=1e-9)


def test_the_bound_is_where_the_pressed_legs_carry_the_weight():
    body = _body()
    period = 0.025
    sigma = pace.no_flight_swing_fraction(body, period)
    delta = pace.free_side_drop_m(body, sigma * period)
    assert 2 * body.leg_vertical_stiffness_n_per_m * delta == pytest.approx(body.mass_kg * G,
                                                                           rel=1e-12)
    # a higher centre of mass or more roll inertia tips slower and allows a longer swing
    assert pace.no_flight_swing_fraction(_body(com_height_m=20e-3), period) > sigma
    assert pace.no_flight_swing_fraction(_body(roll_inertia_kg_m2=1e-7), period) > sigma
    # halving the period doubles the fraction (the same swing time)
    assert pace.no_flight_swing_fraction(body, period / 2) == pytest.approx(2 * sigma, rel=1e-12)


@pytest.mark.parametrize("field, value", [("mass_kg", 0.0), ("half_track_m", -1e-3),
                                          ("roll_inertia_kg_m2", math.nan),
                                          ("leg_vertical_stiffness_n_per_m", math.inf)])
def test_bad_bodies_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        _body(**{field: value})


def test_rigid_legs_have_no_hop_rule():
    with simulator({"sim.leg_compliance": "rigid"}) as sim:
        with pytest.raises(ValueError, match="rigid legs"):
            pace.from_simulator(sim)


@pytest.fixture(scope="module")
def our_bound():
    """sigma* of config/body.yaml's robot at the paper's 40 Hz."""
    with simulator() as sim:
        body = pace.from_simulator(sim)
    assert body.half_track_m == pytest.approx(7e-3, abs=1e-12)      # config/body.yaml
    return pace.no_flight_swing_fraction(body, 1.0 / 40.0)


def _airborne(swing_fraction):
    scenario = load_scenario("open-pace-quintic")
    controller = {**scenario.controller, "swing_fraction": swing_fraction}
    scenario = dataclasses.replace(scenario, duration_s=1.0, controller=controller)
    run = run_core(scenario)
    assert run.completed, run.reason
    return judge.summarize(run.to_run_data(), scenario)["support_airborne_fraction"]


def test_the_simulated_pace_hops_above_the_bound_and_not_at_it(our_bound):
    """Open-loop pace, 1 s: in the air on a large share of its ticks at the paper's 1/2 and at
    1.15 sigma*, never at sigma* (the rule is sufficient: the simulator's threshold lies between
    sigma* and 1.15 sigma*)."""
    assert 0.25 < our_bound < 0.4
    assert _airborne(0.5) > 0.3
    assert _airborne(1.15 * our_bound) > 0.1
    assert _airborne(our_bound) == 0.0


@pytest.mark.parametrize("name", ["straight-pace-overlap", "steering-pace-overlap",
                                  "steering-pace-overlap-skid", "square-pace-overlap",
                                  "path-straight-pace-overlap"])
def test_overlap_scenarios_swing_within_their_bodys_bound(name, our_bound):
    scenario = load_scenario(name)
    config = scenario.controller_config()
    assert config.gait == "pace" and config.swing_fraction <= our_bound
    assert not any(key.startswith("body.") or key.startswith("leg.") for key in scenario.sim)
    assert np.isclose(config.frequency_hz, 40.0)


def test_the_overlap_pace_drift_is_set_by_which_side_steps_first():
    """straight-pace-overlap, closed loop on psi_ref = 0, 2 s: the body drifts sideways while its
    yaw is held, and the same run with the gait started on the other side (the controller's time
    shifted by T/2; the setpoint 0 is mirror-invariant) is its mirror image, so the drift's sign
    is set by the start, not by the robot or the gait (both mirror-symmetric). Not chaotic, so the
    mirror holds over the whole run (the paper's pace would amplify the rounding errors)."""
    from pliobot_control.controller import LocomotionController

    scenario = load_scenario("straight-pace-overlap")
    config = scenario.controller_config()
    period = 1.0 / config.frequency_hz
    runs = []
    for shift_s in (0.0, period / 2):
        with simulator(scenario.sim) as sim:
            state = sim.reset()
            controller = LocomotionController(config, sim.config.kinematics)
            controller.reset(state.time_s + shift_s, state.actuator_position_m)
            rows = []
            for _ in range(2000):
                rates = controller.update(state.time_s + shift_s, state.yaw_rad, 0.0,
                                          state.actuator_position_m)
                state = sim.step(rates)
                rows.append([*state.position_m, state.yaw_rad])
        runs.append(np.array(rows))
    a, b = runs
    assert abs(a[-1, 1]) > 1e-3 and a[-1, 0] > 0.1                # 1.9 mm aside over 11.6 cm
    assert np.degrees(np.abs(a[1000:, 3]).max()) < 0.2            # while the yaw is held
    np.testing.assert_allclose(a[:, [0, 2]], b[:, [0, 2]], rtol=0, atol=1e-7)
    np.testing.assert_allclose(a[:, [1, 3]], -b[:, [1, 3]], rtol=0, atol=1e-6)
