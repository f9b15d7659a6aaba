"""What a `pliobot-run` run ended with: its exit statuses (`EXIT_STATUSES`) and its summary.

    summary = RunSummary(scenario="square", completed=True, reason="ok", ...)
    print(summary.text()); sys.exit(summary.status)

Both runners (in_process, processes) fill a RunSummary; `classes()` lists the exit statuses that
apply, gravest first, and `status` is the first of them. `expected_counts` and
`missing_messages` compare a recording with what a complete one of the run holds.
"""

from __future__ import annotations

import dataclasses
import math
import signal

from pliobot_control.lab.start_nodes import DOMAIN_IN_USE_STATUS
from pliobot_control.scenario import Scenario
from pliobot_msgs_py.names import PER_TICK_TOPIC_NAMES, YAW_SETPOINT_TOPIC

EXIT_STATUSES = {
    0: (
        "completed",
        "the run completed exactly: nothing refused or ignored, no timeout, the recording complete",
    ),
    1: (
        "failed",
        "the simulation diverged, a node died (named with its status or signal), or "
        "the wall-time limit was reached",
    ),
    2: (
        "bad input",
        "a scenario, parameter, output path or command-line error (one line, nothing started)",
    ),
    3: (
        "stalled",
        "no tick for --stall-s of wall time: the run was ended, naming the node that "
        "stopped answering",
    ),
    4: (
        "foreign traffic",
        "messages from a node that is not the graph's were seen and ignored "
        "(named by node); the result is unchanged",
    ),
    5: ("recording incomplete", "the recording misses messages, or could not be written"),
    6: (
        "refused inputs",
        "the graph's own nodes sent inputs refused or clamped (malformed, out of "
        "range, duplicate, stale, future, saturated rates)",
    ),
    7: (
        "timeouts",
        "a node waited for a peer longer than its timeout (in lockstep the result is still exact)",
    ),
    DOMAIN_IN_USE_STATUS: (
        "domain in use",
        "another graph runs on this ROS_DOMAIN_ID: refused to start, naming it",
    ),
    129: ("SIGHUP", "stopped by SIGHUP: every node stopped, the recording finished"),
    130: ("SIGINT", "stopped by SIGINT: every node stopped, the recording finished"),
    143: ("SIGTERM", "stopped by SIGTERM: every node stopped, the recording finished"),
}
"""pliobot-run's exit statuses (README, docs/design.md section 6): where several classes apply,
the lowest non-zero status but 2 wins (a signal first)."""
EXACT_DATA_STATUSES = (0, 4, 7)
"""The statuses whose recording holds the exact run: completed, or completed with foreign traffic
ignored or a wait past a timeout, both of which lockstep keeps out of the result (the report
judges these; a loaded machine makes waits past the timeout)."""
REFUSED_KINDS = ("refused", "duplicate", "stale", "future", "clamped")


@dataclasses.dataclass
class RunSummary:
    scenario: str
    completed: bool
    reason: str
    ticks: int
    sim_time_s: float
    wall_time_s: float
    final_position_m: tuple
    final_yaw_rad: float
    record: str | None
    published: dict
    recorded: dict | None  # messages per topic in the recording; None if it could not be read
    faults: dict = dataclasses.field(default_factory=dict)  # node -> {kind: count}
    foreign: dict = dataclasses.field(default_factory=dict)  # "/node on /topic" -> messages
    missing: dict = dataclasses.field(default_factory=dict)  # topic -> messages not recorded
    stalled: str | None = None  # the node that stopped answering, and on what
    signal: int | None = None  # the stop signal, if one ended the run
    domain_in_use: bool = False
    record_error: str | None = None
    recorder_waits: int | None = None  # ticks the sim waited for the recorder (not a fault)
    visual: dict = dataclasses.field(default_factory=dict)  # topic -> messages added after the run

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.nan

    def count(self, *kinds: str) -> int:
        """Faults of `kinds` summed over the nodes."""
        return sum(counts.get(kind, 0) for counts in self.faults.values() for kind in kinds)

    def classes(self) -> list[int]:
        """The exit statuses that apply to this run (EXIT_STATUSES), gravest first."""
        out = []
        if self.signal:
            out.append(128 + self.signal)
        if self.domain_in_use:
            out.append(DOMAIN_IN_USE_STATUS)
        elif self.stalled:
            out.append(3)
        elif not self.completed and not self.signal:
            out.append(1)
        if self.count("foreign") or self.foreign:
            out.append(4)
        if self.missing or self.record_error or (self.record and self.recorded is None):
            out.append(5)
        if self.count(*REFUSED_KINDS):
            out.append(6)
        if self.count("timeouts"):
            out.append(7)
        return out

    @property
    def status(self) -> int:
        """The exit status: the gravest class that applies, 0 when none does."""
        classes = self.classes()
        return classes[0] if classes else 0

    def text(self) -> str:
        x, y, z = self.final_position_m
        status = self.status
        if self.signal:
            head = f"STOPPED by {signal.Signals(self.signal).name}"
        elif not self.completed:
            head = f"FAILED ({self.reason})"
        elif status:
            head = "completed, but " + "; ".join(EXIT_STATUSES[c][0] for c in self.classes())
        else:
            head = "completed"
        lines = [
            f"scenario {self.scenario}: {head}",
            f"  ticks {self.ticks}, sim time {self.sim_time_s:.3f} s, wall time "
            f"{self.wall_time_s:.2f} s, real-time factor {self.real_time_factor:.2f}",
            f"  final position x {x * 100:+.3f} cm, y {y * 100:+.3f} cm, z {z * 1000:.3f} mm; "
            f"yaw {math.degrees(self.final_yaw_rad):+.2f} deg",
        ]
        if self.foreign or self.count("foreign"):
            sources = (
                ", ".join(f"{k} ({n})" for k, n in sorted(self.foreign.items()))
                or f"{self.count('foreign')} messages"
            )
            lines.append(f"  foreign traffic ignored: {sources}")
        for kinds, label in ((REFUSED_KINDS, "refused inputs"), (("timeouts",), "timeouts")):
            per_node = {
                node: {k: counts[k] for k in kinds if counts.get(k)}
                for node, counts in sorted(self.faults.items())
            }
            per_node = {node: c for node, c in per_node.items() if c}
            if per_node:
                lines.append(
                    f"  {label}: "
                    + "; ".join(
                        f"{node} " + ", ".join(f"{n} {k}" for k, n in c.items())
                        for node, c in per_node.items()
                    )
                )
        if self.record:
            lines.append(
                f"  recording {self.record} "
                + (
                    f"(not written: {self.record_error})"
                    if self.record_error
                    else "(no finished file to count)"
                    if self.recorded is None
                    else f"({sum(self.recorded.values())} messages)"
                )
            )
            if self.visual:
                lines.append(
                    "  added after the run: "
                    + ", ".join(f"{topic} {n}" for topic, n in self.visual.items())
                )
            if self.missing:
                lines.append(
                    "  recording incomplete: "
                    + ", ".join(f"{topic} misses {n}" for topic, n in sorted(self.missing.items()))
                )
        if status:
            lines.append(f"  exit status {status} ({EXIT_STATUSES[status][0]})")
        return "\n".join(lines)


def outcome_metadata(summary: RunSummary) -> dict[str, str]:
    """The recording's `pliobot_outcome` record (pliobot_msgs_py.mcap_io.OUTCOME_METADATA_NAME)
    of how the run ended: its exit status and class (EXIT_STATUSES), the reason, ticks, sim and
    wall time, and the summary's text as pliobot-run printed it."""
    status = summary.status
    return {
        "exit_status": str(status),
        "exit_class": EXIT_STATUSES[status][0],
        "completed": "true" if summary.completed else "false",
        "reason": summary.reason,
        "ticks": str(summary.ticks),
        "sim_time_s": repr(float(summary.sim_time_s)),
        "wall_time_s": repr(float(summary.wall_time_s)),
        "summary": summary.text(),
    }


def expected_counts(scenario: Scenario, ticks: int) -> dict[str, int]:
    """Messages per per-tick topic a complete recording of `ticks` ticks holds: one per tick
    0..ticks of each (the rates answer every state, the final one too), the setpoints in the
    yaw modes only."""
    yaw = scenario.mission.mode in ("yaw_schedule", "yaw_rate")
    return {name: ticks + 1 for name in PER_TICK_TOPIC_NAMES if yaw or name != YAW_SETPOINT_TOPIC}


def missing_messages(expected: dict[str, int], recorded: dict | None) -> dict[str, int]:
    """{topic: messages missing} of a recording against `expected` (empty when complete)."""
    if recorded is None:
        return {}
    return {
        topic: n - recorded.get(topic, 0)
        for topic, n in expected.items()
        if recorded.get(topic, 0) < n
    }
