"""Imported by the report's fork server (graph_child.GraphRunServer) before it forks the first
graph run: importing it loads the node graph and every compiled kernel (graph_child.warm), which
each forked run then inherits. Nothing else imports it."""

from pliobot_control.lab.report.graph_child import warm

warm()
