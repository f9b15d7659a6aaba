"""The run's guarantees are the runner's, not a scenario's: a scenario that sets the sim's
lockstep, readiness counts, recorder window or duration is refused in one line naming the key
(nothing starts), and the watchdog is armed from the start, so a run whose tick 0 never comes
ends as stalled, naming what the sim waits for (issue #28, items 4 and 5)."""

from __future__ import annotations

import pytest
import rclpy
import yaml

from pliobot_control.lab.graph import cli
from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load, node_parameters
from pliobot_control.lab.graph.watchdog import FIRST_TICK_ALLOWANCE_S
from pliobot_control.scenario import ScenarioError
from pliobot_msgs_py.ros import contract

SHORT = {"duration_s": 0.2, "mission": {"mode": "yaw_schedule"}}


def _scenario(tmp_path, sim) -> str:
    path = tmp_path / "guarantee.yaml"
    path.write_text(yaml.safe_dump({**SHORT, "sim": sim}))
    return str(path)


@pytest.mark.parametrize(
    "node",
    [
        {"lockstep": False},
        {"min_state_subscribers": 0},
        {"min_clock_subscribers": 0},
        {"duration_s": 3000.0},
        {"recorder_window_ticks": 0},
        {"gui": True},
    ],
)
def test_a_scenario_that_sets_a_guarantee_is_refused_naming_the_key(tmp_path, capsys, node):
    path = _scenario(tmp_path, {"node": node})
    (key,) = node
    with pytest.raises(ScenarioError, match=f"node.{key}: the run.s guarantees"):
        load(path)
    assert cli.main([path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"node.{key}" in err[0], err
    assert not rclpy.ok()  # nothing started


def test_the_runners_values_win_over_any_scenario_key(tmp_path):
    """Defence in depth: node_parameters drops a sim section's node.* keys, so even a Scenario
    built around the loader cannot set them."""
    scenario = load(_scenario(tmp_path, {"contact": {"static_friction": 0.8}}))
    scenario.sim["node.lockstep"] = False
    scenario.sim["node.duration_s"] = 3000.0
    params = node_parameters(scenario, record=None)["pliobot_sim"]
    assert params["node.duration_s"] == SHORT["duration_s"]
    assert params["contact.static_friction"] == 0.8
    assert "node.lockstep" not in params  # the node's own default (config/nodes.yaml) holds


def test_a_run_whose_tick_0_never_comes_is_ended_by_the_watchdog(
    tmp_path, ros_context, monkeypatch
):
    """The sim never finds its readers (as with min_*_subscribers: 0 before, which hung at tick
    0): the watchdog, armed from the start, ends the run after stall_s plus the first tick's
    allowance, as stalled (exit 3), naming the sim and what it waits for."""
    from pliobot_sim.sim_node import SimNode

    monkeypatch.setattr(SimNode, "_peers_ready", lambda self: False)
    stall_s = 0.5
    summary, _ = run_in_process(
        load(_scenario(tmp_path, {})), progress=None, context=ros_context, stall_s=stall_s
    )
    assert not summary.completed and summary.ticks == 0
    assert summary.stalled and "pliobot_sim (tick 0 never started:" in summary.stalled
    assert f"reader(s) of {contract.ACTUATOR_STATES.name}" in summary.stalled
    assert summary.wall_time_s >= stall_s + FIRST_TICK_ALLOWANCE_S
    assert summary.status == 3, summary.text()
