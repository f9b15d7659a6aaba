"""What a recording says it was made by: the project's version and the commit of its checkout.

    project_version()   # "0.1.0", the installed distribution's (pyproject.toml's) version
    project_commit()    # "3f2c...e1" (+ "-dirty" with uncommitted changes), or "unknown"
    provenance()        # {"version": ..., "commit": ...}: the recorder's `pliobot` metadata record

The commit is read with `git rev-parse HEAD` in the folder this package lives in, so an installed
wheel (no checkout) says "unknown"; no ROS here (base layer).
"""

from __future__ import annotations

import functools
import importlib.metadata
import subprocess
from pathlib import Path

DISTRIBUTION = "pliobot"


@functools.cache
def project_version() -> str:
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@functools.cache
def project_commit() -> str:
    head = _git("rev-parse", "HEAD")
    if not head:
        return "unknown"
    changes = _git("status", "--porcelain", "--untracked-files=no")
    return head + ("-dirty" if changes else "")


def provenance() -> dict[str, str]:
    return {"version": project_version(), "commit": project_commit()}
