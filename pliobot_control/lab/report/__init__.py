"""The report: the paper's Section 3 suite run through the node graph in each leg model, judged
from its MCAP recordings only (pliobot_control.lab.recording, pliobot_control.lab.judge), so it
judges what the controller did, not what it believes; each figure with its spread over perturbed
starts (pliobot_control.lab.robustness), one number where it is exactly reproducible.

    pliobot-report --out docs/report          # main(): suite.run_suite, then write.write_report

suite.py: which scenarios and leg models, running them (and the mirror runs); rows.py: the
tables' rows, bounds and cells; figures.py: a PNG per scenario and leg model like Figs. 26-35;
first_swing.py: the pace's first swing against pliobot_sim.model.pace; write.py: report.md,
metrics.json, summary.md and the README's results block; narrative.md: the prose, its figures
filled from the run by narrative.py.
"""

from pliobot_control.lab.report.cli import main
from pliobot_control.lab.report.figures import plot_run
from pliobot_control.lab.report.suite import (
    BEYOND_SUITE, LEG_MODELS, PAPER_SUITE, SUITE, TROT_SUITE, mirror_run, mirror_runs, run_suite,
)
from pliobot_control.lab.report.write import SUPPORT_KEYS, write_report

__all__ = ["BEYOND_SUITE", "LEG_MODELS", "PAPER_SUITE", "SUITE", "SUPPORT_KEYS", "TROT_SUITE", "main",
           "mirror_run", "mirror_runs", "plot_run", "run_suite", "write_report"]
