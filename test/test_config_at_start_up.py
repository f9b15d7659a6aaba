"""No config file is read at import or when a class is defined: a fresh interpreter imports every
project module with an empty `PLIOBOT_CONFIG_DIR`, and the executables then refuse to start
with one line naming the missing file (exit 2, as for any bad parameter). And the mission's
schedule imports apart from the controller, which the data reaches after it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("pliobot_msgs_py", "pliobot_sim", "pliobot_control")
SIDE_EFFECT_MODULES = {"pliobot_control.lab.report.graph_server_preload"}
"""Imported only to run something (the report's fork server warms its kernels by running a
scenario): importing it is starting it."""


def _modules() -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob("*.py")):
            parts = path.relative_to(REPO).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            if name not in SIDE_EFFECT_MODULES and not name.endswith("__main__"):
                names.append(name)
    return names


def _python(code: str, config_dir: Path | None = None, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if config_dir is not None:
        env["PLIOBOT_CONFIG_DIR"] = str(config_dir)
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, cwd=REPO
    )


def test_every_module_imports_with_an_empty_config_dir(tmp_path):
    modules = _modules()
    assert len(modules) > 50
    code = (
        "import importlib, sys\n"
        "for name in sys.argv[1:]:\n"
        "    importlib.import_module(name)\n"
        "from pliobot_msgs_py.params import CONFIG_DIR\n"
        "print(CONFIG_DIR)\n"
    )
    done = _python(code, tmp_path, *modules)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == str(tmp_path)


def test_a_run_with_an_empty_config_dir_is_refused_in_one_line(tmp_path):
    """pliobot-run on a scenario file (there are no named ones in an empty folder): the first
    file the run needs is named, in one line, exit 2; nothing starts."""
    empty = tmp_path / "config"
    empty.mkdir()
    scenario = REPO / "config" / "scenarios" / "straight.yaml"
    done = _python(
        "import sys; from pliobot_control.lab.graph.cli import main; sys.exit(main(sys.argv[1:]))",
        empty,
        str(scenario),
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert "missing config file(s): " + str(empty) in lines[0]
    assert ".yaml" in lines[0].split("missing config file(s): ")[1]


@pytest.mark.parametrize(
    "module, main",
    [
        ("pliobot_sim.sim_node", "main"),
        ("pliobot_control.controller_node", "main"),
        ("pliobot_control.lab.study_cli", "main"),
    ],
)
def test_the_nodes_and_the_study_refuse_an_empty_config_dir_in_one_line(tmp_path, module, main):
    args = ["robustness", "--scenarios", "straight"] if module.endswith("study_cli") else []
    done = _python(
        f"import sys; from {module} import {main}; sys.exit({main}(sys.argv[1:]))", tmp_path, *args
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f"missing config file(s): {tmp_path}" in lines[0], done.stderr


def test_the_mission_imports_without_the_controller():
    """The mission (its schedule, the MissionSpec it reads, the Setpoint it gives) loads
    neither the controller nor its compiled kernel nor numba."""
    done = _python(
        "import sys, pliobot_control.mission\n"
        "print(sorted(m for m in ('pliobot_control.controller', "
        "'pliobot_control._tick_kernel', 'pliobot_control.dispatch', "
        "'pliobot_control.scenario', 'numba') if m in sys.modules))"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
