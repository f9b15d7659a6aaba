"""A run is exact or it fails loudly: each way a run was found to go wrong, tried again.

Each test injects one fault into a short in-process run (the graph's four nodes and the injector
on one executor, 0.3 s of sim time) and asserts either that the result is bit for bit the clean
run's (pose stream, setpoints, commands) with the fault named in the summary and its exit status,
or the named failure. The clean run is the core loop's (test_core_loop: the graph equals it bit
for bit). Processes-mode faults (signals, dead or stopped nodes, a second graph, CPU load) are in
test_faults_processes.py.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.serialization import serialize_message

from pliobot_control.lab.core_loop import run_core
from pliobot_control.lab.graph.in_process import run_in_process
from pliobot_control.lab.graph.node_params import load
from pliobot_control.lab.graph.watchdog import who_stalled_seen
from pliobot_msgs_py.mcap_io import message_counts, read_ros2_messages
from pliobot_msgs_py.ros import contract
from pliobot_msgs_py.ros.convert import array_to_joint_state, time_to_ns, yaw_setpoint_message

DURATION_S = 0.3
FLOOD_PERIOD_S = 0.0005  # 2 kHz, as the attacks were tried
YAW = {"mode": "yaw_schedule", "yaw_schedule_deg": [[0.0, 0.0], [0.1, 15.0]]}
PATH = {"mode": "path", "waypoints_m": [[0.0, 0.0], [0.01, 0.0], [0.02, 0.005]]}


def _scenario(tmp_path, name, mission):
    path = tmp_path / f"{name}.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "duration_s": DURATION_S,
                "controller": {"gait": "trot", "trajectory": "quintic"},
                "mission": mission,
            }
        )
    )
    return load(path)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """The clean runs' pose streams, from the core loop (bit for bit the graph's)."""
    tmp = tmp_path_factory.mktemp("clean")
    out = {}
    for name, mission in (("yaw", YAW), ("path", PATH)):
        core = run_core(_scenario(tmp, name, mission))
        assert core.completed
        out[name] = [
            tuple(p) + tuple(q)
            for p, q in zip(core.position_m.tolist(), core.orientation_xyzw.tolist())
        ]
    return out


def _poses(record):
    return [
        (
            m.pose.pose.position.x,
            m.pose.pose.position.y,
            m.pose.pose.position.z,
            m.pose.pose.orientation.x,
            m.pose.pose.orientation.y,
            m.pose.pose.orientation.z,
            m.pose.pose.orientation.w,
        )
        for _, _, m in read_ros2_messages(record, [contract.ODOM.name])
    ]


class Injector:
    """A foreign node (not one of the graph's) that publishes on a graph input: once per state
    the sim publishes (stamped with that tick, so it would answer it) and from a 2 kHz wall
    timer. `make(msg_stamp_ns, count) -> message` builds each."""

    def __init__(
        self, topic, make, name="injector", per_state=True, flood=True, limit=None, after_ns=0
    ):
        self.topic, self.make, self.name = topic, make, name
        self.per_state, self.flood = per_state, flood
        self.limit, self.after_ns = limit, after_ns
        self.sent = 0
        self.stamp_ns = 0

    def __call__(self, context):
        import rclpy

        node = rclpy.create_node(self.name, context=context)
        pub = node.create_publisher(self.topic.msg_type, self.topic.name, self.topic.qos)

        def send():
            if (self.limit is None or self.sent < self.limit) and self.stamp_ns >= self.after_ns:
                pub.publish(self.make(self.stamp_ns, self.sent))
                self.sent += 1

        def on_state(msg):
            self.stamp_ns = time_to_ns(msg.header.stamp)
            if self.per_state:
                send()

        node.create_subscription(
            contract.ACTUATOR_STATES.msg_type,
            contract.ACTUATOR_STATES.name,
            on_state,
            contract.ACTUATOR_STATES.qos,
        )
        if self.flood:
            node.create_timer(FLOOD_PERIOD_S, send, clock=Clock(clock_type=ClockType.STEADY_TIME))
        return node


def _run_with(tmp_path, ros_context, name, mission, injector):
    record = tmp_path / f"{name}.mcap"
    summary, nodes = run_in_process(
        _scenario(tmp_path, name, mission),
        str(record),
        progress=None,
        context=ros_context,
        extra_nodes=[injector],
    )
    return summary, nodes, record


def _assert_exact_and_foreign(summary, record, clean_poses, injector, topic):
    """Bit for bit the clean run, and the foreign publisher named with exit status 4."""
    assert summary.completed, summary.reason
    assert _poses(record) == clean_poses
    assert injector.sent > 0
    key = f"/{injector.name} on {topic.name}"
    assert key in summary.foreign and summary.foreign[key] > 0, summary.foreign
    assert summary.status == 4, summary.text()
    assert f"foreign traffic ignored: {key}" in summary.text()
    assert "exit status 4 (foreign traffic)" in summary.text()
    # the foreign messages are not in the recording either: one per tick, or the mission's path
    counts = message_counts(record)
    assert counts[topic.name] == (summary.ticks + 1 if topic in contract.PER_TICK_TOPICS else 1)
    assert summary.missing == {}


def _rates(stamp_ns, velocity, names=contract.ACTUATOR_NAMES):
    msg = array_to_joint_state(velocity=velocity, names=names)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg


def _malformed_rates(stamp_ns, n):
    """Wrong length, unknown names, NaN, in turn; stamped with the current tick."""
    kind = n % 3
    if kind == 0:
        msg = _rates(stamp_ns, np.zeros(8))
        msg.velocity = [0.0] * 7
        return msg
    if kind == 1:
        return _rates(stamp_ns, np.zeros(8), names=[f"x{i}" for i in range(8)])
    return _rates(stamp_ns, [math.nan] * 8)


def test_malformed_rates_flood_stamped_with_the_tick_changes_nothing(tmp_path, ros_context, clean):
    injector = Injector(contract.ACTUATOR_RATES, _malformed_rates)
    summary, nodes, record = _run_with(tmp_path, ros_context, "malformed", YAW, injector)
    _assert_exact_and_foreign(summary, record, clean["yaw"], injector, contract.ACTUATOR_RATES)
    assert nodes["pliobot_sim"].tally["refused"] == 0  # never read, so never refused


def test_well_formed_huge_rates_from_a_foreign_node_are_never_applied(tmp_path, ros_context, clean):
    injector = Injector(contract.ACTUATOR_RATES, lambda stamp, n: _rates(stamp, np.full(8, 1e9)))
    summary, nodes, record = _run_with(tmp_path, ros_context, "huge", YAW, injector)
    _assert_exact_and_foreign(summary, record, clean["yaw"], injector, contract.ACTUATOR_RATES)
    assert nodes["pliobot_sim"].tally["clamped"] == 0


def test_a_flood_of_misstamped_rates_neither_starves_nor_stretches_the_run(
    tmp_path, ros_context, clean
):
    """Stamps far in the future and in the past: no wait, no timeout, and the recording's time
    range is the run's (it once stretched to 1,000,001 s)."""

    def misstamped(stamp_ns, n):
        return _rates((10**15 if n % 2 else 0) + (n % 7) * 1_000_000, [math.nan] * 8)

    injector = Injector(contract.ACTUATOR_RATES, misstamped)
    summary, nodes, record = _run_with(tmp_path, ros_context, "misstamped", YAW, injector)
    _assert_exact_and_foreign(summary, record, clean["yaw"], injector, contract.ACTUATOR_RATES)
    assert summary.count("timeouts") == 0
    times = [t for _, t, _ in read_ros2_messages(record)]
    assert min(times) == 0 and max(times) == round(DURATION_S * 1e9)


@pytest.mark.parametrize("value", [math.nan, math.inf, 1e9])
def test_foreign_yaw_setpoints_take_no_tick(tmp_path, ros_context, clean, value):
    """NaN, inf or 1e9 rad stamped with the current tick, per tick and at 2 kHz: the ticks are
    paired with the mission's setpoints alone."""

    def setpoint(stamp_ns, n):
        msg = yaw_setpoint_message(stamp_ns, 0.0)
        msg.vector.z = value
        return msg

    injector = Injector(contract.YAW_SETPOINT, setpoint)
    summary, nodes, record = _run_with(tmp_path, ros_context, "setpoint", YAW, injector)
    _assert_exact_and_foreign(summary, record, clean["yaw"], injector, contract.YAW_SETPOINT)
    stamps = [
        time_to_ns(m.header.stamp)
        for _, _, m in read_ros2_messages(record, [contract.YAW_SETPOINT.name])
    ]
    assert stamps == [k * 1_000_000 for k in range(summary.ticks + 1)]


def _path(points):
    msg = contract.PATH.msg_type()
    msg.header.frame_id = contract.WORLD_FRAME
    for x, y in points:
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = x, y
        msg.poses.append(pose)
    return msg


@pytest.mark.parametrize("points", [[], [(0.0, 0.0), (math.nan, 0.1)]], ids=["empty", "nan"])
def test_a_foreign_bad_path_does_not_replace_the_missions(tmp_path, ros_context, clean, points):
    """The path a foreign node publishes (empty, NaN) is ignored: the robot follows the
    mission's path, bit for bit (it once dropped the good path and held)."""
    bad = _path(points)
    injector = Injector(contract.PATH, lambda stamp, n: bad, flood=False)
    summary, nodes, record = _run_with(tmp_path, ros_context, "bad_path", PATH, injector)
    _assert_exact_and_foreign(summary, record, clean["path"], injector, contract.PATH)
    assert nodes["pliobot_controller"].guidance.waypoints_m.tolist() == PATH["waypoints_m"]


def test_a_foreign_path_of_100000_points_is_not_even_read(tmp_path, ros_context, clean):
    """Its sender is known before a byte of it is decoded: the controller stays on the lockstep
    (it once blocked ~90 s setting up the guidance while the sim ran on timeouts)."""
    # Serialised once, here: converting a 100,000-pose message to C on each publish would stall
    # the in-process executor for seconds (the test's cost, not the graph's).
    huge = serialize_message(_path([(1e-4 * i, 0.0) for i in range(100_000)]))
    injector = Injector(
        contract.PATH, lambda stamp, n: huge, flood=False, limit=1, after_ns=50_000_000
    )
    summary, nodes, record = _run_with(tmp_path, ros_context, "huge_path", PATH, injector)
    _assert_exact_and_foreign(summary, record, clean["path"], injector, contract.PATH)
    assert summary.count("timeouts") == 0


def test_an_extra_clock_reader_does_not_start_the_sim_early(ros_context):
    """The sim starts tick 0 once the graph's own readers are there: a foreign /clock reader
    does not count (once it made the sim start before the mission listened, and the graph
    livelocked)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from pliobot_sim.sim_node import SimNode

    sim = SimNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("node.min_state_subscribers", value=0),
            Parameter("node.min_clock_subscribers", value=1),
        ],
    )
    extra = rclpy.create_node("extra_reader", context=ros_context)
    extra.create_subscription(
        contract.CLOCK.msg_type, contract.CLOCK.name, lambda _: None, contract.CLOCK.qos
    )
    executor = EventsExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(extra)
    mission = None
    try:
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        assert sim._pubs[contract.CLOCK.name].get_subscription_count() >= 1
        assert not sim.started
        mission = rclpy.create_node(contract.GRAPH_NODES["mission"], context=ros_context)
        mission.create_subscription(
            contract.CLOCK.msg_type, contract.CLOCK.name, lambda _: None, contract.CLOCK.qos
        )
        executor.add_node(mission)
        deadline = time.monotonic() + 10.0
        while not sim.started and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        assert sim.started
    finally:
        executor.shutdown()
        for node in (mission, extra, sim):
            if node is not None:
                node.destroy_node()


# ---------------------------------------------------------------- the graph's own faults


def test_a_mission_that_stops_answering_is_named_by_the_watchdog(
    tmp_path, ros_context, monkeypatch
):
    """The mission skips the setpoint of tick 50: the lockstep waits for it (no wall time
    stands in), the progress watchdog ends the run after stall_s and names the mission and the
    tick; exit status 3."""
    from pliobot_control.mission_node import MissionNode

    answer = MissionNode._on_tick

    def skips_tick_50(self, stamp_ns):
        if stamp_ns != 50_000_000:
            answer(self, stamp_ns)

    monkeypatch.setattr(MissionNode, "_on_tick", skips_tick_50)
    summary, _ = run_in_process(
        _scenario(tmp_path, "stall", YAW), progress=None, context=ros_context, stall_s=0.5
    )
    assert not summary.completed and summary.ticks == 50
    assert summary.stalled.startswith("pliobot_mission (no yaw setpoint for tick 50) for ")
    assert summary.status == 3
    assert (
        summary.text()
        .splitlines()[0]
        .startswith(
            "scenario stall: FAILED (stalled: pliobot_mission (no yaw setpoint for tick 50) for "
        )
    )
    assert summary.count("timeouts") == 0  # 0.5 s: shorter than the nodes' timeouts


STOPPED = ": its process is stopped)"


@pytest.mark.parametrize(
    "seen, stopped, named",
    [
        # (tick, answered tick, setpoint tick, yaw, recording), stopped processes, the stall named
        ((108, 107, 107, True, False), set(), "pliobot_mission (no yaw setpoint for tick 108)"),
        ((108, 107, 108, True, False), set(), "pliobot_controller (no command for tick 108)"),
        ((108, 107, 107, False, False), set(), "pliobot_controller (no command for tick 108)"),
        ((108, 108, 108, True, True), set(), "pliobot_sim (tick 108 answered, not stepped)"),
        # the watcher has the setpoint the controller never got: the stopped mission is named
        (
            (108, 107, 108, True, False),
            {"pliobot_mission"},
            "pliobot_mission (no yaw setpoint for tick 108" + STOPPED,
        ),
        # a mission of a path is not waited on: stopped or not, the topics decide
        (
            (108, 107, 107, False, False),
            {"pliobot_mission"},
            "pliobot_controller (no command for tick 108)",
        ),
        (
            (108, 108, 108, True, True),
            {"pliobot_recorder"},
            "pliobot_recorder (tick 108 held for the recorder" + STOPPED,
        ),
        (
            (108, 108, 108, True, False),
            {"pliobot_recorder"},
            "pliobot_sim (tick 108 answered, not stepped)",
        ),
        # two stopped: the first a tick passes through
        (
            (5, 4, 4, True, False),
            {"pliobot_controller", "pliobot_mission"},
            "pliobot_mission (no yaw setpoint for tick 5" + STOPPED,
        ),
        (
            (5, 4, 4, True, False),
            {"pliobot_sim", "pliobot_controller"},
            "pliobot_controller (no command for tick 5" + STOPPED,
        ),
    ],
)
def test_the_processes_watchdog_names_the_node_the_lockstep_waits_on(seen, stopped, named):
    """pliobot-run --processes names a stall from the watcher's topics, and first names a node
    the lockstep waits on whose process is stopped (NodeGraph.stopped())."""
    tick, answered, setpoint, yaw, recording = seen
    assert (
        who_stalled_seen(tick, answered, setpoint, yaw=yaw, recording=recording, stopped=stopped)
        == named
    )


def test_a_refused_command_of_the_graphs_own_controller_changes_nothing_but_is_reported(
    tmp_path, ros_context, clean, monkeypatch
):
    """The controller sends one malformed command (NaN) before its real answer to tick 10: the
    sim refuses it, steps on the real one, so the run is bit for bit the clean one, and the
    summary says so with exit status 6."""
    from pliobot_control.controller_node import ControllerNode

    publish = ControllerNode._publish_rates

    def one_bad(self, stamp_ns, rates):
        if stamp_ns == 10_000_000:
            publish(self, stamp_ns, [math.nan] * 8)
        publish(self, stamp_ns, rates)

    monkeypatch.setattr(ControllerNode, "_publish_rates", one_bad)
    record = tmp_path / "own.mcap"
    summary, nodes = run_in_process(
        _scenario(tmp_path, "own", YAW), str(record), progress=None, context=ros_context
    )
    assert summary.completed and nodes["pliobot_sim"].tally["refused"] == 1
    assert _poses(record) == clean["yaw"]
    assert summary.status == 6, summary.text()
    assert "refused inputs: pliobot_sim 1 refused" in summary.text()


def test_a_recording_that_misses_a_message_says_so(tmp_path, ros_context, monkeypatch):
    """One odometry message never written: the summary counts it missing (exit status 5)."""
    from pliobot_msgs_py.recorder_node import RecorderNode

    write = RecorderNode._on_message
    dropped = []

    def drops_one(self, topic, stamped, data):
        if topic == contract.ODOM.name and not dropped:
            dropped.append(data)
            return
        write(self, topic, stamped, data)

    monkeypatch.setattr(RecorderNode, "_on_message", drops_one)
    summary, _ = run_in_process(
        _scenario(tmp_path, "gap", YAW),
        str(tmp_path / "gap.mcap"),
        progress=None,
        context=ros_context,
    )
    assert summary.completed and summary.missing == {contract.ODOM.name: 1}
    assert summary.status == 5
    assert "recording incomplete: /pliobot/odom misses 1" in summary.text()


class Retuner:
    """A foreign node that asks the graph's nodes to change a parameter once the run is past
    `after_ns` of sim time (the probe: Kp x 2 mid-run), and keeps the answers."""

    TARGETS = {
        "pliobot_controller": ("controller.kp_m_per_deg", 6e-4),  # valid: within its range
        "pliobot_sim": ("sim.leg_damping_ratio", 0.5),
    }

    def __init__(self, after_ns):
        self.after_ns = after_ns
        self.answers: dict[str, object] = {}
        self.sent = False

    def __call__(self, context):
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        node = rclpy.create_node("retuner", context=context)
        clients = {name: AsyncParameterClient(node, name) for name in self.TARGETS}

        def on_state(msg):
            if self.sent or time_to_ns(msg.header.stamp) < self.after_ns:
                return
            self.sent = True
            for name, (parameter, value) in self.TARGETS.items():

                def keep(future, name=name):
                    self.answers[name] = future.result().results[0]

                clients[name].set_parameters([Parameter(parameter, value=value)], callback=keep)

        node.create_subscription(
            contract.ACTUATOR_STATES.msg_type,
            contract.ACTUATOR_STATES.name,
            on_state,
            contract.ACTUATOR_STATES.qos,
        )
        return node


def test_a_parameter_change_after_tick_0_is_refused_named_and_changes_nothing(
    tmp_path, ros_context, clean
):
    """The probe's retuning from outside: SetParameters on the controller (and the sim) at a
    third of the run. Each is refused with the reason, the run is bit for bit the clean one, and
    the summary names the request with the foreign-traffic status (4)."""
    from pliobot_msgs_py.ros.graph_node import PARAMETER_CLIENT, PARAMETERS_FROZEN

    retuner = Retuner(after_ns=round(DURATION_S / 3 * 1e9))
    summary, nodes, record = _run_with(tmp_path, ros_context, "retune", YAW, retuner)
    assert summary.completed, summary.reason
    assert _poses(record) == clean["yaw"]
    assert retuner.sent
    for name in Retuner.TARGETS:
        answer = retuner.answers.get(name)
        assert answer is not None and not answer.successful, (name, answer)
        key = f"{PARAMETER_CLIENT} on /{name}/set_parameters"
        assert summary.foreign.get(key) == 1, summary.foreign
    assert retuner.answers["pliobot_controller"].reason == PARAMETERS_FROZEN
    assert summary.status == 4, summary.text()
