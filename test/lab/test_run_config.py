"""A run's configuration is built once, from the files and the scenario, and every value that
follows from it is computed from the configs in use: the controller's amplitude limit and the
legs' stroke limit from the run's piezo (the plant's), the control period from the run's timing,
in the core loop as in the node graph (whose controller gets the sim's robot parameters from the
runner)."""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from pliobot_control import controller_params
from pliobot_control.controller_node import ControllerNode
from pliobot_control.lab import core_loop
from pliobot_control.lab.graph.node_params import load, node_parameters
from pliobot_control.scenario import ScenarioError
from pliobot_msgs_py import recorder_node
from pliobot_msgs_py.params import load as load_declared
from pliobot_msgs_py.ros.ros_params import typed_parameters
from pliobot_msgs_py.timing import TimingParams
from pliobot_sim import config as sim_config
from pliobot_sim.model import piezo
from pliobot_sim.sim_node import SimNode


def _scenario(tmp_path, sim, controller=None, duration_s=0.01):
    path = tmp_path / "run.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "duration_s": duration_s,
                "controller": {"gait": "trot", **(controller or {})},
                "mission": {"mode": "open_loop", "left_step_m": 0.001, "right_step_m": 0.001},
                "sim": sim,
            }
        )
    )
    return load(path)


def _weak_piezo():
    """config/piezo.yaml's actuator, driven at half its maximum field, and the two strokes."""
    full = load_declared(piezo.PiezoParams)
    weak = dataclasses.replace(full, max_field_v_per_m=full.max_field_v_per_m / 2)
    return weak, piezo.free_stroke_m(full), piezo.free_stroke_m(weak)


def test_halving_the_field_moves_the_controllers_limit_with_the_plants_stroke(
    tmp_path, monkeypatch, ros_context
):
    """The issue's case: `sim: {piezo: {max_field_v_per_m: <half>}}` halves the plant's free
    stroke (Eq. 6 is linear in E3), and the legs' stroke limit and the controller's amplitude
    limit (stroke_fraction of it) follow, in the core loop and in the controller node built from
    the runner's parameters; before, both stayed at config/piezo.yaml's stroke."""
    weak, full_stroke, weak_stroke = _weak_piezo()
    assert weak_stroke == pytest.approx(full_stroke / 2, rel=1e-12)
    scenario = _scenario(tmp_path, {"piezo": {"max_field_v_per_m": weak.max_field_v_per_m}})
    fraction = scenario.controller_config().stroke_fraction
    built, original = [], core_loop.controller_for

    def recorded(config, run):  # the controller run_core builds, kept
        built.append((original(config, run), run))
        return built[-1][0]

    monkeypatch.setattr(core_loop, "controller_for", recorded)
    assert core_loop.run_core(scenario).completed
    ((core, run),) = built
    assert run.piezo == weak
    assert run.kinematics.stroke_limit_m == weak_stroke  # the legs' stroke limit
    assert core.leg.stroke_limit_m == core.plant.free_stroke_m == weak_stroke
    assert core.driving.amplitude_limit_m == fraction * weak_stroke
    with core_loop.simulator(scenario.sim) as sim:
        assert sim.stroke_m == weak_stroke  # where the plant clamps

    params = node_parameters(scenario, record=None)
    node = ControllerNode(
        context=ros_context,
        parameter_overrides=typed_parameters(
            controller_params.default_parameters(), params["pliobot_controller"]
        ),
    )
    try:
        assert node.leg.stroke_limit_m == node.plant.free_stroke_m == weak_stroke
        assert node.core.driving.amplitude_limit_m == fraction * weak_stroke
        assert node.leg.geometry == run.kinematics.geometry
    finally:
        node.destroy_node()
    sim_node = SimNode(
        context=ros_context,
        parameter_overrides=typed_parameters(
            sim_config.default_parameters(), params["pliobot_sim"]
        ),
    )
    try:
        assert sim_node.sim.stroke_m == weak_stroke
        assert sim_node.sim.config.kinematics.stroke_limit_m == weak_stroke
    finally:
        sim_node.destroy_node()


def test_the_control_period_is_the_runs_in_every_node(tmp_path):
    """`sim: {timing: {control_period_s: ...}}` sets Ts for the run: the runner gives it to the
    sim, the controller and the recorder (each declares timing.control_period_s), and the
    core loop's controller and plant step by it."""
    ts = 2.0 * load_declared(TimingParams).control_period_s
    scenario = _scenario(tmp_path, {"timing": {"control_period_s": ts}})
    params = node_parameters(scenario, record=str(tmp_path / "run.mcap"))
    for name in ("pliobot_sim", "pliobot_controller", "pliobot_recorder"):
        assert params[name]["timing.control_period_s"] == ts, name
    assert "timing.control_period_s" in recorder_node.default_parameters()
    with core_loop.simulator(scenario.sim) as sim:
        core = core_loop.controller_for(scenario.controller_config(), sim.config)
        assert sim.config.control_period_s == core.control_period_s == core.pid.ts == ts
    _, plant = controller_params.robot_configs(
        {**controller_params.default_parameters(), **params["pliobot_controller"]}
    )
    assert plant.control_period_s == ts


def test_the_gait_frequency_is_checked_against_the_runs_period(tmp_path):
    """Two ticks a gait cycle at least: a frequency the files' Ts allows is refused, naming
    it, when the scenario lengthens Ts past it."""
    ts = load_declared(TimingParams).control_period_s
    frequency = 0.4 / ts  # allowed at Ts, not at 2 Ts
    _scenario(tmp_path, {}, {"frequency_hz": frequency})
    with pytest.raises(ScenarioError, match=r"'controller.frequency_hz' = .* is outside \(0, "):
        _scenario(tmp_path, {"timing": {"control_period_s": 2 * ts}}, {"frequency_hz": frequency})
