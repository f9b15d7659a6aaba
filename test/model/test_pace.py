"""The pace in closed form (pliobot_sim.model.pace), and against the simulator's first swing in
each leg model: the free side's fall, its landing and the landing's impulse, then the hops."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pliobot_control import trajectory
from pliobot_control.lab import judge
from pliobot_control.lab.core_loop import controller_for, run_core, simulator
from pliobot_control.lab.report.first_swing import first_swing
from pliobot_control.scenario import load_scenario
from pliobot_msgs_py.params import ParameterError
from pliobot_sim.model import contact, pace

G = 9.81
PERIOD_S = 0.025  # the paper's 40 Hz
LIFT_M = 1e-3  # config/controller.yaml's h


def _body(**changes):
    base = dict(
        mass_kg=1e-3,
        roll_inertia_kg_m2=2e-8,
        half_track_m=7e-3,
        com_height_m=10e-3,
        gravity_m_s2=G,
        leg_vertical_stiffness_n_per_m=30.0,
        leg_vertical_damping_n_s_per_m=0.05,
    )
    return pace.PaceBody(**{**base, **changes})


def test_a_point_mass_on_the_ground_line_falls_freely():
    """I = 0 and z = 0: the centre of mass, d from the line, falls at g (alpha = g / d) either
    way, so the free feet at 2 d fall g t^2 whatever d is."""
    for d in (3e-3, 7e-3, 13e-3):
        body = _body(roll_inertia_kg_m2=0.0, com_height_m=1e-12, half_track_m=d)
        for feet in pace.FEET:
            assert pace.tipping_acceleration_rad_s2(body, feet) == pytest.approx(G / d, rel=1e-9)
            assert pace.free_side_drop_m(body, 0.0125, feet) == pytest.approx(
                G * 0.0125**2, rel=1e-9
            )


def test_sliding_feet_drop_independent_of_size_and_height():
    """delta = g t^2 d^2 / (r_x^2 + d^2) for sliding support feet: the same for a robot twice
    the size (d and r_x doubled) and for any height; sticking feet fall less by
    (r_x^2 + d^2 + z^2) / (r_x^2 + d^2)."""
    body = _body()
    t = 0.0125
    r2 = body.roll_inertia_kg_m2 / body.mass_kg
    d = body.half_track_m
    sliding = pace.free_side_drop_m(body, t, "sliding")
    assert sliding == pytest.approx(G * t * t * d * d / (r2 + d * d), rel=1e-12)
    bigger = _body(half_track_m=2 * d, roll_inertia_kg_m2=4 * body.roll_inertia_kg_m2)
    assert pace.free_side_drop_m(bigger, t) == pytest.approx(sliding, rel=1e-12)
    assert pace.free_side_drop_m(_body(com_height_m=30e-3), t) == pytest.approx(sliding, rel=1e-12)
    z = body.com_height_m
    assert sliding / pace.free_side_drop_m(body, t, "sticking") == pytest.approx(
        (r2 + d * d + z * z) / (r2 + d * d), rel=1e-12
    )


def test_stance_feet_stick_within_static_friction():
    """The rule, and the paper's quintic stance (Eq. 45, T/2 at 40 Hz): its peak fore-aft
    acceleration (10 / sqrt(3)) S / (T/2)^2 is 7.5 g at S = 2 mm (sliding) and 0.75 g at the
    turns' S = 0.2 mm (sticking, with Table 5's mu_s = 1)."""
    body = _body(static_friction=1.0)
    assert pace.stance_feet(body, 0.99 * G) == "sticking"
    assert pace.stance_feet(body, -1.01 * G) == "sliding"
    phase = np.linspace(0.5, 1.0, 2001, endpoint=False)
    for step, feet in ((2e-3, "sliding"), (0.2e-3, "sticking")):
        peak = float(np.abs(trajectory.foot_acceleration(phase, step, PERIOD_S)[0]).max())
        assert peak == pytest.approx(10 / math.sqrt(3) * step / (PERIOD_S / 2) ** 2, rel=1e-4)
        assert pace.stance_feet(body, peak) == feet


@pytest.mark.parametrize("kind", ["quintic", "cycloid"])
def test_the_paper_lift_is_the_trajectorys(kind):
    """pace.paper_lift against pliobot_control.trajectory's lift (Eqs. 44-46), value and rate."""
    shape = pace.paper_lift(kind)
    for s in np.linspace(0.0, 0.999, 37):
        y = trajectory.foot_offset_derivative(0.5 * s, 0.0, 0, 1.0, kind, 1.0)[1]
        dy = trajectory.foot_offset_derivative(0.5 * s, 0.0, 1, 1.0, kind, 1.0)[1]
        assert shape(float(s)) == pytest.approx((float(y), 0.5 * float(dy)), abs=1e-12)


def test_the_landing_is_where_the_lift_meets_the_fall():
    body = _body()
    lift = pace.SwingLift(pace.paper_lift("quintic"), LIFT_M, PERIOD_S / 2)
    land = pace.landing(body, lift)
    y, dy = lift(land.time_s)
    assert y == pytest.approx(pace.free_side_drop_m(body, land.time_s), abs=1e-6)  # 1 us at < 1 m/s
    assert 0.0 < land.time_s < PERIOD_S / 2
    alpha = pace.tipping_acceleration_rad_s2(body)
    assert land.speed_m_per_s == pytest.approx(
        2 * body.half_track_m * alpha * land.time_s - dy, rel=1e-9
    )
    assert land.stroke_left_m == pytest.approx(y, rel=1e-12)
    # before it the feet are in the air all along (after leaving the ground)
    for t in np.linspace(0.1, 0.99, 30) * land.time_s:
        assert lift(float(t))[0] > pace.free_side_drop_m(body, float(t))


def test_the_bound_is_where_the_pressed_pair_carries_the_weight():
    body = _body()
    sigma = pace.no_flight_swing_fraction(body, pace.paper_lift(), LIFT_M, PERIOD_S)
    assert 0.0 < sigma < 0.5
    for s, sign in ((sigma - 2e-4, -1), (sigma + 2e-4, 1)):
        land = pace.landing(body, pace.SwingLift(pace.paper_lift(), LIFT_M, s * PERIOD_S))
        push = 2 * pace.pressed_force_n(body, land.stroke_left_m) - body.weight_n
        assert sign * push > 0.0
    # stiffer legs press harder: a shorter swing
    assert (
        pace.no_flight_swing_fraction(
            _body(leg_vertical_stiffness_n_per_m=120.0), pace.paper_lift(), LIFT_M, PERIOD_S
        )
        < sigma
    )


@pytest.mark.parametrize(
    "field, value",
    [
        ("mass_kg", 0.0),
        ("half_track_m", -1e-3),
        ("roll_inertia_kg_m2", math.nan),
        ("leg_vertical_stiffness_n_per_m", math.inf),
    ],
)
def test_bad_bodies_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        _body(**{field: value})


@pytest.fixture(scope="module", params=["piezo", "rigid"])
def swing(request):
    return first_swing(request.param)


def test_the_free_side_falls_as_sliding_feet_let_it(swing):
    """Until the landing, the free feet's height is the lift less the sliding fall,
    y(t) - d alpha t^2, within 0.1 mm, a tenth of the lift (the standing penetration, ~20 um,
    and with compliant legs the sole's relaxation from its standing rise of ~80 um; measured at
    most 60 um); the roll on the last tick before the landing is alpha t^2 / 2 within 10 %.
    Sticking feet would leave the feet 0.15 mm higher or more and the roll less than half
    (measured at 9 ms: 2.13 deg compliant, 2.28 rigid; sliding 2.27, sticking 0.90)."""
    body, lift, last = swing.body, swing.lift, swing.last_before
    assert last >= 7
    for t, heights in zip(swing.t_s[1 : last + 1], swing.free_heights_m[1 : last + 1]):
        gap = lift(float(t))[0] - pace.free_side_drop_m(body, float(t))
        np.testing.assert_allclose(heights, gap, atol=0.1e-3)
    assert swing.roll_before_rad == pytest.approx(swing.roll_closed_form_rad("sliding"), rel=0.10)
    assert swing.roll_closed_form_rad("sticking") < 0.5 * swing.roll_before_rad
    t = float(swing.t_s[last])
    sticky_gap = lift(t)[0] - pace.free_side_drop_m(body, t, "sticking")
    assert np.all(sticky_gap - swing.free_heights_m[last] > 0.15e-3)


def test_the_free_side_lands_when_the_closed_form_says(swing):
    """The first tick on which the free feet carry load again, after leaving the ground, is the
    one after t_L; the stance feet slide (the quintic's stance asks for 7.5 g fore-aft at
    S = 2 mm, friction gives mu_s g)."""
    assert swing.landed_at_s == pytest.approx(
        math.ceil(swing.landing.time_s / 1e-3) * 1e-3, abs=1e-9
    )
    stance = trajectory.foot_acceleration(
        np.linspace(0.5, 1.0, 501, endpoint=False), 2e-3, PERIOD_S
    )[0]
    assert pace.stance_feet(swing.body, float(np.abs(stance).max())) == "sliding"


def test_the_landing_impulse_is_the_reduced_models(swing):
    """The free pair's impulse from the landing to the last tick before the other pair's lift-off
    at T/2, measured from the body's momentum, against `landing_force`'s, within 25 % (measured:
    91 against 110 uN s compliant, 190 against 181 rigid). Its peak force per foot:
    compliant legs about twice the weight, the leg damper's c_z v_L at the touch; rigid legs an
    order of magnitude more (a 0.1 ms impact, which the tick-sampled forces miss)."""
    assert swing.impulse_n_s == pytest.approx(swing.model_impulse_n_s, rel=0.25)
    body, land = swing.body, swing.landing
    peak = swing.model_peak_force_n / body.weight_n
    if swing.leg_model == "piezo":
        assert 1.5 < peak < 4.0
        assert swing.model_peak_force_n >= body.leg_vertical_damping_n_s_per_m * land.speed_m_per_s
    else:
        assert peak > 10.0
        assert swing.free_forces_n.max() < swing.model_peak_force_n


@pytest.fixture(scope="module")
def our_bound():
    """sigma* of our robot with compliant legs at the paper's 40 Hz, quintic."""
    with simulator() as sim:
        body = pace.from_simulator(sim)
    assert body.half_track_m == pytest.approx(7e-3, abs=1e-12)  # config/body.yaml
    return pace.no_flight_swing_fraction(body, pace.paper_lift(), LIFT_M, PERIOD_S)


def _airborne(swing_fraction, leg_model="piezo"):
    scenario = load_scenario("open-pace-quintic")
    controller = {**scenario.controller, "swing_fraction": swing_fraction}
    scenario = dataclasses.replace(
        scenario,
        duration_s=1.0,
        controller=controller,
        sim={**scenario.sim, "sim.leg_compliance": leg_model},
    )
    run = run_core(scenario)
    assert run.completed, run.reason
    return judge.summarize(run.to_run_data(), scenario)["support_airborne_fraction"]


def test_the_simulated_pace_hops_at_the_papers_swing_and_not_within_the_bound(our_bound):
    """Open-loop pace, 1 s, compliant legs: in the air on a large share of its ticks at the
    paper's 1/2, never at sigma* (the rule is sufficient), nor at the overlapping stances'
    swing_fraction 0.3 above it (measured: the simulator's threshold lies between
    0.30 and 0.35; sigma* is 0.23)."""
    assert 0.15 < our_bound < 0.3
    assert _airborne(0.5) > 0.3
    assert _airborne(our_bound) == 0.0
    assert _airborne(0.3) == 0.0


def test_rigid_legs_press_the_ground_itself():
    """With rigid legs the downstroke still to come presses the contact law: sigma* is a few
    hundredths of the cycle, and the paper's swing hops."""
    with simulator({"sim.leg_compliance": "rigid"}) as sim:
        body = pace.from_simulator(sim)
    assert body.legs == "rigid"
    sigma = pace.no_flight_swing_fraction(body, pace.paper_lift(), LIFT_M, PERIOD_S)
    assert sigma < 0.15
    assert pace.pressed_force_n(body, 20e-6) == pytest.approx(
        contact.surface_contact_force_n(20e-6, body.contact), rel=1e-12
    )
    assert _airborne(0.5, "rigid") > 0.3


@pytest.mark.parametrize(
    "name",
    [
        "straight-pace-overlap",
        "steering-pace-overlap",
        "steering-pace-overlap-skid",
        "square-pace-overlap",
        "path-straight-pace-overlap",
    ],
)
def test_overlap_scenarios_swing_at_the_tested_fraction(name):
    scenario = load_scenario(name)
    config = scenario.controller_config()
    assert config.gait == "pace" and config.swing_fraction == 0.3
    assert not any(key.startswith("body.") or key.startswith("leg.") for key in scenario.sim)
    assert np.isclose(config.frequency_hz, 40.0)


def test_the_overlap_pace_drift_is_set_by_which_side_steps_first():
    """straight-pace-overlap, closed loop on psi_ref = 0, 2 s: the body drifts sideways while its
    yaw is held, and the same run with the gait started on the other side (the controller's time
    shifted by T/2; the setpoint 0 is mirror-invariant) is its mirror image, so the drift's sign
    is set by the start, not by the robot or the gait (both mirror-symmetric). Not chaotic, so the
    mirror holds over the whole run (the paper's pace would amplify the rounding errors)."""
    scenario = load_scenario("straight-pace-overlap")
    config = scenario.controller_config()
    period = 1.0 / config.frequency_hz
    runs = []
    for shift_s in (0.0, period / 2):
        with simulator(scenario.sim) as sim:
            state = sim.reset()
            controller = controller_for(config, sim.config)
            controller.reset(state.time_s + shift_s, state.actuator_position_m)
            rows = []
            for _ in range(2000):
                rates = controller.update(
                    state.time_s + shift_s, state.yaw_rad, 0.0, state.actuator_position_m
                )
                state = sim.step(rates)
                rows.append([*state.position_m, state.yaw_rad])
        runs.append(np.array(rows))
    a, b = runs
    assert abs(a[-1, 1]) > 1e-3 and a[-1, 0] > 0.1  # millimetres aside over ~12 cm
    assert np.degrees(np.abs(a[1000:, 3]).max()) < 0.2  # while the yaw is held
    np.testing.assert_allclose(a[:, [0, 2]], b[:, [0, 2]], rtol=0, atol=1e-7)
    np.testing.assert_allclose(a[:, [1, 3]], -b[:, [1, 3]], rtol=0, atol=1e-6)
