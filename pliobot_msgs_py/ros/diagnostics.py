"""One-line construction of the `/diagnostics` messages every node publishes."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


def diagnostic(
    name: str, level: int, message: str, stamp: Time | None = None, **values
) -> DiagnosticArray:
    """A DiagnosticArray with one status; keyword values become key/value pairs (as strings)."""
    array = DiagnosticArray()
    if stamp is not None:
        array.header.stamp = stamp
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id="pliobot")
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    array.status.append(status)
    return array


FAULT_KINDS = ("refused", "duplicate", "stale", "future", "foreign", "timeouts", "clamped")
"""What a node counts against its inputs (docs/design.md section 6, "What a run refuses"):
refused (malformed or out of range), duplicate (a second message for a stamp already taken),
stale (for a tick already answered), future (beyond the window of ticks ahead), foreign (from a
publisher that is not the graph's own node), timeouts (a peer waited for beyond its timeout),
clamped (rates the simulator saturated)."""


class FaultTally:
    """A node's counts of refused, duplicate, stale, future and foreign inputs and of timeouts.

    `add(kind, topic, source)` counts one and says whether it is the first of its (kind, topic,
    source), which the node reports at once; the rest go into `summary()`, which the node
    publishes at most once a second and when it stops, so a flood of bad messages costs O(1)
    work each and no log line each. `foreign_sources` names the foreign publishers by node.
    """

    MAX_KEYS = 256
    """Distinct (kind, topic, source) kept apart; beyond, the source is '(others)' (bounded
    memory whatever a sender varies)."""

    def __init__(self):
        self.counts = {kind: 0 for kind in FAULT_KINDS}
        self._by_key: dict[tuple[str, str, str], int] = {}
        self.changed = False

    def add(self, kind: str, topic: str, source: str = "", n: int = 1) -> bool:
        if kind not in self.counts:
            raise ValueError(f"unknown fault kind {kind!r}; known: {FAULT_KINDS}")
        self.counts[kind] += n
        key = (kind, topic, source)
        if key not in self._by_key and len(self._by_key) >= self.MAX_KEYS:
            key = (kind, topic, "(others)")
        before = self._by_key.get(key, 0)
        self._by_key[key] = before + n
        self.changed = True
        return before == 0

    def __getitem__(self, kind: str) -> int:
        return self.counts[kind]

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def foreign_sources(self) -> dict[str, int]:
        """{'/node on /topic': messages} of the foreign publishers seen."""
        return {
            f"{source} on {topic}": n
            for (kind, topic, source), n in self._by_key.items()
            if kind == "foreign"
        }

    def report(self, name: str, stamp: Time | None = None) -> DiagnosticArray:
        """Node `name`'s input summary for /diagnostics (SUMMARY; pliobot-run reads the last one
        of each node); the tally counts as reported until its next fault."""
        self.changed = False
        return diagnostic(name, OK if not self.total else WARN, SUMMARY, stamp, **self.summary())

    def summary(self) -> dict[str, str]:
        """The counts as diagnostic key/values (every kind, then the foreign publishers)."""
        values = {kind: str(n) for kind, n in self.counts.items()}
        sources = self.foreign_sources()
        if sources:
            values["foreign_publishers"] = "; ".join(
                f"{k}: {n}" for k, n in sorted(sources.items())
            )
        return values


SUMMARY = "input summary"
"""The message of a node's FaultTally summary status (values: the counts; read by pliobot-run)."""
