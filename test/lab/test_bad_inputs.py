"""Every class of bad input gets one line naming what is wrong, and nothing starts: scenario
files (encoding, size, nesting, aliases, YAML 1.2 numbers), unknown scenario names (with the
closest known ones), parameter files and values (types included), output paths; and each
command's --help prints help and exits 0 without starting a node. (A recording that cannot be
written once started: test_faults_processes.py.)"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy
from rclpy.parameter import Parameter

from pliobot_control.lab import start_nodes
from pliobot_control.lab.graph import cli
from pliobot_control.scenario import MAX_SCENARIO_BYTES, ScenarioError, load_scenario
from pliobot_msgs_py.params import ParameterError
from pliobot_msgs_py.yaml_files import MAX_YAML_DEPTH, read_yaml

BIN = Path(sys.executable).parent
SHORT = "mission: {mode: yaw_schedule}\n"


def _one_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]


def _write(tmp_path, name, content):
    path = tmp_path / name
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    return path


def _bomb() -> str:
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, 9):
        lines.append(f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join(["*" + chr(96 + i)] * 9) + "]")
    return "\n".join(lines) + "\nduration_s: 1.0\ndescription: *i\n"


@pytest.mark.parametrize(
    "content, fragment",
    [
        (b"\x00\xff\xfe binary", "not UTF-8 text (byte 0xff at offset 1)"),
        ('duration_s: 1.0\ndescription: "caf\xe9"\n'.encode("latin-1"), "not UTF-8 text"),
        (
            "duration_s: 1.0\nmission: " + "[" * 5000 + "]" * 5000 + "\n",
            f"nested deeper than {MAX_YAML_DEPTH} levels (line 2",
        ),
        (_bomb(), "alias *a is not allowed"),
        (
            'duration_s: 1.0\ndescription: "' + "x" * (MAX_SCENARIO_BYTES + 10) + '"\n',
            f"more than the {MAX_SCENARIO_BYTES} a scenario may have",
        ),
        ("duration_s: [1.0\n", "not valid YAML"),
        ("duration_s: 1.0\ndescription: [1, 2]\n", "key 'description' must be a string, got list"),
        (
            "duration_s: 1.0\nmission: [" + "1, " * 1000 + "1]\n",
            "key 'mission' must be a mapping, got",
        ),
    ],
)
def test_a_bad_scenario_file_is_one_line_naming_the_file(tmp_path, content, fragment):
    path = _write(tmp_path, "bad.yaml", content)
    with pytest.raises(ScenarioError) as error:
        load_scenario(path)
    message = str(error.value)
    assert fragment in message and str(path) in message
    assert "\n" not in message and len(message) < 300, message


def test_yaml_12_numbers_are_numbers(tmp_path):
    """`1e3` is 1000 (YAML 1.1, PyYAML's rules, made it a string: the run was refused as out of
    (0, 3600])."""
    scenario = load_scenario(_write(tmp_path, "e3.yaml", "duration_s: 1e3\n" + SHORT))
    assert scenario.duration_s == 1000.0
    document = read_yaml(_write(tmp_path, "n.yaml", "a: [1e3, 1.5e-4, 12, -.inf, .5, '1e3', 2e]\n"))
    assert document == {"a": [1000.0, 1.5e-4, 12, float("-inf"), 0.5, "1e3", "2e"]}
    assert isinstance(document["a"][2], int)


def test_an_unknown_scenario_name_suggests_the_closest(tmp_path):
    with pytest.raises(ScenarioError) as error:
        load_scenario("strait")
    message = _one_line(str(error.value))
    assert "no scenario 'strait'" in message and "did you mean 'straight'" in message
    with pytest.raises(ScenarioError, match="a directory, not a scenario file"):
        load_scenario(tmp_path)


def test_a_bad_parameter_file_is_one_line(tmp_path):
    path = _write(tmp_path, "p.yaml", "pliobot_sim: [unclosed\n")
    with pytest.raises(ParameterError) as error:
        from pliobot_msgs_py.params import load_params

        load_params(path)
    assert _one_line(str(error.value)).startswith(f"parameter file {path}: not valid YAML")


@pytest.mark.parametrize(
    "name, value, fragment",
    [
        ("node.gui", "yes", "parameter 'node.gui' must be true or false, got 'yes'"),
        ("node.lockstep", 1, "parameter 'node.lockstep' must be true or false, got 1"),
        (
            "node.command_timeout_s",
            "2",
            "parameter 'node.command_timeout_s' must be a number, got '2'",
        ),
        (
            "node.min_state_subscribers",
            1.5,
            "parameter 'node.min_state_subscribers' must be an integer, got 1.5",
        ),
        ("node.command_timeout_s", -1.0, "'node.command_timeout_s' = -1.0 is outside (0, 3600]"),
    ],
)
def test_a_parameter_of_the_wrong_type_or_range_is_one_line(ros_context, name, value, fragment):
    from pliobot_sim.sim_node import SimNode

    with pytest.raises(ParameterError) as error:
        SimNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])
    assert fragment in _one_line(str(error.value))


def test_an_integer_for_a_number_is_taken(ros_context):
    """`1` for a double, as a parameter file writes it: taken as 1.0."""
    from pliobot_sim.sim_node import SimNode

    sim = SimNode(
        context=ros_context, parameter_overrides=[Parameter("node.command_timeout_s", value=1)]
    )
    try:
        assert sim.config.command_timeout_s == 1.0
        assert isinstance(sim.get_parameter("node.command_timeout_s").value, float)
    finally:
        sim.destroy_node()


def test_a_gui_without_a_display_is_refused(ros_context, monkeypatch):
    from pliobot_sim.sim_node import SimNode

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ParameterError, match="'node.gui' is true but there is no display"):
        SimNode(context=ros_context, parameter_overrides=[Parameter("node.gui", value=True)])


@pytest.mark.parametrize(
    "params, fragment",
    [
        (
            "pliobot_sim:\n  ros__parameters:\n    node: [unclosed\n",
            "pliobot-sim: cannot start: --params-file",
        ),
        (
            'pliobot_sim:\n  ros__parameters:\n    node:\n      gui: "yes"\n',
            "pliobot-sim: parameter 'node.gui' must be true or false, got 'yes'",
        ),
    ],
)
def test_a_node_started_with_a_bad_parameter_file_exits_2_with_one_line(tmp_path, params, fragment):
    path = _write(tmp_path, "params.yaml", params)
    done = subprocess.run(
        [str(BIN / "pliobot-sim"), "--ros-args", "--params-file", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        env=os.environ,
    )
    assert done.returncode == 2, done.stderr
    ours = [line for line in done.stderr.splitlines() if line.startswith("pliobot-sim:")]
    assert len(ours) == 1 and fragment in ours[0], done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(
    "record, fragment",
    [
        ("{tmp}", "is a directory; give a file name (.mcap)"),
        ("{tmp}/a_file/run.mcap", "a_file is a file, not a folder"),
        ("/proc/pliobot/run.mcap", "cannot write it"),
    ],
)
def test_an_unwritable_recording_path_is_refused_before_anything_starts(
    tmp_path, capsys, record, fragment
):
    (tmp_path / "a_file").write_text("")
    status = cli.main(["straight", "--record", record.format(tmp=tmp_path)])
    err = capsys.readouterr().err
    assert status == 2 and fragment in _one_line(err)
    assert not rclpy.ok()  # no node was started


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--stall-s", "0"], "--stall-s = 0.0 must be a positive number of seconds"),
        (["--max-wall-s", "nan"], "--max-wall-s = nan must be a positive number"),
    ],
)
def test_bad_run_options_are_one_line(capsys, argv, fragment):
    assert cli.main(["straight", *argv]) == 2
    assert fragment in _one_line(capsys.readouterr().err)


def _node_mains():
    from pliobot_control import controller_node, mission_node
    from pliobot_msgs_py import recorder_node
    from pliobot_sim import sim_node

    return {
        "pliobot-sim": sim_node.main,
        "pliobot-controller": controller_node.main,
        "pliobot-mission": mission_node.main,
        "pliobot-record": recorder_node.main,
    }


@pytest.mark.parametrize(
    "prog", ["pliobot-sim", "pliobot-controller", "pliobot-mission", "pliobot-record"]
)
def test_each_node_prints_its_help_and_starts_nothing(capsys, prog):
    with pytest.raises(SystemExit) as done:
        _node_mains()[prog](["--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: {prog} [-h] [--ros-args") and "parameters (" in out
    assert not rclpy.ok()  # rclpy was never initialised


@pytest.mark.parametrize(
    "main",
    [
        cli.main,
        start_nodes.main,
        lambda argv: __import__("pliobot_control.lab.report.cli", fromlist=["main"]).main(argv),
    ],
    ids=["pliobot-run", "start_nodes", "pliobot-report"],
)
def test_the_lab_commands_print_help_and_start_nothing(capsys, main):
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith("usage: ")
    assert not rclpy.ok()


def test_pliobot_sim_help_does_not_start_the_simulator():
    """It once started the simulator instead."""
    done = subprocess.run(
        [str(BIN / "pliobot-sim"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        env=os.environ,
    )
    assert done.returncode == 0 and done.stdout.startswith("usage: pliobot-sim")
    assert "node.lockstep" in done.stdout


def test_a_node_that_refuses_its_parameters_leaves_no_node_behind(ros_context):
    """Its half-built node is destroyed: its name would linger on the domain, and the next
    graph would refuse to start, taking it for a second graph."""
    import rclpy

    from pliobot_sim.sim_node import SimNode

    probe = rclpy.create_node("leftover_probe", context=ros_context)
    try:
        with pytest.raises(ParameterError):
            SimNode(context=ros_context, parameter_overrides=[Parameter("node.gui", value="yes")])
        assert ("pliobot_sim", "/") not in probe.get_node_names_and_namespaces()
    finally:
        probe.destroy_node()


@pytest.mark.parametrize("value", ["abc", "141abc", "0214", "0x8c", "233", "65535", "-1", " 5"])
def test_a_domain_id_the_middleware_would_read_otherwise_is_one_line(capsys, monkeypatch, value):
    """rcl reads '0214' as octal and '0x8c' as hex (both 140), '141abc' as 141: the graph would
    run on another domain than the one printed and locked. Refused before anything starts."""
    monkeypatch.setenv("ROS_DOMAIN_ID", value)
    assert cli.main(["straight"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"ROS_DOMAIN_ID = {value!r} must be a plain decimal integer in 0..232" in line
    assert not rclpy.ok()


def test_a_plain_domain_id_is_taken_and_an_unset_one_is_zero():
    from pliobot_control.lab.start_nodes import domain_id

    assert domain_id({"ROS_DOMAIN_ID": "0"}) == 0
    assert domain_id({"ROS_DOMAIN_ID": "141"}) == 141
    assert domain_id({"ROS_DOMAIN_ID": "232"}) == 232
    assert domain_id({}) == 0 and domain_id({"ROS_DOMAIN_ID": ""}) == 0


def test_an_open_discovery_range_is_named_in_one_line():
    from pliobot_control.lab.start_nodes import discovery_warning

    assert discovery_warning({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) is None
    for environ, said in (
        ({}, "unset (SUBNET)"),
        ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, "SUBNET"),
    ):
        line = discovery_warning(environ)
        assert line.count("\n") == 0
        assert f"ROS_AUTOMATIC_DISCOVERY_RANGE is {said}:" in line and "LOCALHOST" in line
