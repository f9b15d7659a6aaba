"""The node graph spun in-process: lockstep runs, recordings, refusals, determinism.

Each test gets a private rclpy Context (conftest `ros_context`) and spins an executor until a
predicate holds or a deadline passes; no fixed sleeps. Runs are short (tenths of a second of
sim time); full-length runs live in the report and benchmarks.
"""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
import pytest
import yaml
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter

from pliobot_control.lab.graph import processes
from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load
from pliobot_control.lab.graph.processes import run_processes
from pliobot_msgs_py.mcap_io import read_ros2_messages
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import array_to_joint_state, time_to_ns


def _scenario(tmp_path, name="short", duration_s=0.06, **mission):
    document = {
        "duration_s": duration_s,
        "controller": {"gait": "pace", "trajectory": "quintic"},
        "mission": mission
        or {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [0.03, 10.0]]},
    }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document))
    return load(path)


def _spin_until(executor, predicate, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    while not predicate() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return predicate()


def test_short_closed_loop_run_records_every_topic_one_command_per_tick(tmp_path, ros_context):
    scenario = _scenario(tmp_path)
    record = tmp_path / "short.mcap"
    summary, nodes = run_in_process(
        scenario, record=str(record), progress=None, context=ros_context
    )
    assert summary.completed, summary.reason
    ticks = round(scenario.duration_s / 1e-3)
    assert summary.ticks == ticks

    messages = list(read_ros2_messages(record))
    topics = Counter(topic for topic, _, _ in messages)
    for topic in contract.TOPICS:
        if topic.name != contract.PATH.name:  # a path is published in path mode only
            assert topics[topic.name] > 0, topic.name
    # As many messages of each sim topic as the sim published (tick 0 .. tick N).
    for name, count in summary.published.items():
        if name == contract.DIAGNOSTICS.name:  # shared with the mission: at least the sim's
            assert topics[name] >= count
        else:
            assert topics[name] == count, name
    assert topics[contract.CLOCK.name] == ticks + 1
    # One command per published state, answering ticks 0 .. N in order (the sim steps on the
    # first N; the answer to the final state arrives after the duration is reached).
    stamps = [
        time_to_ns(m.header.stamp) for t, _, m in messages if t == contract.ACTUATOR_RATES.name
    ]
    assert stamps == [k * 1_000_000 for k in range(ticks + 1)]
    clock = [time_to_ns(m.clock) for t, _, m in messages if t == contract.CLOCK.name]
    assert all(b > a for a, b in zip(clock, clock[1:]))
    # One setpoint per tick from the mission, stamped with its tick, switching at 0.03 s.
    setpoints = [m for t, _, m in messages if t == contract.YAW_SETPOINT.name]
    assert [time_to_ns(m.header.stamp) for m in setpoints] == [
        k * 1_000_000 for k in range(ticks + 1)
    ]
    values = [m.vector.z for m in setpoints]
    assert values[29] == 0.0 and values[30] == pytest.approx(math.radians(10.0))


def test_two_in_process_runs_are_bit_identical(tmp_path, ros_context):
    scenario = _scenario(tmp_path, duration_s=0.05)
    poses = []
    for i in range(2):
        record = tmp_path / f"run{i}.mcap"
        summary, _ = run_in_process(
            scenario, record=str(record), progress=None, context=ros_context
        )
        assert summary.completed
        poses.append(
            [
                (m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.orientation.z)
                for t, _, m in read_ros2_messages(record, [contract.ODOM.name])
            ]
        )
    assert len(poses[0]) == 51
    assert poses[0] == poses[1]


def _bare_sim(ros_context, **node_params):
    from pliobot_sim.sim_node import SimNode

    overrides = [Parameter(f"node.{k}", value=v) for k, v in node_params.items()]
    return SimNode(context=ros_context, parameter_overrides=overrides)


def test_sim_without_controller_waits_and_reports_but_never_steps(ros_context):
    """Lockstep: no wall time stands in for a command. Past node.command_timeout_s the wait is
    reported (once per tick, a counted timeout) and the sim goes on waiting at tick 0."""
    sim = _bare_sim(ros_context, min_state_subscribers=0, command_timeout_s=0.1)
    import rclpy

    probe = rclpy.create_node("probe", context=ros_context)
    reports = []
    probe.create_subscription(
        contract.DIAGNOSTICS.msg_type,
        contract.DIAGNOSTICS.name,
        lambda m: reports.extend(m.status),
        contract.DIAGNOSTICS.qos,
    )
    executor = EventsExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(probe)
    try:
        assert _spin_until(
            executor,
            lambda: any(
                "waiting for the command of the tick from pliobot_controller" in s.message
                for s in reports
            ),
            timeout_s=10.0,
        )
        t0 = time.monotonic()
        _spin_until(executor, lambda: time.monotonic() - t0 > 0.3)  # three timeouts' worth more
        assert sim.state.tick == 0 and sim.timeouts == 1
    finally:
        executor.shutdown()
        probe.destroy_node()
        sim.destroy_node()


def _commander(ros_context, plan, good):
    """A node named as the graph's controller that answers each state with the commands `plan`
    gives for it (a list of kinds per tick: the last one good, the others malformed or stamped
    wrong). Returns (node, sent kinds)."""
    import rclpy

    commander = rclpy.create_node(contract.GRAPH_NODES["controller"], context=ros_context)
    pub = commander.create_publisher(
        contract.ACTUATOR_RATES.msg_type, contract.ACTUATOR_RATES.name, contract.ACTUATOR_RATES.qos
    )
    sent = []

    def answer(state_msg):
        tick = time_to_ns(state_msg.header.stamp) // 1_000_000
        for kind in plan(tick):
            msg = array_to_joint_state(velocity=good(tick))
            msg.header.stamp.sec = state_msg.header.stamp.sec  # a copy: edited below
            msg.header.stamp.nanosec = state_msg.header.stamp.nanosec
            if kind == "nan":
                msg.velocity[3] = math.nan
            elif kind == "wrong_name":
                msg.name[5] = "leg3_p9"
            elif kind == "short":
                msg.velocity = list(good(tick)[:7])
            elif kind in ("stale", "duplicate"):  # two ticks back; the last one applied
                back = 2 if kind == "stale" else 1
                if tick < back:
                    continue
                msg.header.stamp.nanosec = (tick - back) * 1_000_000
            elif kind == "future":
                msg.header.stamp.nanosec = (tick + 5) * 1_000_000
            elif kind == "off_grid":
                msg.header.stamp.nanosec += 1
            sent.append(kind)
            pub.publish(msg)

    commander.create_subscription(
        contract.ACTUATOR_STATES.msg_type,
        contract.ACTUATOR_STATES.name,
        answer,
        contract.ACTUATOR_STATES.qos,
    )
    return commander, sent


def test_refused_and_misstamped_commands_change_nothing(ros_context):
    """Each tick gets bad commands first (NaN, an unknown name, too few values, stale, future,
    off the tick grid), then its good one: the sim steps once per tick, on the good one only,
    so its state is bit for bit that of a Simulator stepped with the good commands alone."""
    from pliobot_control.lab.core_loop import simulator

    bad = ["nan", "wrong_name", "short", "stale", "future", "off_grid", "duplicate"]
    ticks = 8

    def good(tick):
        return np.linspace(-1e-3, 2e-3, 8) * ((tick % 3) - 1)

    sim = _bare_sim(
        ros_context, min_state_subscribers=1, command_timeout_s=30.0, duration_s=ticks * 1e-3
    )
    commander, sent = _commander(ros_context, lambda tick: [bad[tick % len(bad)], "good"], good)
    import rclpy

    probe = rclpy.create_node("probe", context=ros_context)
    reports = []
    probe.create_subscription(
        contract.DIAGNOSTICS.msg_type,
        contract.DIAGNOSTICS.name,
        lambda m: reports.extend(m.status),
        contract.DIAGNOSTICS.qos,
    )
    executor = EventsExecutor(context=ros_context)
    for node in (sim, commander, probe):
        executor.add_node(node)
    try:
        assert _spin_until(
            executor, lambda: sim.done and any(s.message == "duration reached" for s in reports)
        )
        counts = sim.tally.counts
        kinds = [bad[t % len(bad)] for t in range(ticks)]  # tick 7: nan again
        assert counts["refused"] == sum(
            k in ("nan", "wrong_name", "short", "off_grid") for k in kinds
        )
        assert [counts[k] for k in ("stale", "future", "duplicate")] == [1, 1, 1]
        assert counts["timeouts"] == 0 and sim.state.tick == ticks
        text = " | ".join(s.message for s in reports)
        assert "field 'velocity' of 'leg2_p2' is nan" in text
        assert "unknown name 'leg3_p9'" in text
        assert "field 'velocity' has 7 values for 8 names" in text
    finally:
        executor.shutdown()
        for node in (probe, commander, sim):
            node.destroy_node()
    reference = simulator()
    try:
        reference.reset()
        for tick in range(ticks):
            state = reference.step(good(tick))
    finally:
        reference.close()
    assert sim.state.position_m.tolist() == state.position_m.tolist()
    assert sim.state.orientation_xyzw.tolist() == state.orientation_xyzw.tolist()
    assert sim.state.actuator_position_m.tolist() == state.actuator_position_m.tolist()


def test_in_process_and_processes_runs_end_within_1_mm(tmp_path, ros_context):
    scenario = _scenario(tmp_path, name="short_processes", duration_s=0.06)
    in_process, _ = run_in_process(scenario, progress=None, context=ros_context)
    separate = run_processes(scenario, progress=None, max_wall_s=120.0)
    assert in_process.completed and separate.completed, separate.reason
    gap = math.dist(in_process.final_position_m[:2], separate.final_position_m[:2])
    assert gap < 1e-3
    assert separate.ticks == in_process.ticks


def test_a_processes_run_whose_node_dies_names_it_with_its_status(tmp_path, monkeypatch):
    """The controller refuses its gain and exits with status 2 before the run starts: the
    summary says which node and how, not only that the node processes ended."""
    scenario_parameters = processes.node_parameters

    def refused_gain(*args, **kwargs):
        params = scenario_parameters(*args, **kwargs)
        params["pliobot_controller"]["controller.kp_m_per_deg"] = -1.0
        return params

    monkeypatch.setattr(processes, "node_parameters", refused_gain)
    summary = run_processes(_scenario(tmp_path, name="dies"), progress=None, max_wall_s=120.0)
    assert not summary.completed
    assert summary.reason == "pliobot_controller exited with status 2"
    assert summary.text().splitlines()[0] == (
        "scenario dies: FAILED (pliobot_controller exited with status 2)"
    )


def test_processes_recording_holds_every_message(tmp_path):
    """A recorder in its own process falls behind the run at times; none of it may be lost
    (its readers keep recorder_node.READER_DEPTH; at the contract's 100 a 2 s run lost up to 12
    setpoints). One second of sim time: 1001 of each per-tick topic."""
    scenario = _scenario(tmp_path, name="processes_record", duration_s=1.0)
    record = tmp_path / "p.mcap"
    summary = run_processes(scenario, str(record), progress=None, max_wall_s=120.0)
    assert summary.completed, summary.reason
    messages = list(read_ros2_messages(record))
    counts = Counter(topic for topic, _, _ in messages)
    per_tick = contract.PER_TICK_TOPICS
    # Which ones, if any are lost: log times (sim time) of the first and last of each topic,
    # and the setpoints' values (0 deg until 0.03 s, then 10 deg: 30 zeros expected).
    where = {
        t.name: (
            min(ns for topic, ns, _ in messages if topic == t.name),
            max(ns for topic, ns, _ in messages if topic == t.name),
        )
        for t in per_tick
        if counts[t.name]
    }
    zeros = sum(
        1 for topic, _, m in messages if topic == contract.YAW_SETPOINT.name and m.vector.z == 0.0
    )
    assert {t.name: counts[t.name] for t in per_tick} == {
        t.name: summary.ticks + 1 for t in per_tick
    }, (where, zeros)
    assert summary.recorded == dict(counts)  # the summary counts what the file holds


def _controller_probe(ros_context, name=contract.GRAPH_NODES["sim"]):
    """A node standing in for the sim (named as the graph's, so the controller obeys it): it
    hears the controller's reports and commands and publishes odometry and actuator states to
    it. Returns (probe, reports, commands, odom_pub, state_pub)."""
    import rclpy

    probe = rclpy.create_node(name, context=ros_context)
    reports, commands = [], []
    probe.create_subscription(
        contract.DIAGNOSTICS.msg_type,
        contract.DIAGNOSTICS.name,
        lambda m: reports.extend(m.status),
        contract.DIAGNOSTICS.qos,
    )
    probe.create_subscription(
        contract.ACTUATOR_RATES.msg_type,
        contract.ACTUATOR_RATES.name,
        commands.append,
        contract.ACTUATOR_RATES.qos,
    )
    odom_pub = probe.create_publisher(contract.ODOM.msg_type, contract.ODOM.name, contract.ODOM.qos)
    state_pub = probe.create_publisher(
        contract.ACTUATOR_STATES.msg_type,
        contract.ACTUATOR_STATES.name,
        contract.ACTUATOR_STATES.qos,
    )
    return probe, reports, commands, odom_pub, state_pub


@pytest.mark.parametrize(
    "frame, points, fragment",
    [
        ("map", [(0.0, 0.0), (0.1, 0.0)], "field 'header.frame_id' is 'map'"),
        ("world", [], "waypoints_m"),
        ("world", [(0.0, 0.0), (math.nan, 0.1)], "waypoints_m"),
    ],
)
def test_controller_refuses_bad_paths_and_holds(ros_context, frame, points, fragment):
    from geometry_msgs.msg import PoseStamped

    from pliobot_control.controller_node import ControllerNode

    controller = ControllerNode(
        context=ros_context, parameter_overrides=[Parameter("node.mode", value="path")]
    )
    probe, reports, commands, odom_pub, state_pub = _controller_probe(ros_context)
    import rclpy

    mission = rclpy.create_node(contract.GRAPH_NODES["mission"], context=ros_context)
    path_pub = mission.create_publisher(
        contract.PATH.msg_type, contract.PATH.name, contract.PATH.qos
    )
    path = contract.PATH.msg_type()
    path.header.frame_id = frame
    for x, y in points:
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, y
        path.poses.append(pose)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(controller)
    executor.add_node(probe)
    executor.add_node(mission)
    try:
        # In path mode the controller joins the loop (subscribes to the state) only once a
        # path message has come, taken or refused.
        assert _spin_until(executor, lambda: path_pub.get_subscription_count() >= 1)
        assert probe.count_subscribers(contract.ODOM.name) == 0
        path_pub.publish(path)
        assert _spin_until(executor, lambda: any("refused path" in s.message for s in reports))
        assert fragment in " | ".join(s.message for s in reports)
        assert controller.guidance is None
        assert _spin_until(
            executor,
            lambda: (
                odom_pub.get_subscription_count() >= 1 and state_pub.get_subscription_count() >= 1
            ),
        )
        # A tick at the neutral pose: the robot holds (zero rates), it does not walk.
        odom = contract.ODOM.msg_type()
        odom.pose.pose.orientation.w = 1.0
        state = array_to_joint_state(np.zeros(8), np.zeros(8), np.zeros(8))
        odom_pub.publish(odom)
        state_pub.publish(state)
        assert _spin_until(executor, lambda: len(commands) >= 1)
        np.testing.assert_allclose(commands[0].velocity, 0.0, atol=1e-12)
    finally:
        executor.shutdown()
        mission.destroy_node()
        probe.destroy_node()
        controller.destroy_node()


def _path_message(points, frame=contract.WORLD_FRAME):
    from geometry_msgs.msg import PoseStamped

    path = contract.PATH.msg_type()
    path.header.frame_id = frame
    for x, y in points:
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, y
        path.poses.append(pose)
    return path


def test_a_refused_path_keeps_the_last_good_one(ros_context):
    """After a good path from the graph's mission, bad ones (empty, NaN, beyond the stated
    extent, more poses than the stated maximum, another frame) are each refused and counted,
    and the controller goes on following the good one (it once dropped it and held)."""
    import rclpy

    from pliobot_control.controller_node import ControllerNode
    from pliobot_msgs_py.limits import MAX_PATH_POSES, PATH_EXTENT_M

    controller = ControllerNode(
        context=ros_context, parameter_overrides=[Parameter("node.mode", value="path")]
    )
    mission = rclpy.create_node(contract.GRAPH_NODES["mission"], context=ros_context)
    reports = []
    mission.create_subscription(
        contract.DIAGNOSTICS.msg_type,
        contract.DIAGNOSTICS.name,
        lambda m: reports.extend(m.status),
        contract.DIAGNOSTICS.qos,
    )
    path_pub = mission.create_publisher(
        contract.PATH.msg_type, contract.PATH.name, contract.PATH.qos
    )
    executor = EventsExecutor(context=ros_context)
    executor.add_node(controller)
    executor.add_node(mission)
    good = [(0.0, 0.0), (0.05, 0.0), (0.05, 0.05)]
    bad = [
        ([], "empty path"),
        ([(0.0, 0.0), (math.nan, 0.1)], "non-finite"),
        ([(0.0, 0.0), (PATH_EXTENT_M * 1.01, 0.0)], "beyond +-100 m"),
        (
            [(1e-4 * i, 0.0) for i in range(MAX_PATH_POSES + 1)],
            f"{MAX_PATH_POSES + 1} poses, more than the {MAX_PATH_POSES}",
        ),
    ]
    try:
        assert _spin_until(
            executor,
            lambda: (
                path_pub.get_subscription_count() >= 1
                and controller._inputs[contract.PATH.name].get_publisher_count() >= 1
            ),
        )
        path_pub.publish(_path_message(good))
        assert _spin_until(executor, lambda: controller.guidance is not None)
        followed = controller.guidance
        # one at a time: the path is latched (keep last 1), a newer one replaces an unsent one
        for i, message in enumerate(
            [_path_message(points) for points, _ in bad] + [_path_message(good, frame="map")]
        ):
            path_pub.publish(message)
            assert _spin_until(executor, lambda i=i: controller.tally["refused"] == i + 1)
        assert controller.guidance is followed
        assert followed.waypoints_m.tolist() == [list(p) for p in good]
        assert _spin_until(
            executor, lambda: sum("refused path" in s.message for s in reports) == len(bad) + 1
        )
        text = " | ".join(s.message for s in reports)
        for _, fragment in bad:
            assert fragment in text, fragment
        assert "field 'header.frame_id' is 'map'" in text
        assert "keeping the last good path" in text
    finally:
        executor.shutdown()
        mission.destroy_node()
        controller.destroy_node()


def test_a_paths_length_is_read_from_its_bytes():
    """cdr_path_pose_count against rclpy's serialisation, frame names of several lengths (the
    count's alignment)."""
    from rclpy.serialization import serialize_message

    from pliobot_msgs_py.cdr import cdr_path_pose_count

    for frame in ("", "w", "world", "map_frame_1"):
        for n in (0, 1, 3, 17):
            message = _path_message([(0.1 * i, 0.0) for i in range(n)], frame=frame)
            assert cdr_path_pose_count(serialize_message(message)) == n


def test_controller_parameter_changes_are_validated(ros_context):
    from pliobot_control.controller_node import ControllerNode

    controller = ControllerNode(context=ros_context)
    try:
        bad = controller.set_parameters([Parameter("controller.kp_m_per_deg", value=-1.0)])[0]
        assert not bad.successful
        # rclpy refuses it first, by the descriptor's declared range
        assert "controller.kp_m_per_deg" in bad.reason and "-1.0" in bad.reason
        assert controller.get_parameter("controller.kp_m_per_deg").value == 1.5e-4
        good = controller.set_parameters([Parameter("controller.kp_m_per_deg", value=3e-4)])[0]
        assert good.successful
        controller._swap_config(controller._pending_config)  # what the next tick does
        assert controller.core.config.kp_m_per_deg == 3e-4
        # beyond the paper's parameters, the same: no stance is refused, a shorter swing taken
        bad = controller.set_parameters([Parameter("controller.swing_fraction", value=1.0)])[0]
        assert not bad.successful and "'controller.swing_fraction' = 1.0" in bad.reason
        good = controller.set_parameters([Parameter("controller.swing_fraction", value=0.3)])[0]
        assert good.successful
        controller._swap_config(controller._pending_config)
        assert controller.core.trajectory.shape(0.15)[1] == pytest.approx(
            1.0
        )  # lift peak, 0.3 T / 2
        locked = controller.set_parameters([Parameter("node.mode", value="open_loop")])[0]
        assert not locked.successful  # read-only after start
    finally:
        controller.destroy_node()


def test_setpoints_are_paired_by_stamp_whatever_their_order_and_timing(ros_context):
    """The controller answers the state of tick k with the setpoint stamped t_k only: a
    setpoint that comes late is waited for (the wait reported past node.setpoint_timeout_s,
    never replaced by another); setpoints sent out of order each reach their own tick; a
    duplicate, a stale one and a malformed one change nothing and are counted."""
    from pliobot_control.controller_node import ControllerNode
    from pliobot_msgs_py.ros.convert import yaw_setpoint_message

    controller = ControllerNode(
        context=ros_context, parameter_overrides=[Parameter("node.setpoint_timeout_s", value=0.1)]
    )
    probe, reports, commands, odom_pub, state_pub = _controller_probe(ros_context)
    import rclpy

    mission = rclpy.create_node(contract.GRAPH_NODES["mission"], context=ros_context)
    setpoint_pub = mission.create_publisher(
        contract.YAW_SETPOINT.msg_type, contract.YAW_SETPOINT.name, contract.YAW_SETPOINT.qos
    )
    executor = EventsExecutor(context=ros_context)
    for node in (controller, probe, mission):
        executor.add_node(node)

    def tick(k):
        odom = contract.ODOM.msg_type()
        odom.pose.pose.orientation.w = 1.0  # yaw 0: the PID error is the setpoint
        state = array_to_joint_state(np.zeros(8), np.zeros(8), np.zeros(8))
        for msg in (odom, state):
            msg.header.stamp.sec, msg.header.stamp.nanosec = 0, k * 1_000_000
        odom_pub.publish(odom)
        state_pub.publish(state)

    def error_deg():
        return controller.core.last.yaw_error_deg

    try:
        inputs = (contract.ODOM.name, contract.ACTUATOR_STATES.name, contract.YAW_SETPOINT.name)
        assert _spin_until(
            executor,
            lambda: (
                all(
                    pub.get_subscription_count() >= 1 for pub in (odom_pub, state_pub, setpoint_pub)
                )
                and all(
                    name in controller._inputs
                    and controller._inputs[name].get_publisher_count() >= 1
                    for name in inputs
                )
            ),
        )
        tick(0)
        assert _spin_until(
            executor,
            lambda: any("waiting for the yaw setpoint of the tick" in s.message for s in reports),
        )
        assert commands == [] and controller.tally["timeouts"] == 1  # waited, not replaced
        setpoint_pub.publish(yaw_setpoint_message(0, math.radians(5.0)))
        assert _spin_until(executor, lambda: len(commands) == 1)
        assert time_to_ns(commands[0].header.stamp) == 0
        assert error_deg() == pytest.approx(5.0, abs=1e-9)
        # out of order: tick 2's setpoint before tick 1's; each goes to its own tick
        setpoint_pub.publish(yaw_setpoint_message(2_000_000, math.radians(-3.0)))
        setpoint_pub.publish(yaw_setpoint_message(1_000_000, math.radians(7.0)))
        setpoint_pub.publish(yaw_setpoint_message(1_000_000, math.radians(60.0)))  # duplicate
        setpoint_pub.publish(yaw_setpoint_message(0, math.radians(60.0)))  # stale
        bad = yaw_setpoint_message(3_000_000, math.radians(1.0))
        bad.vector.z = math.nan  # refused
        setpoint_pub.publish(bad)
        assert _spin_until(executor, lambda: controller.tally.total >= 4)
        tick(1)
        assert _spin_until(executor, lambda: len(commands) == 2)
        assert error_deg() == pytest.approx(7.0, abs=1e-9)
        tick(2)
        assert _spin_until(executor, lambda: len(commands) == 3)
        assert error_deg() == pytest.approx(-3.0, abs=1e-9)
        assert [time_to_ns(c.header.stamp) for c in commands] == [0, 1_000_000, 2_000_000]
        counts = controller.tally.counts
        assert (counts["duplicate"], counts["stale"], counts["refused"]) == (1, 1, 1)
    finally:
        executor.shutdown()
        for node in (mission, probe, controller):
            node.destroy_node()


def test_sim_that_warned_still_reports_the_end_of_its_run(ros_context):
    """A wait reported (WARN) then "duration reached" (OK) from the same reporting code: rclpy
    refuses a log call site whose severity changes, which used to raise in the final tick. The
    commander answers tick 0 only after the sim has reported waiting for it."""
    import rclpy

    sim = _bare_sim(ros_context, min_state_subscribers=1, command_timeout_s=0.05, duration_s=0.002)
    commander = rclpy.create_node(contract.GRAPH_NODES["controller"], context=ros_context)
    pub = commander.create_publisher(
        contract.ACTUATOR_RATES.msg_type, contract.ACTUATOR_RATES.name, contract.ACTUATOR_RATES.qos
    )
    states = []
    commander.create_subscription(
        contract.ACTUATOR_STATES.msg_type,
        contract.ACTUATOR_STATES.name,
        states.append,
        contract.ACTUATOR_STATES.qos,
    )
    executor = EventsExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(commander)
    try:
        answered = 0
        deadline = time.monotonic() + 20.0
        while not sim.done and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
            if answered < len(states) and (answered > 0 or sim.timeouts >= 1):
                pub.publish(
                    array_to_joint_state(velocity=np.zeros(8), stamp=states[answered].header.stamp)
                )
                answered += 1
        assert sim.done and sim.timeouts == 1 and sim.state.tick == 2 and not sim.failed
    finally:
        executor.shutdown()
        commander.destroy_node()
        sim.destroy_node()


def test_a_processes_summary_says_when_the_recording_cannot_be_counted(tmp_path):
    """The recorder runs in its own process there; the summary counts its finished file, and a
    file it could not finish (killed) is reported as such rather than as 0 messages."""
    from pliobot_control.lab.graph.outcome import RunSummary
    from pliobot_control.lab.graph.processes import _file_counts
    from pliobot_msgs_py.mcap_io import McapTopicWriter, message_counts

    good = tmp_path / "good.mcap"
    with McapTopicWriter(good) as writer:
        writer.add_topic(contract.YAW.name, contract.YAW.type_name)
        for k in range(3):
            writer.write(contract.YAW.name, b"\x00\x01\x00\x00" + bytes(8), k)
    assert _file_counts(str(good), message_counts) == {contract.YAW.name: 3}
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(good.read_bytes()[:40])
    with pytest.raises(ValueError, match="not a finished MCAP file"):
        message_counts(cut)
    assert _file_counts(str(cut), message_counts) is None
    assert _file_counts(str(tmp_path / "missing.mcap"), message_counts) is None
    assert _file_counts(None, message_counts) == {}
    summary = RunSummary(
        scenario="s",
        completed=True,
        reason="ok",
        ticks=1,
        sim_time_s=0.001,
        wall_time_s=0.01,
        final_position_m=(0.0, 0.0, 0.0),
        final_yaw_rad=0.0,
        record=str(cut),
        published={},
        recorded=None,
    )
    assert "(no finished file to count)" in summary.text()
