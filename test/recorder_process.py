"""A pliobot-record process started alone, for the tests that signal or kill it.

child = start_recorder(tmp_path, tmp_path / "out.mcap", stderr=subprocess.PIPE, text=True)
"""

import os
import subprocess
import sys
from pathlib import Path

RECORD = Path(sys.executable).with_name("pliobot-record")


def start_recorder(tmp_path: Path, output_path: Path, **popen) -> subprocess.Popen:
    """pliobot-record writing `output_path`, its parameters in a file under `tmp_path`; `popen`
    goes to subprocess.Popen (stderr, text)."""
    params = tmp_path / "params.yaml"
    params.write_text(
        f"pliobot_recorder:\n  ros__parameters:\n    node:\n      output_path: {output_path}\n"
    )
    return subprocess.Popen(
        [str(RECORD), "--ros-args", "--params-file", str(params)], env=dict(os.environ), **popen
    )
