"""One graph per ROS_DOMAIN_ID: a runner's check, through discovery, for another graph's nodes.

    check_domain(probe)      # DomainInUse naming the node found; before any graph node starts

start_nodes.DomainLock refuses a second graph started on this host; `check_domain` also finds
one on another host of the domain (what discovery has found by the time it is called).
"""

from __future__ import annotations

from pliobot_control.lab.start_nodes import DomainInUse
from pliobot_msgs_py.names import GRAPH_READERS


def check_domain(node) -> None:
    """DomainInUse if a graph node other than this process's is on the domain already (what
    discovery has found by now; start_nodes.DomainLock covers graphs started on this host)."""
    for name, namespace in node.get_node_names_and_namespaces():
        if name in GRAPH_READERS and name != node.get_name():
            raise DomainInUse(
                f"ROS_DOMAIN_ID {node.context.get_domain_id()} is in use by "
                f"another graph: found node {namespace.rstrip('/')}/{name}; "
                "not starting (set ROS_DOMAIN_ID to a free domain)"
            )
