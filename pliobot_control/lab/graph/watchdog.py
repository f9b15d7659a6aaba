"""A run's progress in sim time and its watchdog: which node a stalled lockstep waits for.

    progress = Progress()                           # a bar on a terminal, a line a tenth piped
    next_report = report_progress(progress, scenario, t_s, next_report)
    if wall_s_without_a_tick > stall_limit_s(stall_s, tick):
        stalled = who_stalled(nodes)                # in-process: from the nodes themselves
        stalled = who_stalled_seen(tick, answered, setpoint, yaw=..., recording=...)  # processes

Both runners end a run that makes no tick for `--stall-s` of wall time (the first tick is
granted FIRST_TICK_ALLOWANCE_S more) and name the node that stopped answering.
"""

from __future__ import annotations

import sys
from typing import Any

from pliobot_control.scenario import Scenario
from pliobot_msgs_py.ros.senders import HOLD_LIMIT_S

FIRST_TICK_ALLOWANCE_S = HOLD_LIMIT_S
"""Extra wall time the stall watchdog grants the first tick: a node holds its first messages
until discovery names their sender (pliobot_msgs_py.ros.senders, at most HOLD_LIMIT_S), which on
a loaded machine takes seconds."""


class SimTime(str):
    """A progress line ("  NAME: sim time T / D s") that also carries its numbers."""

    def __new__(cls, name: str, t_s: float, duration_s: float):
        line = super().__new__(cls, f"  {name}: sim time {t_s:6.2f} / {duration_s:.2f} s")
        line.name, line.t_s, line.duration_s = name, t_s, duration_s
        return line


class Progress:
    """pliobot-run's progress in sim time: on a terminal a bar redrawn in place at every update;
    piped, a plain line per tenth of the run, each flushed at once (a log reads as it runs)."""

    def __init__(self, stream=None, tty: bool | None = None, width: int = 30):
        self.stream = stream if stream is not None else sys.stdout
        self.tty = bool(self.stream.isatty()) if tty is None else tty
        self.continuous = self.tty  # every update, not every tenth
        self.width = width
        self._drawn = False

    def __call__(self, line: str) -> None:
        if self.tty and isinstance(line, SimTime):
            fraction = (
                min(max(line.t_s / line.duration_s, 0.0), 1.0) if line.duration_s > 0 else 1.0
            )
            full = round(fraction * self.width)
            self.stream.write(
                f"\r  {line.name} [{'#' * full}{'.' * (self.width - full)}] "
                f"{line.t_s:6.2f} / {line.duration_s:.2f} s sim time"
            )
            self._drawn = True
        else:
            self.stream.write(f"{line}\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line (before the summary)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


def stall_limit_s(stall_s: float, tick: int) -> float:
    """Wall time without a tick after which the watchdog ends the run: `stall_s`, and for the
    first tick (tick or stamp 0) FIRST_TICK_ALLOWANCE_S more."""
    return stall_s + (FIRST_TICK_ALLOWANCE_S if tick == 0 else 0.0)


def report_progress(progress, scenario: Scenario, t_s: float, next_report: float) -> float:
    """Call `progress` with a SimTime line when a tenth of the run has passed (or at every call
    for a continuous one, a terminal's bar); returns the next tenth to report."""
    if progress is None:
        return next_report
    fraction = t_s / scenario.duration_s
    if getattr(progress, "continuous", False) or fraction >= next_report:
        progress(SimTime(scenario.name, t_s, scenario.duration_s))
        while next_report <= fraction:
            next_report += 0.1
    return next_report


_STALL_ROLES = {
    "pliobot_mission": "no yaw setpoint for tick {tick}",
    "pliobot_controller": "no command for tick {tick}",
    "pliobot_sim": "tick {tick} answered, not stepped",
    "pliobot_recorder": "tick {tick} held for the recorder",
}
"""What each node the lockstep waits on leaves undone when it stalls at `tick`, in the order a
tick passes through them (the watchdog's text, `who_stalled` and `who_stalled_seen`)."""


def _stalled(name: str, tick: int, why: str = "") -> str:
    """'pliobot_mission (no yaw setpoint for tick 50)', with `why` appended inside the brackets."""
    return f"{name} ({_STALL_ROLES[name].format(tick=tick)}{why})"


def who_stalled(nodes: dict[str, Any]) -> str:
    """In-process: which node the lockstep waits for, and for what (the sim waits for a command;
    the controller may wait for its setpoint; the recorder's handshake may hold the sim)."""
    sim = nodes["pliobot_sim"]
    if not sim.started:
        return f"pliobot_sim (tick 0 never started: {sim.start_wait()})"
    controller = nodes.get("pliobot_controller")
    tick = sim.state.tick
    stamp = tick * sim.ts_ns
    waiting_for = getattr(sim, "waiting_for_recorder", lambda: None)()
    if waiting_for:
        return waiting_for
    if controller is None:
        return _stalled("pliobot_controller", tick)
    if controller.join.answered_ns >= stamp:
        return _stalled("pliobot_sim", tick)
    if controller.join.awaiting_setpoint() == stamp:
        return _stalled("pliobot_mission", tick)
    return _stalled("pliobot_controller", tick)


def who_stalled_seen(
    tick: int,
    answered_tick: int,
    setpoint_tick: int,
    *,
    yaw: bool,
    recording: bool,
    stopped: set[str] = frozenset(),
) -> str:
    """As processes, from the watcher's side: which node the lockstep waits for at `tick`,
    given the latest tick whose command (`answered_tick`) and yaw setpoint (`setpoint_tick`)
    the watcher has seen.

    A node whose process is stopped (`NodeGraph.stopped()`) and that the lockstep waits on (the
    mission only with a yaw setpoint, the recorder only when recording) is named first, with
    ": its process is stopped": the watcher's topics cannot tell a mission stopped halfway
    through delivering its setpoint (the watcher has it, the controller not) from a stuck
    controller. Otherwise the topics decide: no command for the tick is the controller's,
    unless the setpoint it waits for is missing too; a command and no next tick, the sim's."""
    waited_on = {"pliobot_controller", "pliobot_sim"}
    if yaw:
        waited_on.add("pliobot_mission")
    if recording:
        waited_on.add("pliobot_recorder")
    for name in _STALL_ROLES:
        if name in stopped and name in waited_on:
            return _stalled(name, tick, ": its process is stopped")
    if answered_tick < tick:
        return _stalled(
            "pliobot_mission" if yaw and setpoint_tick < tick else "pliobot_controller", tick
        )
    return _stalled("pliobot_sim", tick)
