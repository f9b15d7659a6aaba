"""The report: the paper's Section 3 suite run through the node graph in each leg model, judged
from its MCAP recordings only (pliobot_control.lab.recording, pliobot_control.lab.judge), so it
judges what the controller did, not what it believes; each figure with its spread over perturbed
starts (pliobot_control.lab.robustness), one number where it is exactly reproducible.

    pliobot-report --out docs/report   # cli.main: graph_child.run_suite, then write.write_report

cli.py: the command; suite.py: which scenarios and leg models, and the mirror runs (through the
cores); graph_child.py: running the suite through the node graph, each run forked warm; rows.py:
the tables' rows, bounds and cells; figures.py: a PNG per scenario and leg model like Figs.
26-35; first_swing.py: the pace's first swing against pliobot_sim.model.pace; write.py:
report.md, metrics.json, summary.md and the README's results block; narrative.md: the prose, its
figures filled from the run by narrative.py.

Importing the package loads none of its modules: only cli, graph_child and graph_server_preload
load the node graph (and rclpy); the others are ROS-free.
"""
