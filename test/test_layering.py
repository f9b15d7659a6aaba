"""The layer rule, enforced: what each module may load, checked in a fresh interpreter.

Layers, bottom to top (CONTRIBUTING.md):

1. `pliobot_msgs_py` pure files (names, angles, params, share): no ROS, no pybullet, no project
   package above them.
2. `pliobot_sim.model`: the robot and the paper's physics; numpy, and numba for compiled kernels (`model.compiled`, shared by the engine and the law).
3. Side by side: the simulator engine (`pliobot_sim`, pybullet) and the control law
   (`pliobot_control`); neither imports the other.
4. The nodes (`*_node.py`, `pliobot_msgs_py.ros`, contract, convert, recorder): rclpy.
5. The lab (`pliobot_control.lab`): the only code that composes the simulator, the control law
   and the ROS graph. Nothing below imports it.

Each module is imported alone in a new interpreter and its `sys.modules` compared with what its
layer forbids; a second check reads every project file's syntax tree and refuses an import of a
project module inside a function (a hidden import that steps around a cycle).
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pliobot_msgs_py", "pliobot_sim", "pliobot_control")


def _modules() -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            names.append(".".join(parts))
    return names


MODULES = _modules()


def _is_node(module: str) -> bool:
    return module.endswith("_node")


def _layer(module: str) -> str:
    if module.startswith("pliobot_control.lab"):
        return "lab"
    if _is_node(module) or module.startswith("pliobot_msgs_py.ros") or module in (
            "pliobot_msgs_py.contract", "pliobot_msgs_py.convert", "pliobot_msgs_py.diagnostics",
            "pliobot_msgs_py.mcap_io", "pliobot_msgs_py.mcap_writer",
            "pliobot_msgs_py.schemas"):
        return "ros"
    if module.startswith("pliobot_sim.model"):
        return "model"
    if module.startswith("pliobot_msgs_py"):
        return "base"
    if module.startswith("pliobot_sim.validation"):
        return "validation"
    if module.startswith("pliobot_sim"):
        return "engine"
    return "law"


# What a module of each layer must not load (module-name prefixes).
FORBIDDEN = {
    "base": ("rclpy", "pybullet", "pliobot_sim", "pliobot_control"),
    "model": ("rclpy", "pybullet", "pliobot_sim.simulator", "pliobot_control"),
    "engine": ("rclpy", "pliobot_control"),
    "validation": ("rclpy", "pliobot_control"),
    "law": ("rclpy", "pybullet", "pliobot_sim.simulator", "pliobot_control.lab"),
    "ros": ("pliobot_control.lab",),
    "lab": (),
}
# Nodes: the sim node never loads the control law; the control nodes never load pybullet.
NODE_FORBIDDEN = {
    "pliobot_sim.sim_node": ("pliobot_control",),
    "pliobot_control.controller_node": ("pybullet", "pliobot_sim.simulator"),
    "pliobot_control.mission_node": ("pybullet", "pliobot_sim.simulator"),
    "pliobot_msgs_py.recorder_node": ("pybullet", "pliobot_sim", "pliobot_control"),
    # Signal metrics are pure functions of recorded arrays: no controller, no scenario, no engine.
    "pliobot_control.lab.metrics": ("pybullet", "pliobot_sim.simulator", "pliobot_control.controller",
                                    "pliobot_control.scenario", "pliobot_control.guidance"),
}
# Lab modules that are pure (studies on many cores, metrics from arrays): no ROS.
LAB_WITHOUT_ROS = ("pliobot_control.lab.core_loop", "pliobot_control.lab.metrics",
                   "pliobot_control.lab.robustness", "pliobot_control.lab.open_loop",
                   "pliobot_control.lab.start_nodes", "pliobot_control.lab.judge", "pliobot_control.lab.run_data",
                   "pliobot_control.lab.executor", "pliobot_control.lab.gains",
                   "pliobot_control.lab.sensitivity", "pliobot_control.lab.study_cli")


def _forbidden(module: str) -> tuple[str, ...]:
    extra = NODE_FORBIDDEN.get(module, ())
    if module in LAB_WITHOUT_ROS:
        extra += ("rclpy",)
    base = () if _is_node(module) else FORBIDDEN[_layer(module)]
    if _is_node(module):
        base = FORBIDDEN["ros"]
    return base + extra


@pytest.fixture(scope="module")
def loaded() -> dict[str, list[str]]:
    """{module: sys.modules after importing it alone}, all from one child interpreter per module
    (imports are run in parallel children, two at a time)."""
    script = ("import importlib, json, sys; importlib.import_module(sys.argv[1]); "
              "print(json.dumps(sorted(sys.modules)))")
    result = {}
    procs = []
    for module in MODULES:
        procs.append((module, subprocess.Popen([sys.executable, "-c", script, module], cwd=ROOT,
                                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                               text=True)))
        if len(procs) >= 4:
            module0, proc = procs.pop(0)
            result[module0] = _collect(module0, proc)
    for module0, proc in procs:
        result[module0] = _collect(module0, proc)
    return result


def _collect(module: str, proc) -> list[str]:
    out, err = proc.communicate()
    if proc.returncode != 0:
        raise AssertionError(f"importing {module} alone failed: {err.strip().splitlines()[-1:]}")
    return json.loads(out)


@pytest.mark.parametrize("module", MODULES)
def test_module_loads_nothing_its_layer_forbids(module, loaded):
    bad = sorted({name for name in loaded[module]
                  for prefix in _forbidden(module) if name == prefix or name.startswith(prefix + ".")})
    assert not bad, f"{module} ({_layer(module)} layer) loads {', '.join(bad[:8])}"


def _function_imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for inner in ast.walk(node):
                if isinstance(inner, ast.ImportFrom):
                    name = "." * inner.level + (inner.module or "")
                elif isinstance(inner, ast.Import):
                    name = inner.names[0].name
                else:
                    continue
                if name.startswith(".") or name.split(".")[0] in PACKAGES:
                    found.append(f"{path.relative_to(ROOT)}:{inner.lineno} {name}")
    return found


def test_no_project_import_hides_in_a_function():
    found = [hit for package in PACKAGES for path in sorted((ROOT / package).rglob("*.py"))
             for hit in _function_imports(path)]
    assert not found, "imports of project modules inside functions:\n" + "\n".join(found)


def test_every_module_is_in_a_layer():
    assert len(MODULES) > 30
    assert {_layer(m) for m in MODULES} == {"base", "model", "engine", "validation", "law", "ros", "lab"}
