"""Scenario files and the mission core: checked before anything starts, setpoints in sim time."""

import dataclasses
import math

import pytest

from pliobot_control.mission import MissionCore
from pliobot_control.scenario import (
    SCENARIO_DIR,
    ScenarioError,
    load_scenario,
    resolve,
    scenario_from_dict,
)

PAPER_SCENARIOS = (
    "open-pace-quintic",
    "open-pace-cycloid",
    "open-trot-quintic",
    "open-trot-cycloid",
    "turn-left",
    "turn-right",
    "turn-in-place",
    "straight",
    "steering",
    "square",
    "circle",
)


def _doc(**mission):
    return {"duration_s": 3.0, "mission": mission or {"mode": "yaw_schedule"}}


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_every_paper_scenario_loads(name):
    scenario = load_scenario(name)
    assert scenario.name == name and scenario.duration_s > 0
    assert scenario.controller_config().frequency_hz == 40.0


def test_paper_setups_are_what_the_paper_says():
    steering = load_scenario("steering")
    assert steering.controller_config().kp_m_per_deg == 4e-5
    assert [y for _, y in steering.mission.yaw_schedule_deg] == [0, 30, 60, 90, 120, 150, 180]
    assert load_scenario("turn-left").mission.left_step_m == pytest.approx(0.0002)
    assert load_scenario("turn-in-place").mission.right_step_m == pytest.approx(-0.002)
    assert load_scenario("circle").mission.yaw_rate_deg_s == 20.0
    assert load_scenario("open-trot-cycloid").controller_config().gait == "trot"


def test_skid_compensated_steering_takes_eta_from_the_body_geometry():
    """steering-trot-skid differs from steering-trot only by turn_efficiency: sliding_diagonal,
    resolved to turning.skid_efficiency of the scenario's body (0.434 for config/body.yaml), and
    following the body when a scenario (or a sensitivity variant) moves the feet."""
    from pliobot_control.lab.robustness import feet_at_x
    from pliobot_control.scenario import track_and_wheelbase_m
    from pliobot_msgs_py.params import config_files, load_params
    from pliobot_sim.model.turning import skid_efficiency

    skid, plain = load_scenario("steering-trot-skid"), load_scenario("steering-trot")
    eta = skid.controller_config().turn_efficiency
    assert eta == pytest.approx(skid_efficiency(*track_and_wheelbase_m()), rel=1e-12)
    assert eta == pytest.approx(14.0**2 / (14.0**2 + 16.0**2), rel=1e-9)
    assert skid.controller_config() == dataclasses.replace(
        plain.controller_config(), turn_efficiency=eta
    )
    assert skid.mission == plain.mission and skid.duration_s == plain.duration_s
    body = load_params(config_files("body"))
    assert dict(feet_at_x(8e-3)) == pytest.approx(  # our robot's feet are at x = +-8 mm
        {k: body[k] for k in ("body.leg_mount_front_x_m", "body.leg_mount_rear_x_m")}, abs=1e-15
    )
    feet_6mm = dataclasses.replace(skid, sim=dict(feet_at_x(6e-3)))
    assert feet_6mm.controller_config().turn_efficiency == pytest.approx(196 / (196 + 144))
    with pytest.raises(ScenarioError, match="turn_efficiency"):
        scenario_from_dict({"duration_s": 1.0, "controller": {"turn_efficiency": "sliding"}})


@pytest.mark.parametrize(
    "document, fragment",
    [
        ({"duration_s": 1.0, "bogus": 1}, "unknown key(s) bogus"),
        ({"mission": {}}, "'duration_s' is required"),
        ({"duration_s": -1.0}, "'duration_s' = -1.0"),
        ({"duration_s": float("nan")}, "'duration_s' = nan"),
        ({"duration_s": 1.0, "gains": "fast"}, "'gains' = 'fast'"),
        ({"duration_s": 1.0, "controller": {"kp": 1.0}}, "controller.kp"),
        ({"duration_s": 1.0, "controller": {"frequency_hz": -40.0}}, "frequency_hz"),
        ({"duration_s": 1.0, "controller": {"gait": "gallop"}}, "'controller.gait' = 'gallop'"),
        ({"duration_s": 1.0, "mission": {"mode": "fly"}}, "'mission.mode' = 'fly'"),
        (
            {"duration_s": 1.0, "mission": {"mode": "yaw_rate", "yaw_rate_deg_s": 1e4}},
            "mission.yaw_rate_deg_s",
        ),
        (
            {"duration_s": 1.0, "mission": {"yaw_schedule_deg": [[1.0, 0.0], [0.5, 9.0]]}},
            "mission.yaw_schedule_deg[1]",
        ),
        ({"duration_s": 1.0, "mission": {"mode": "path"}}, "'mission.waypoints_m' is empty"),
        (
            {"duration_s": 1.0, "mission": {"mode": "open_loop", "left_step_m": 0.5}},
            "mission.left_step_m",
        ),
        ({"duration_s": 1.0, "mission": {"mode": "yaw_schedule", "speed": 3}}, "mission.speed"),
        (
            {"duration_s": 1.0, "mission": {"mode": "path", "waypoints_m": [[0.0, 0.0]] * 10_001}},
            "'mission.waypoints_m' has 10001 waypoints, more than the 10000 a path may have",
        ),
        (
            {
                "duration_s": 1.0,
                "mission": {"mode": "path", "waypoints_m": [[0.0, 0.0], [0.1, 1e3]]},
            },
            "'mission.waypoints_m[1]' = 1000.0 is outside [-100, 100]",
        ),
    ],
)
def test_bad_scenarios_refused_naming_the_key(document, fragment):
    with pytest.raises(ScenarioError) as error:
        scenario_from_dict(document, name="bad")
    assert fragment in str(error.value)


def test_unknown_scenario_name_lists_the_known_ones():
    with pytest.raises(ScenarioError, match="straight"):
        resolve("no-such-scenario")
    assert resolve("square") == SCENARIO_DIR / "square.yaml"


def test_sim_overrides_go_through_the_validator():
    def refuse(overrides):
        if "sim.substeps" in overrides:
            raise ValueError("parameter 'sim.substeps' refused")

    with pytest.raises(ScenarioError, match="sim.substeps"):
        scenario_from_dict(
            {"duration_s": 1.0, "sim": {"sim": {"substeps": 0}}}, validate_sim=refuse
        )


def test_yaw_schedule_holds_each_step():
    scenario = load_scenario("square")
    core = MissionCore(scenario.mission, scenario.duration_s)
    assert core.yaw_setpoint_rad(0.0) == 0.0
    assert core.yaw_setpoint_rad(2.999) == 0.0
    assert core.yaw_setpoint_rad(3.0) == pytest.approx(math.pi / 2)
    assert core.yaw_setpoint_rad(6.5) == pytest.approx(-math.pi)  # 180 deg wraps to -180
    assert core.yaw_setpoint_rad(11.0) == pytest.approx(-math.pi / 2)  # 270 deg = -90 deg
    assert not core.done(11.999) and core.done(12.0)


def test_yaw_rate_ramps_and_wraps():
    scenario = load_scenario("circle")
    core = MissionCore(scenario.mission, scenario.duration_s)
    assert core.yaw_setpoint_rad(1.0) == pytest.approx(math.radians(20.0))
    assert core.yaw_setpoint_rad(9.5) == pytest.approx(math.radians(190.0 - 360.0))
    assert abs(core.yaw_setpoint_rad(18.0)) < 1e-12


def test_open_loop_has_no_yaw_setpoint():
    core = MissionCore(load_scenario("turn-left").mission, 5.0)
    assert not core.publishes_yaw
    with pytest.raises(ValueError, match="no yaw setpoint"):
        core.yaw_setpoint_rad(0.0)


def test_a_bare_sim_field_is_refused_with_the_section_it_belongs_to(tmp_path):
    from pliobot_control.lab.graph.node_params import load

    path = tmp_path / "bare.yaml"
    path.write_text("duration_s: 1.0\nsim: {leg_damping_ratio: 0.3}\n")
    with pytest.raises(
        ScenarioError,
        match=r"'leg_damping_ratio' is 'sim.leg_damping_ratio' "
        r"\(write it as sim: \{sim: \{leg_damping_ratio",
    ):
        load(path)
    path.write_text("duration_s: 1.0\nsim: {sim: {leg_damping_ratio: 0.3}}\n")
    assert load(path).sim == {"sim.leg_damping_ratio": 0.3}
