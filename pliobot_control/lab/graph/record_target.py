"""`pliobot-run --record PATH`: the path checked before anything starts, a dead run's leftovers
reclaimed.

    check_record_target("out/run.mcap", scenario, ros_args)   # ParameterError of one line

The checks are pliobot_msgs_py.mcap_target.target_problem's, which the recorder node makes too
(pliobot_msgs_py.recorder_node): not a link, a directory, a device, a FIFO or a socket, not one
of the run's inputs (the scenario file, a `--params-file` of `--ros-args`), not being written by
another run. Then the temporaries a dead run left beside the path are recovered or removed
(pliobot_msgs_py.mcap_recover.reclaim), each said in one line on stderr. docs/recording.md says
it in plain words.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from pliobot_control.scenario import Scenario
from pliobot_msgs_py.mcap_recover import reclaim
from pliobot_msgs_py.mcap_target import run_inputs, target_problem
from pliobot_msgs_py.params import ParameterError


def check_record_target(record: str, scenario: Scenario, ros_args: Sequence[str] = ()) -> None:
    """ParameterError of one line if the recording must not be written at `record` (module
    docstring), before anything starts; then a dead run's temporaries reclaimed, each said."""
    problem = target_problem(record, run_inputs(scenario.path, ros_args))
    if problem:
        raise ParameterError(f"--record {record}: {problem}")
    for note in reclaim(record):
        print(f"pliobot-run: --record {record}: {note}", file=sys.stderr, flush=True)
