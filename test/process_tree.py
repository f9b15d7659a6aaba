"""The processes below a process, read from /proc (pliobot_msgs_py.proc_stat): what the tests of
killed runs count before and after."""

from __future__ import annotations

from pliobot_msgs_py.proc_stat import PARENT, PROC, stat_fields


def descendants(pid: int) -> set[int]:
    """Every process below `pid` (children, their children, ...)."""
    parents = {}
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            fields = stat_fields(int(entry.name))
            if fields is not None:
                parents[int(entry.name)] = int(fields[PARENT])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found
