"""The benchmarks' name for a checkout: its short commit, and whether its tracked files differ
from it.

from _trees import commit_of        # the benchmarks run as scripts from this folder
commit_of(Path("/tmp/base"))        # "1c6905a", "c48bfa0 with changes", "not a git checkout"
"""

from __future__ import annotations

import subprocess
from pathlib import Path


def commit_of(tree: Path) -> str:
    done = subprocess.run(
        ["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    )
    if done.returncode:
        return "not a git checkout"
    dirty = subprocess.run(
        ["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
        capture_output=True,
        text=True,
    ).stdout.strip()
    return done.stdout.strip() + (" with changes" if dirty else "")
