"""The scripts' imports resolve: scripts/demo (README command 1) runs a Python block after its
graph run, and scripts/*.py are run by hand, so no other test imports what they name. Each
`from MODULE import NAME` of a project module must find NAME in MODULE (a module moved or a
package's `__init__` emptied would otherwise break README command 1 only at its last step)."""

from __future__ import annotations

import ast
import importlib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pliobot_msgs_py", "pliobot_sim", "pliobot_control")
HEREDOC = re.compile(r"<<'PY'\n(.*?)\nPY\n", re.S)


def python_of(path: Path) -> list[str]:
    """The Python a script runs: a .py file's text, or a shell script's <<'PY' blocks."""
    text = path.read_text(encoding="utf-8")
    return [text] if path.suffix == ".py" else HEREDOC.findall(text)


def unresolved_imports(source: str) -> list[str]:
    """The names that the module-level `from MODULE import NAME` lines of `source` do not find.
    Imports inside functions are left out: a benchmark picks its imports there by the layout of
    the tree it runs against (this one or an older commit)."""
    missing = []
    for node in ast.parse(source).body:
        if (
            isinstance(node, ast.ImportFrom)
            and node.module
            and node.module.split(".")[0] in PACKAGES
        ):
            module = importlib.import_module(node.module)
            missing += [
                f"{node.module}.{a.name}"
                for a in node.names
                if not hasattr(module, a.name)
                and importlib.util.find_spec(f"{node.module}.{a.name}") is None
            ]
    return missing


SCRIPTS = sorted(p for p in (ROOT / "scripts").iterdir() if p.suffix == ".py" or p.name == "demo")
SCRIPTS += sorted((ROOT / "test" / "benchmarks").glob("*.py")) + sorted(
    (ROOT / "test" / "studies").glob("*.py")
)
"""README command 1, the plots, and the benchmarks and studies (scripts, not collected)."""


@pytest.mark.parametrize("script", SCRIPTS, ids=[str(p.relative_to(ROOT)) for p in SCRIPTS])
def test_a_scripts_project_imports_resolve(script):
    blocks = python_of(script)
    assert blocks, f"{script.name}: no Python found"
    missing = [name for block in blocks for name in unresolved_imports(block)]
    assert not missing, f"{script.name} imports what does not exist: {', '.join(missing)}"


def test_the_check_finds_a_name_that_is_gone():
    assert unresolved_imports("from pliobot_control.lab.report import plot_run\n") == [
        "pliobot_control.lab.report.plot_run"
    ]
    assert unresolved_imports("from pliobot_control.lab.report.figures import plot_run\n") == []
