"""pybullet's banner is silenced (pliobot_sim.bullet): importing and connecting print nothing, at
the file-descriptor level, while what the program itself prints before and after comes through in
order, piped (the case where C's stdio buffers a banner until exit)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import os, sys
print("before", flush=True)
os.write(2, b"err-before\\n")
from pliobot_sim.simulator import Simulator
sim = Simulator()
sim.reset()
from pliobot_sim.bullet import connect, pb
connect(pb.DIRECT).disconnect()
print("after")
os.write(2, b"err-after\\n")
"""


def test_import_and_connect_print_nothing_but_the_programs_own_lines():
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "before\nafter\n"
    assert done.stderr == "err-before\nerr-after\n"
