"""docs/faults.md, the table of fault and bad-input cases: every row names at least one test, and
every test it names exists (a `def` of that name in that file), so no row outlives its test."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "faults.md"
REFERENCE = re.compile(r"(test/[\w/]+\.py)::(test_\w+)")


def _rows() -> list[str]:
    rows = []
    for line in TABLE.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) == 3 and cells[0] not in ("case", "---"):
            rows.append(line)
    return rows


def test_every_row_names_a_test_that_exists():
    rows = _rows()
    assert len(rows) >= 30, len(rows)  # the table as written; a lost section shows here
    missing = []
    for row in rows:
        found = REFERENCE.findall(row.rsplit("|", 2)[1])
        assert found, f"a row of docs/faults.md names no test: {row[:80]}"
        for path, name in found:
            source = ROOT / path
            if not source.is_file() or not re.search(
                rf"^(async )?def {name}\(", source.read_text(), re.M
            ):
                missing.append(f"{path}::{name}")
    assert not missing, missing


def test_the_checker_finds_a_missing_test(tmp_path):
    """The reference pattern and the def check, on a made-up row and file."""
    row = "| x | y | test/none.py::test_not_there, test/test_fault_table.py::test_no_such |"
    found = REFERENCE.findall(row)
    assert found == [
        ("test/none.py", "test_not_there"),
        ("test/test_fault_table.py", "test_no_such"),
    ]
    text = (ROOT / "test/test_fault_table.py").read_text()
    assert not re.search(r"^def test_no_such\(", text, re.M)
    assert re.search(r"^def test_the_checker_finds_a_missing_test\(", text, re.M)
