"""One spelling of each unit suffix: a velocity is `_m_per_s`, never `_m_s`.

`_m_s` would read as metre-seconds beside `kd_m_s_per_deg` (the PID's m s / deg), so a name in
the code, the config files or the docs that ends in `_m_s` (or `_M_S`) is refused.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPELLED_AS_PRODUCT = re.compile(r"\b\w+_[mM]_[sS]\b")


def _tracked(*patterns: str) -> list[Path]:
    out = subprocess.run(
        ["git", "ls-files", *patterns], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    return [ROOT / line for line in out.splitlines()]


def offending_names(text: str) -> list[str]:
    return sorted(set(SPELLED_AS_PRODUCT.findall(text)))


def test_no_name_spells_a_velocity_as_m_s():
    found = {}
    for path in _tracked("*.py", "*.yaml", "*.md"):
        if path == Path(__file__).resolve():
            continue  # this file names the old spelling to refuse it
        names = offending_names(path.read_text(encoding="utf-8"))
        if names:
            found[str(path.relative_to(ROOT))] = names
    assert not found, f"names spelling m/s as _m_s (use _m_per_s): {found}"


def test_the_check_finds_the_old_spelling_and_spares_the_pid_gain():
    assert offending_names("diverge_speed_m_s: 1.0\nSPEED_M_S = 2") == [
        "SPEED_M_S",
        "diverge_speed_m_s",
    ]
    assert offending_names("kd_m_s_per_deg, speed_m_per_s, ki_m_per_deg_s") == []
