"""The controller's stamp-keyed join: each tick's odometry, actuator state and setpoint, by stamp.

    join = StampJoin(period_ns=1_000_000, window_ticks=100, paired=True)
    fault = join.offer(ODOM, stamp_ns, pose)        # None when taken, else why not (a fault kind)
    join.offer(STATE, stamp_ns, positions)
    join.offer(SETPOINT, stamp_ns, yaw_rad)
    while (tick := join.pop_ready()) is not None:   # the earliest tick whose inputs are all in
        answer(tick.stamp_ns, tick.odom, tick.state, tick.setpoint)

The state of tick k (odometry and actuator state stamped t_k = k Ts) is answered with the
setpoint stamped t_k when the join is `paired`, never with another (docs/design.md section 6);
unpaired, a tick is ready with its odometry and state alone and its setpoint is None. An input
that cannot be taken changes nothing and `offer` says why, as the node counts it: off the tick
grid or negative ("refused"), for a tick already answered ("stale"), a second one for a pending
stamp ("duplicate"), or more than `window_ticks` ahead of the last tick answered ("future").
Answering tick k drops every pending input stamped at or before t_k (counted in
`Joined.dropped`: stale, never used).

Plain stamps and values: no ROS, no messages. The controller node (pliobot_control.
controller_node) joins its topics with it and the core loop (pliobot_control.lab.core_loop) its
ticks, so both pair inputs by one rule.
"""

from __future__ import annotations

import dataclasses
from typing import Any

ODOM = "odom"
STATE = "state"
SETPOINT = "setpoint"
SLOTS = (ODOM, STATE, SETPOINT)
"""The inputs a tick joins: its odometry, its actuator state and (paired) its setpoint."""


@dataclasses.dataclass(frozen=True)
class Joined:
    """A tick whose inputs are all in: their values, and how many older pending inputs its
    answer dropped (stale: a tick after them was answered first)."""

    stamp_ns: int
    odom: Any
    state: Any
    setpoint: Any  # the setpoint stamped `stamp_ns` (paired), else None
    dropped: int


class StampJoin:
    """Pending inputs by stamp (ns), each slot bounded by `window_ticks` ahead of the last tick
    answered; `answered_ns` is that tick's stamp (-1: none yet)."""

    def __init__(self, period_ns: int, window_ticks: int, paired: bool):
        if period_ns <= 0:
            raise ValueError(f"period_ns = {period_ns} must be positive")
        if window_ticks < 1:
            raise ValueError(f"window_ticks = {window_ticks} must be at least 1")
        self.period_ns = int(period_ns)
        self.window_ticks = int(window_ticks)
        self.paired = bool(paired)
        self.answered_ns = -1
        self._pending: dict[str, dict[int, Any]] = {slot: {} for slot in SLOTS}

    def fault(self, slot: str, stamp_ns: int) -> str | None:
        """Why an input of `slot` stamped `stamp_ns` cannot be taken, or None: off the tick grid
        (refused), already answered (stale), already pending (duplicate), too far ahead
        (future)."""
        if stamp_ns < 0 or stamp_ns % self.period_ns:
            return "refused"
        if stamp_ns <= self.answered_ns:
            return "stale"
        if stamp_ns in self._pending[slot]:
            return "duplicate"
        if stamp_ns > max(self.answered_ns, 0) + self.window_ticks * self.period_ns:
            return "future"
        return None

    def offer(self, slot: str, stamp_ns: int, value: Any) -> str | None:
        """Take `value` for the tick stamped `stamp_ns`, or return the fault kind that refuses
        it (`fault`; the join is then unchanged)."""
        fault = self.fault(slot, stamp_ns)
        if fault is None:
            self._pending[slot][stamp_ns] = value
        return fault

    def _earliest_measured(self) -> int | None:
        """The earliest stamp whose odometry and state are both in, or None."""
        states = self._pending[STATE]
        ready = [stamp for stamp in self._pending[ODOM] if stamp in states]
        return min(ready) if ready else None

    def awaiting_setpoint(self) -> int | None:
        """Paired: the stamp of the earliest measured tick that waits for its setpoint, or None."""
        stamp = self._earliest_measured()
        if not self.paired or stamp is None or stamp in self._pending[SETPOINT]:
            return None
        return stamp

    def pop_ready(self) -> Joined | None:
        """The earliest tick whose inputs are all in, answered (its inputs and every older
        pending one taken out), or None while there is none."""
        stamp = self._earliest_measured()
        if stamp is None:
            return None
        setpoints = self._pending[SETPOINT]
        if self.paired and stamp not in setpoints:
            return None
        odom = self._pending[ODOM].pop(stamp)
        state = self._pending[STATE].pop(stamp)
        setpoint = setpoints.pop(stamp) if self.paired else None
        self.answered_ns = stamp
        dropped = 0
        for pending in self._pending.values():
            for old in [s for s in pending if s <= stamp]:
                del pending[old]
                dropped += 1
        return Joined(stamp, odom, state, setpoint, dropped)
