"""The layer rule as an allowlist, checked two ways: statically by import-linter, at run time by
what each module loads.

The layers, bottom to top, are the `layers` contract of `[tool.importlinter]` in pyproject.toml
(CONTRIBUTING.md#the-layer-rule says what each holds). A module may import from its own layer
and the layers below it, nothing else: an import that no contract allows is refused.

1. `test_import_contracts_hold` runs `lint-imports` (import-linter) on the tree: the layers
   contract and the contracts beside it (engine and law apart, rclpy only where allowed, pybullet
   only in the engine and the lab, the metrics pure).
2. `test_every_module_is_in_exactly_one_layer`: the layers contract names every project module
   (through a package or the module itself) exactly once, so a new module must be placed; and
   `test_the_rclpy_rule_places_every_module`: each module either may load rclpy (the
   `rclpy-importers` contract's allowed importers) or must not (the `rclpy-only-in-ros-layers`
   contract's sources), never both, never neither.
3. `test_an_upward_import_is_refused`: the regression cases, each an import injected into a copy
   of the tree, that the contracts must refuse (lint-imports run on the copy, not the installed
   tree).
4. `test_module_loads_only_what_its_layer_allows`: each module imported alone in a new
   interpreter; every third-party package in its `sys.modules` must be in its layer's allowlist.
5. `test_no_project_import_hides_in_a_function`: an import of a project module inside a function
   (a hidden import that steps around a cycle or a layer) is refused.
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pliobot_msgs_py", "pliobot_sim", "pliobot_control")
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def _modules(root: Path = ROOT) -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            names.append(".".join(parts))
    return names


MODULES = _modules()
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
    "importlinter"
]
CONTRACTS = {c["id"]: c for c in CONFIG["contracts"]}


def _layer_entries() -> list[list[str]]:
    """The layers contract's layers, bottom first, each a list of module names."""
    return [
        re.split(r"\s*[|:]\s*", layer.strip()) for layer in reversed(CONTRACTS["layers"]["layers"])
    ]


def _under(module: str, entry: str) -> bool:
    return module == entry or module.startswith(entry + ".")


def _covering(module: str, entries: list[str]) -> list[str]:
    return [entry for entry in entries if _under(module, entry)]


def layer_of(module: str) -> int:
    """The index (0 = bottom) of the layer that holds `module`; LookupError unless exactly one
    entry of the layers contract holds it."""
    hits = [i for i, entry in enumerate(_layer_entries()) for name in entry if _under(module, name)]
    if len(hits) != 1:
        raise LookupError(f"{module} is in {len(hits)} layers of the layers contract")
    return hits[0]


def _placed_modules() -> list[str]:
    """Every project module but the three top-level packages' own (empty) __init__."""
    return [m for m in MODULES if m not in PACKAGES]


def _lint_imports(tree: Path) -> subprocess.CompletedProcess:
    """lint-imports on the packages under `tree` (its directory first on the path, so a copy is
    analysed, not the installed tree), with wide output so no contract name wraps."""
    env = dict(os.environ, PYTHONPATH=str(tree), COLUMNS="400")
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache", "--config", str(tree / "pyproject.toml")],
        cwd=tree,
        capture_output=True,
        text=True,
        env=env,
    )


def test_import_contracts_hold():
    result = _lint_imports(ROOT)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    kept = re.search(r"Contracts: (\d+) kept, (\d+) broken", result.stdout)
    assert kept and int(kept.group(1)) == len(CONTRACTS) and kept.group(2) == "0", result.stdout


def test_every_module_is_in_exactly_one_layer():
    placed = {module: layer_of(module) for module in _placed_modules()}
    assert len(placed) > 80
    assert set(placed.values()) == set(range(len(_layer_entries())))  # no layer is empty


def test_a_module_the_layers_do_not_name_is_refused():
    with pytest.raises(LookupError, match="in 0 layers"):
        layer_of("pliobot_control.unplaced")
    with pytest.raises(LookupError, match="in 0 layers"):
        layer_of("pliobot_msgs_py.unplaced")
    assert layer_of("pliobot_sim.model.unplaced") == layer_of("pliobot_sim.model.piezo")


def test_the_rclpy_rule_places_every_module():
    """Each module file is in exactly one of the two rclpy contracts. A package whose modules the
    two split (`lab`, `lab.graph`, `lab.report`) is in neither: its __init__ is held to the pure
    lab's allowlist at run time (test_module_loads_only_what_its_layer_allows), so an __init__
    that imports a graph runner is refused there."""
    may = CONTRACTS["rclpy-importers"]["allowed_importers"]
    never = CONTRACTS["rclpy-only-in-ros-layers"]["source_modules"]
    misplaced = []
    for module in _placed_modules():
        places = len(_covering(module, may)) + len(_covering(module, never))
        split_package = (ROOT / module.replace(".", "/")).is_dir()
        if places != 1 and not (split_package and places == 0):
            misplaced.append(f"{module} ({places} places)")
    assert not misplaced, (
        "modules the rclpy contracts (rclpy-importers, "
        "rclpy-only-in-ros-layers) do not place exactly once: " + ", ".join(misplaced)
    )
    assert _allowed_groups("pliobot_control.lab.report") == PURE_LAB


# Each an import that breaks a rule, written into a copy of the tree (file, line to add, the
# contract that must refuse it).
INJECTED = [
    ("pliobot_sim/model/turning.py", "import pliobot_sim.config", "layers"),  # model -> engine
    ("pliobot_control/gait.py", "import pliobot_sim.legs.motion", "law-apart-from-engine"),
    ("pliobot_control/pid.py", "import pliobot_sim.description", "law-apart-from-engine"),
    ("pliobot_msgs_py/names.py", "import pliobot_msgs_py.mcap_io", "layers"),  # base -> MCAP
    ("pliobot_msgs_py/compiled.py", "import pliobot_sim.model.piezo", "layers"),  # base -> model
    ("pliobot_msgs_py/cdr.py", "import pliobot_msgs_py.ros.convert", "layers"),  # CDR -> ROS glue
    ("pliobot_sim/model/piezo.py", "import pliobot_control.gait", "layers"),  # model -> law
    ("pliobot_control/controller.py", "import pliobot_msgs_py.ros.senders", "layers"),  # law -> ROS
    ("pliobot_msgs_py/ros/convert.py", "import pliobot_sim.sim_node", "layers"),  # ROS glue -> node
    ("pliobot_sim/sim_node.py", "import pliobot_control.lab.metrics", "layers"),  # node -> lab
    ("pliobot_sim/simulator.py", "import pliobot_control.pid", "engine-apart-from-law"),
    ("pliobot_control/lab/metrics.py", "import rclpy", "rclpy-importers"),
    ("pliobot_control/lab/metrics.py", "import rclpy", "rclpy-only-in-ros-layers"),
    (
        "pliobot_control/lab/graph/outcome.py",
        "import pliobot_msgs_py.ros.contract",
        "rclpy-only-in-ros-layers",
    ),  # rclpy, indirectly
    (
        "pliobot_control/lab/report/suite.py",
        "import pliobot_control.lab.report.graph_child",
        "rclpy-only-in-ros-layers",
    ),
    ("pliobot_control/pid.py", "import pybullet", "pybullet-only-in-engine"),
    ("pliobot_msgs_py/ros/scene.py", "import pybullet", "pybullet-only-in-engine"),
    ("pliobot_control/lab/metrics.py", "import pliobot_control.controller", "metrics-pure"),
    (
        "pliobot_control/mission.py",
        "import pliobot_control.dispatch",
        "mission-apart-from-controller",
    ),
    (
        "pliobot_control/mission.py",
        "import pliobot_control.scenario",
        "mission-apart-from-controller",
    ),
]


@pytest.fixture(scope="module")
def tree_copy(tmp_path_factory) -> Path:
    copy = tmp_path_factory.mktemp("tree")
    for package in PACKAGES:
        shutil.copytree(
            ROOT / package,
            copy / package,
            ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"),
        )
    shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
    return copy


def test_the_copy_is_what_lint_imports_analyses(tree_copy):
    """An injected import that only the copy holds breaks its contract: lint-imports reads the
    copy's files, not the checkout's or the installed ones."""
    assert _lint_imports(tree_copy).returncode == 0
    assert sorted(_modules(tree_copy)) == sorted(MODULES)


@pytest.mark.parametrize(
    "path, line, contract", INJECTED, ids=[f"{p}:{n}:{c}" for p, n, c in INJECTED]
)
def test_an_upward_import_is_refused(tree_copy, path, line, contract):
    assert contract in CONTRACTS
    target = tree_copy / path
    original = target.read_text(encoding="utf-8")
    target.write_text(original + f"\n{line}  # injected by test_layering\n", encoding="utf-8")
    try:
        result = _lint_imports(tree_copy)
    finally:
        target.write_text(original, encoding="utf-8")
    assert result.returncode != 0, f"{path}: `{line}` was not refused\n{result.stdout[-3000:]}"
    assert f"{CONTRACTS[contract]['name']} BROKEN" in result.stdout, result.stdout[-3000:]


# --- What a module loads at run time ------------------------------------------------------------

# Third-party top-level packages, by group. A layer lists the groups it may load; anything else is
# refused.
GROUPS = {
    "config": ("yaml",),
    "numeric": ("numpy",),
    # numba brings llvmlite and loads scipy when it finds it; scipy loads numpy.f2py, which
    # loads charset_normalizer when it finds it.
    "compile": ("numba", "llvmlite", "scipy", "charset_normalizer"),
    "mcap": ("mcap", "zstandard", "lz4"),
    "bullet": ("pybullet", "pybullet_utils"),
    # ROS message packages, without rclpy: what pliobot_msgs_py.ros.convert and diagnostics load
    "ros_msgs": (
        "rosidl_parser",
        "rosidl_runtime_py",
        "rosidl_pycommon",
        "builtin_interfaces",
        "*_msgs",
        "*_interfaces",
    ),
    "rclpy": ("rclpy", "rpyutils", "ament_index_python"),
    "mcap_ros2": ("mcap_ros2",),
    "foxglove": ("foxglove",),
    # the Gymnasium environments (the learn extra) and the example's CMA-ES (the design extra)
    "learn": ("gymnasium", "farama_notifications", "cloudpickle", "typing_extensions", "cmaes"),
    "plot": (
        "matplotlib",
        "PIL",
        "kiwisolver",
        "cycler",
        "pyparsing",
        "dateutil",
        "six",
        "fontTools",
        "contourpy",
        "packaging",
    ),
}
# The interpreter's own and the venv's start-up machinery, never a dependency of ours.
INFRASTRUCTURE = re.compile(r"^(_.*|__main__|cython_runtime|ros_wheels_bootstrapper)$")

BASE = ("config", "numeric", "compile")
GRAPH = tuple(GROUPS)
"""The lab's modules that run or serve the graph: everything (the rclpy-importers contract's)."""
PURE_LAB = BASE + ("bullet", "plot", "mcap", "mcap_ros2", "ros_msgs")
"""The rest of the lab: the simulator, the plots and the recordings, never rclpy."""
RUNTIME_RULES = [
    # first match wins
    ("pliobot_msgs_py.ros", BASE + ("mcap_ros2", "ros_msgs", "rclpy")),
    ("pliobot_msgs_py.recorder_node", BASE + ("mcap", "mcap_ros2", "ros_msgs", "rclpy")),
    ("pliobot_msgs_py.mcap_io", BASE + ("mcap",)),
    ("pliobot_msgs_py.mcap_writer", BASE + ("mcap",)),
    ("pliobot_msgs_py.mcap_recover", BASE + ("mcap",)),
    ("pliobot_msgs_py", BASE),
    ("pliobot_sim.model", BASE),
    ("pliobot_sim.sim_node", BASE + ("bullet", "ros_msgs", "rclpy")),
    ("pliobot_sim.state_publisher_node", BASE + ("ros_msgs", "rclpy")),  # never pybullet
    ("pliobot_sim", BASE + ("bullet",)),
    ("pliobot_control.controller_node", BASE + ("ros_msgs", "rclpy")),
    ("pliobot_control.mission_node", BASE + ("ros_msgs", "rclpy")),
    *(
        (module, GRAPH)
        for module in CONTRACTS["rclpy-importers"]["allowed_importers"]
        if module.startswith("pliobot_control.lab")
    ),
    ("pliobot_control.lab.gym", PURE_LAB + ("learn",)),
    ("pliobot_control.lab.gym_example", PURE_LAB + ("learn",)),
    ("pliobot_control.lab", PURE_LAB),
    ("pliobot_control", BASE),
]


def _allowed_groups(module: str) -> tuple[str, ...]:
    """The groups `module` may load: the first rule of RUNTIME_RULES that holds it."""
    for prefix, groups in RUNTIME_RULES:
        if _under(module, prefix):
            return groups
    raise LookupError(module)


def _matches(name: str, allowed: tuple[str, ...]) -> bool:
    return any(
        name == pattern or (pattern.startswith("*") and name.endswith(pattern[1:]))
        for group in allowed
        for pattern in GROUPS[group]
    )


@pytest.fixture(scope="module")
def loaded() -> dict[str, list[str]]:
    """{module: third-party top-level names in sys.modules after importing it alone}, each from a
    child interpreter of its own (up to four at a time)."""
    script = (
        "import importlib, json, sys; importlib.import_module(sys.argv[1]); "
        "print(json.dumps(sorted({m.split('.')[0] for m in sys.modules} "
        "- set(sys.stdlib_module_names))))"
    )
    result = {}
    procs = []
    for module in MODULES:
        procs.append(
            (
                module,
                subprocess.Popen(
                    [sys.executable, "-c", script, module],
                    cwd=ROOT,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                ),
            )
        )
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
def test_module_loads_only_what_its_layer_allows(module, loaded):
    allowed = _allowed_groups(module)
    bad = sorted(
        name
        for name in loaded[module]
        if name not in PACKAGES and not INFRASTRUCTURE.match(name) and not _matches(name, allowed)
    )
    assert not bad, (
        f"{module} loads {', '.join(bad[:8])}, which its layer "
        f"({', '.join(allowed)}) does not allow"
    )


def test_the_runtime_allowlist_refuses_what_it_does_not_name():
    assert not _matches("rclpy", _allowed_groups("pliobot_control.lab.metrics"))
    assert not _matches("rclpy", _allowed_groups("pliobot_control.lab.report.write"))
    assert _matches("rclpy", _allowed_groups("pliobot_control.lab.graph.in_process"))
    assert not _matches("pybullet", _allowed_groups("pliobot_control.pid"))
    assert not _matches("pybullet", _allowed_groups("pliobot_control.controller_node"))
    assert not _matches("mcap", _allowed_groups("pliobot_msgs_py.names"))
    assert not _matches("mcap", _allowed_groups("pliobot_msgs_py.cdr"))
    assert not _matches("foxglove", _allowed_groups("pliobot_control.lab.recording"))
    assert _matches("geometry_msgs", _allowed_groups("pliobot_msgs_py.ros.senders"))
    assert not _matches("an_unknown_package", GRAPH)
    with pytest.raises(LookupError):
        _allowed_groups("another_package.module")


def _function_imports(path: Path, root: Path = ROOT) -> list[str]:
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
                    found.append(f"{path.relative_to(root)}:{inner.lineno} {name}")
    return found


def test_no_project_import_hides_in_a_function():
    found = [
        hit
        for package in PACKAGES
        for path in sorted((ROOT / package).rglob("*.py"))
        for hit in _function_imports(path)
    ]
    assert not found, "imports of project modules inside functions:\n" + "\n".join(found)


def test_a_project_import_in_a_function_is_found(tmp_path):
    source = tmp_path / "module.py"
    source.write_text(
        "import numpy\n\n\ndef f():\n    from pliobot_sim import simulator\n"
        "    import json\n    from . import sibling\n"
    )
    assert _function_imports(source, tmp_path) == ["module.py:5 pliobot_sim", "module.py:7 ."]
