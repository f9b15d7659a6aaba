"""A process's /proc/PID/stat, read once and split the one safe way (proc(5)).

    fields = stat_fields(pid)     # None if there is no such process (or no /proc)
    fields[STATE], int(fields[PARENT]), int(fields[START_TIME])

The line is "PID (COMM) STATE PPID ...", and COMM may hold spaces and parentheses, so the fields
are what follows the last ")": the runner reads a node's state (stopped?), the graph its
members' parents, the clean-up a run folder's process start time, all through this.
"""

from __future__ import annotations

from pathlib import Path

PROC = Path("/proc")
STATE = 0
"""Index of the state letter (proc(5) field 3: R, S, T stopped, t traced, Z, ...)."""
PARENT = 1
"""Index of the parent process id (field 4)."""
START_TIME = 19
"""Index of the start time, clock ticks since boot (field 22)."""


def stat_fields(pid: int, proc: Path = PROC) -> list[str] | None:
    """The fields of /proc/PID/stat after the command (field 3 on), or None when it cannot be
    read (no such process, no /proc)."""
    try:
        text = (proc / str(pid) / "stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[-1].split()
    return fields or None
