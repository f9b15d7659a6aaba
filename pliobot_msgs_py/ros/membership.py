"""Whether a publisher belongs to this run's graph: known by the run that started it, not by name.

    node.graph_member = same_participant(node)        # in process: the runner's own context
    node.graph_member = member_from_environment()     # as processes: the runner's children
    node.graph_member(gid)                            # True if the publisher is the run's

A node of the graph obeys its peers alone (pliobot_msgs_py.ros.senders), and a peer is named by
discovery. A name proves nothing: a node called `pliobot_mission` that is on the domain before
the run's own, and leaves before tick 0, was taken as the mission. So a run's nodes also check
where a publisher lives, from its GID, which Fast DDS builds from the participant's GUID prefix:
bytes 0-1 the vendor id (01 0f), 2-3 the host id, 4-5 the process id (its low 16 bits), 6-7 a
per-process random number, 8-11 the participant id (test/ros/test_membership.py holds this
layout to the running Fast DDS):

- In process (pliobot-run without --processes) every node of the graph shares the runner's
  context, so one participant: a peer's GID starts with the same 12 bytes as the node's own
  publishers' (`same_participant`).
- As processes, the runner's children are the graph (pliobot_control.lab.start_nodes.NodeGraph
  starts them, with GRAPH_OWNER_ENV set to its process id): a peer's GID names a process of
  this host whose parent is the runner (`owned_by`, from /proc).
- A node started by hand has neither: it trusts the names (`None`), as any ROS 2 graph does.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from pliobot_msgs_py.names import GRAPH_OWNER_ENV
from pliobot_msgs_py.proc_stat import PARENT, stat_fields
from pliobot_msgs_py.ros.rcl_api import publisher_gid

PREFIX_SIZE = 12
"""The GUID prefix's length: the bytes a participant's endpoints share."""
HOST_BYTES = slice(2, 4)
PID_BYTES = slice(4, 6)
PID_MASK = 0xFFFF
"""Fast DDS keeps the low 16 bits of the process id in the prefix (little-endian)."""

Member = Callable[[bytes], bool]


def same_participant(publisher) -> Member:
    """Members: the publishers of the participant `publisher` (an rclpy Publisher) is in."""
    prefix = publisher_gid(publisher)[:PREFIX_SIZE]
    return lambda gid: gid[:PREFIX_SIZE] == prefix


def parent_of(pid: int) -> int | None:
    """The parent process id of `pid` (/proc), None if it is gone."""
    fields = stat_fields(pid)
    return None if fields is None else int(fields[PARENT])


def children_of(owner: int) -> set[int]:
    """The process ids whose parent is `owner`."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and parent_of(int(entry.name)) == owner:
            out.add(int(entry.name))
    return out


def owned_by(owner: int, host: bytes) -> Member:
    """Members: the publishers of processes of this host (`host`: the host id bytes of one of
    this node's GIDs) that `owner` started."""

    def member(gid: bytes) -> bool:
        if gid[HOST_BYTES] != host:
            return False
        low = int.from_bytes(gid[PID_BYTES], "little")
        return any(pid & PID_MASK == low for pid in children_of(owner))

    return member


def host_of(publisher) -> bytes:
    """The host id bytes of rclpy `publisher`'s GID (the host `owned_by` checks)."""
    return publisher_gid(publisher)[HOST_BYTES]


def member_from_environment(publisher, environ=None) -> Member | None:
    """`owned_by` the runner named in GRAPH_OWNER_ENV (None if unset: a node started by hand)."""
    value = (os.environ if environ is None else environ).get(GRAPH_OWNER_ENV, "")
    if not value.isdigit():
        return None
    return owned_by(int(value), host_of(publisher))
