"""The cores alone (pliobot_control.lab.core_loop) against the node graph in one process: the same
ticks, the same numbers, so the same pose stream bit for bit. This is what shows the nodes are
thin: they add transport, not behaviour."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from pliobot_control.lab.core_loop import run_core
from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load
from pliobot_control.lab.judge import summarize
from pliobot_control.lab.recording import load_run
from pliobot_control.lab.robustness import crank_arm
from pliobot_msgs_py.mcap_io import read_ros2_messages
from pliobot_msgs_py.ros import contract


def _scenario(tmp_path, name, duration_s, mission, gait="trot", sim=None):
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "duration_s": duration_s,
                "controller": {"gait": gait, "trajectory": "quintic"},
                "mission": mission,
                **({"sim": sim} if sim else {}),
            }
        )
    )
    return load(path)


@pytest.mark.parametrize(
    "name, mission",
    [
        ("yaw_steps", {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [0.1, 20.0]]}),
        ("yaw_ramp", {"mode": "yaw_rate", "yaw_rate_deg_s": 40.0}),
        ("open", {"mode": "open_loop", "left_step_m": 0.0005, "right_step_m": 0.0015}),
    ],
)
def test_core_loop_gives_the_graphs_pose_stream_bit_for_bit(tmp_path, ros_context, name, mission):
    scenario = _scenario(tmp_path, name, 0.25, mission)
    record = tmp_path / f"{name}.mcap"
    summary, _ = run_in_process(scenario, str(record), progress=None, context=ros_context)
    assert summary.completed, summary.reason
    graph = [
        (
            m.pose.pose.position.x,
            m.pose.pose.position.y,
            m.pose.pose.position.z,
            m.pose.pose.orientation.z,
            m.pose.pose.orientation.w,
        )
        for _, _, m in read_ros2_messages(record, [contract.ODOM.name])
    ]
    core = run_core(scenario)
    assert core.completed, core.reason
    ours = [
        tuple(p) + (q[2], q[3])
        for p, q in zip(core.position_m.tolist(), core.orientation_xyzw.tolist())
    ]
    assert len(ours) == len(graph) == summary.ticks + 1
    assert ours == graph  # exact: the same floats, tick by tick
    # and the robot did move, so equality is not of two standing robots
    assert np.hypot(*np.subtract(ours[-1][:2], ours[0][:2])) > 5e-3
    # the feet as well: the ground's normal forces and the soles' heights, tick by tick
    feet = [
        (tuple(m.effort), tuple(m.position))
        for _, _, m in read_ros2_messages(record, [contract.FOOT_CONTACTS.name])
    ]
    assert feet == [
        (tuple(f), tuple(h))
        for f, h in zip(core.foot_normal_force_n.tolist(), core.foot_height_m.tolist())
    ]


def test_a_scenarios_leg_override_reaches_the_controller_too(tmp_path, ros_context):
    """A scenario that changes the legs (here the transmission lm, sim: {leg: ...}) changes
    them for the controller's inverse kinematics as well as for the sim, in the graph as in the
    core loop (which takes the sim's kinematics): the streams still agree exactly. Before the
    runner forwarded leg.* to the controller, its IK used config/leg.yaml while the sim's legs
    were the scenario's."""
    legs = {key.removeprefix("leg."): value for key, value in crank_arm(0.5e-3)}
    scenario = _scenario(
        tmp_path,
        "legs",
        0.25,
        {"mode": "open_loop", "left_step_m": 0.001, "right_step_m": 0.001},
        sim={"leg": legs},
    )
    record = tmp_path / "legs.mcap"
    summary, _ = run_in_process(scenario, str(record), progress=None, context=ros_context)
    assert summary.completed, summary.reason
    graph = [
        (m.pose.pose.position.x, m.pose.pose.position.y)
        for _, _, m in read_ros2_messages(record, [contract.ODOM.name])
    ]
    assert [tuple(p[:2]) for p in run_core(scenario).position_m.tolist()] == graph


def test_core_loop_follows_a_path_like_the_graph(tmp_path, ros_context):
    """Path mode: the controller node receives the (latched) path before tick 0 in one process,
    so here too the streams agree exactly."""
    scenario = _scenario(
        tmp_path,
        "path",
        0.25,
        {"mode": "path", "waypoints_m": [[0.0, 0.0], [0.01, 0.0], [0.02, 0.01]]},
    )
    record = tmp_path / "path.mcap"
    summary, _ = run_in_process(scenario, str(record), progress=None, context=ros_context)
    assert summary.completed, summary.reason
    graph = [
        (m.pose.pose.position.x, m.pose.pose.position.y)
        for _, _, m in read_ros2_messages(record, [contract.ODOM.name])
    ]
    core = run_core(scenario)
    assert [tuple(p[:2]) for p in core.position_m.tolist()] == graph


@pytest.mark.parametrize(
    "name, mission",
    [
        ("steps", {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [0.1, 20.0]]}),
        (
            "path",
            {
                "mode": "path",
                "waypoints_m": [[0.0, 0.0], [0.01, 0.0], [0.01, 0.01]],
                "closed": True,
            },
        ),
    ],
)
def test_core_run_is_judged_like_its_recording(tmp_path, ros_context, name, mission):
    """judge.summarize of a core run (CoreRun.to_run_data) equals that of the graph's
    recording of the same scenario, metric for metric (diagnostic counts aside: a core run
    has none)."""
    scenario = _scenario(tmp_path, name, 0.3, mission)
    record = tmp_path / f"{name}.mcap"
    summary, _ = run_in_process(scenario, str(record), progress=None, context=ros_context)
    assert summary.completed, summary.reason
    recorded = summarize(load_run(record), scenario)
    ours = summarize(run_core(scenario).to_run_data(), scenario)
    recorded = {k: v for k, v in recorded.items() if not k.startswith("diagnostics_")}
    ours = {k: v for k, v in ours.items() if not k.startswith("diagnostics_")}
    assert ours.keys() == recorded.keys()
    for key in recorded:
        a, b = ours[key], recorded[key]
        assert (a == b) or (isinstance(a, float) and np.isnan(a) and np.isnan(b)), key
