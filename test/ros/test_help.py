"""Every executable's --help: what it does, for a user, without starting anything.

A node's help must name the topics the node really publishes and subscribes to (asked of a node
built here, through the ROS graph API), each with its type and the QoS it uses, and every
parameter the node declares with its unit, the range and the sentence that `ros2 param describe`
shows, and its default; the lab commands' help lists what they run. No help names a private
symbol, and none initialises rclpy: in-process `rclpy.ok()` stays false, and each installed
command answers --help with ROS_DOMAIN_ID set to a value that rcl refuses at init.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

from pliobot_control import controller_node, mission_node
from pliobot_control.lab import gains, robustness, sensitivity, study_cli
from pliobot_control.lab.graph import cli as graph_cli
from pliobot_control.lab.graph.outcome import EXIT_STATUSES
from pliobot_control.lab.report import cli as report_cli
from pliobot_control.lab.report import suite
from pliobot_msgs_py import recorder_node
from pliobot_msgs_py.units import unit_of
from pliobot_sim import sim_node, state_publisher_node

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
PRIVATE = re.compile(r"(?<![\w.])_[A-Za-z]\w*")
"""A private name (`_publish_clock`): none belongs in a user's help."""
ROS_OWN_TOPICS = {"/parameter_events", "/rosout"}
ROS_OWN_PARAMETERS = {"use_sim_time", "start_type_description_service"}

NODES = {
    "pliobot-sim": (
        sim_node.main,
        sim_node.SimNode,
        {"node.recorder_window_ticks": 50},
    ),  # with the recorder's handshake
    "pliobot-controller": (
        controller_node.main,
        controller_node.ControllerNode,
        {"node.min_rates_subscribers": 0},
    ),  # its state subscriptions now
    "pliobot-mission": (
        mission_node.main,
        mission_node.MissionNode,
        {"node.min_setpoint_subscribers": 0},
    ),  # its /clock subscription now
    "pliobot-record": (recorder_node.main, recorder_node.RecorderNode, {}),
    "pliobot-state-publisher": (
        state_publisher_node.main,
        state_publisher_node.StatePublisherNode,
        {},
    ),
}
"""prog -> (main, node class, overrides that make the node subscribe to every input at once)."""
LAB = {
    "pliobot-run": graph_cli.main,
    "pliobot-report": report_cli.main,
    "pliobot-study": study_cli.main,
}


def _help(main, argv=("--help",)) -> str:
    """What `main(argv)` prints, checking it exits 0 and leaves rclpy uninitialised."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as done:
        main(list(argv))
    assert done.value.code == 0
    assert not rclpy.ok()  # rclpy was never initialised
    return out.getvalue()


def _sections(text: str) -> dict[str, list[str]]:
    """The node help's sections by their heading's first two words, as lines."""
    sections: dict[str, list[str]] = {}
    current = "head"
    for line in text.splitlines():
        if line and not line.startswith(" "):
            current = " ".join(line.split()[:2])
        sections.setdefault(current, []).append(line)
    return sections


def _entries(lines: list[str]) -> dict[str, str]:
    """Help entries (a head at two spaces, its body indented deeper) by their first word, each
    as one line of text with the wrapping and the spacing undone."""
    entries: dict[str, str] = {}
    name = None
    for line in lines[1:]:
        if line.startswith("  ") and not line.startswith("   "):
            name = line.split()[0]
            entries[name] = line
        elif name is not None and line.strip():
            entries[name] += " " + line
    return {name: " ".join(entry.split()) for name, entry in entries.items()}


_RELIABILITY = {
    ReliabilityPolicy.RELIABLE: "reliable",
    ReliabilityPolicy.BEST_EFFORT: "best effort",
}
_DURABILITY = {
    DurabilityPolicy.VOLATILE: "volatile",
    DurabilityPolicy.TRANSIENT_LOCAL: "transient local",
}


def _qos_words(qos) -> list[str]:
    assert qos.history == HistoryPolicy.KEEP_LAST
    return [_RELIABILITY[qos.reliability], _DURABILITY[qos.durability], f"keep last {qos.depth}"]


@pytest.mark.parametrize(
    "name, unit",
    [
        ("sim.initial_x_m", "m"),
        ("node.command_timeout_s", "s"),
        ("controller.frequency_hz", "Hz"),
        ("sim.initial_yaw_rad", "rad"),
        ("yaw_mrad", "mrad"),
        ("yaw_deg", "deg"),
        ("rate_limit_m_per_s", "m/s"),
        ("gravity_m_per_s2", "m/s^2"),
        ("kp_m_per_deg", "m/deg"),
        ("ki_m_per_deg_s", "m/(deg s)"),
        ("kd_m_s_per_deg", "m s/deg"),
        ("d31_m_per_v", "m/V"),
        ("stick_damping_n_s_per_m", "N s/m"),
        ("density_kg_per_m3", "kg/m^3"),
        ("node.recorder_window_ticks", "ticks"),
        ("modulus_pa", "Pa"),
        ("load_n", "N"),
        ("hinge_stiffness_nm_per_rad", "N m/rad"),
        ("series_compliance_m_per_n", "m/N"),
        ("stiffness_n_per_cm_pow_e", "N/cm^e"),
        ("gait", None),
        ("substeps", None),
        ("stroke_fraction", None),
        ("_m", None),
    ],
)
def test_a_names_suffix_gives_its_unit(name, unit):
    assert unit_of(name) == unit


@pytest.mark.parametrize("prog", list(NODES))
def test_a_nodes_help_names_its_topics_and_parameters_as_the_node_has_them(
    ros_context, tmp_path, prog
):
    main, cls, overrides = NODES[prog]
    text = _help(main)
    assert text.startswith(f"usage: {prog} [-h] [--ros-args")
    sections = _sections(text)
    if cls is recorder_node.RecorderNode:
        overrides = {"node.output_path": str(tmp_path / "help.mcap")}
    node = cls(
        context=ros_context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
    )
    try:
        me = (node.get_name(), node.get_namespace())
        published = dict(node.get_publisher_names_and_types_by_node(*me))
        subscribed = dict(node.get_subscriber_names_and_types_by_node(*me))
        publisher_qos = {p.topic_name: p.qos_profile for p in node.publishers}
        subscriber_qos = {s.topic_name: s.qos_profile for s in node.subscriptions}
        subscriber_qos.update(
            {
                s.topic_name: s.subscription.qos_profile
                for s in getattr(node, "_identified_subscriptions", ())
            }
        )
        names = sorted(n for n in node._parameters if n not in ROS_OWN_PARAMETERS)
        described = dict(zip(names, node.describe_parameters(names)))
        values = {n: node.get_parameter(n).value for n in names}
    finally:
        node.destroy_node()
    for heading, topics, qos_of in (
        ("topics published", published, publisher_qos),
        ("topics subscribed", subscribed, subscriber_qos),
    ):
        entries = _entries(sections[heading])
        expected = {name for name in topics if name not in ROS_OWN_TOPICS}
        assert set(entries) == expected, heading
        for name in expected:
            (type_name,) = topics[name]
            assert f"{name} {type_name}; " in entries[name]
            for word in _qos_words(qos_of[name]):
                assert word in entries[name], (name, word)
    entries = _entries(sections["parameters (defaults"])
    assert set(entries) == set(names)
    for name in names:
        entry, descriptor = entries[name], described[name]
        assert descriptor.description and descriptor.description in entry, name
        if descriptor.additional_constraints:
            assert f"allowed: {descriptor.additional_constraints}" in entry, name
        if unit_of(name):
            assert f"unit: {unit_of(name)};" in entry, name
        if name not in overrides:  # the value as JSON writes it (YAML's flow style)
            value = values[name]
            if not isinstance(value, (bool, int, float, str)):
                value = list(value)
            assert f"default: {json.dumps(value)}" in entry, name


@pytest.mark.parametrize("prog", [*NODES, *LAB])
def test_no_help_names_a_private_symbol(prog):
    main = NODES[prog][0] if prog in NODES else LAB[prog]
    texts = [_help(main)]
    if prog == "pliobot-study":
        texts += [_help(main, (name, "--help")) for name in study_cli.STUDIES]
    for text in texts:
        assert not PRIVATE.findall(text), PRIVATE.findall(text)
        assert len(text.strip().splitlines()) > 10


def _listed(text: str) -> str:
    """The help's text with its wrapping undone."""
    return " ".join(text.split())


def test_pliobot_run_help_lists_every_scenario_and_exit_status():
    text = _listed(_help(graph_cli.main))
    for path in sorted((ROOT / "config" / "scenarios").glob("*.yaml")):
        assert re.search(rf"(?<![\w-]){re.escape(path.stem)}(?![\w-])", text), path.stem
    for status, (name, meaning) in EXIT_STATUSES.items():
        assert f"{status} {name}: {meaning}" in text


def test_pliobot_report_help_lists_its_suite_and_leg_models():
    text = _listed(_help(report_cli.main))
    for name in suite.SUITE:
        assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", text), name
    for leg in suite.LEG_MODELS:
        assert f"{leg}: {suite.LEG_MODEL_TITLES[leg]}" in text


def test_pliobot_study_help_lists_each_study_and_what_it_runs():
    text = _listed(_help(study_cli.main))
    for name in ("robustness", "sensitivity", "gains"):
        assert name in text
    runs = {
        "robustness": robustness.DEFAULT_SCENARIOS,
        "sensitivity": sensitivity.SCENARIOS,
        "gains": gains.DEFAULT_SCENARIOS,
    }
    for name, scenarios in runs.items():
        own = _listed(_help(study_cli.main, (name, "--help")))
        listed = re.search(
            r"scenarios by default \(--scenarios\): (.*?) (robot variants|options):", own
        ).group(1)
        assert [s.strip() for s in listed.split(",")] == list(scenarios), name
        if name == "sensitivity":
            for variant in sensitivity.robot_variants():
                assert variant.label in own


@pytest.mark.parametrize("prog", [*NODES, *LAB])
def test_each_installed_command_answers_help_without_rcl(prog):
    """rcl refuses a ROS_DOMAIN_ID that is not a number at init: a help that reaches rcl fails."""
    env = {**os.environ, "ROS_DOMAIN_ID": "not-a-domain"}
    done = subprocess.run(
        [str(BIN / prog), "--help"], capture_output=True, text=True, env=env, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"usage: {prog}")


def test_pliobot_study_help_does_not_load_rclpy():
    probe = (
        "import sys\nfrom pliobot_control.lab.study_cli import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit as done:\n    assert done.code == 0\n"
        "print('rclpy' in sys.modules)"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "False"
