"""The robot's `/tf` from its odometry and actuator states: each tick's CDR TFMessage, paired by
stamp, and a viewer-rate stream of them in sim time (no ROS node, no clock).

    pairs = StampPairs()                          # a tick's pose and actuators, by their stamp
    pairs.offer(ODOM_SLOT, stamp_ns, pose)        # (stamp_ns, pose, actuators) once both are in
    data = tick_tf_cdr(frames, stamps_ns, poses, actuators)   # many ticks' /tf at once

    stream = RobotTfStream(frames, rate_hz=50.0)  # pliobot-state-publisher's core
    for stamp_ns, data in stream.offer_odometry(odom_cdr):    # or offer_actuator_states(...)
        publish(data)                             # the /tf of a tick that crossed a 1/rate step
    static = stream.static_cdr()                  # /tf_static, once (latched)

`frames` is a pliobot_sim.model.frames.RobotFrames (its `moving_frame_names`,
`leg_transform_values` and `static_transforms`): world -> base_link is the tick's odometry pose,
the legs' frames follow from its eight actuator positions (ACTUATOR_NAMES order). The encoding is
pliobot_msgs_py.ros.tf_message's. A recording's /tf (pliobot_control.lab.visual_channels), the
live view (pliobot_control.lab.live) and the state publisher (pliobot_sim.state_publisher_node)
all compute it here.

The stream keeps the viewer's rate in sim time: a tick is published when its stamp reaches the
next multiple of the period 1/rate (so at 50 Hz and a 1 ms control period, ticks 0, 20, 40, ...),
whatever the wall-clock pace of the run; the ticks in between are skipped before their bytes are
decoded. Pairing is by equal stamps: the odometry and the actuator states of a tick arrive
independently, either first; a pair drops every older pending input (that tick can no longer
pair), and at most `PENDING_TICKS` of each wait.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pliobot_msgs_py import graph_cdr
from pliobot_msgs_py.cdr import (
    cdr_joint_state,
    cdr_leading_stamp_ns,
    cdr_odometry_pose,
)
from pliobot_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, WORLD_FRAME
from pliobot_msgs_py.ros import tf_message as tfm
from pliobot_msgs_py.units import NS_PER_S

ODOM_SLOT = "odom"
STATE_SLOT = "state"
PENDING_TICKS = 100
"""Inputs of each slot that may wait for their other half (older ones are dropped first)."""


def tick_tf_cdr(frames, stamps_ns, poses, actuators) -> list[bytes]:
    """Each tick's /tf (tf2_msgs/TFMessage CDR): world -> base_link from its pose (x y z qx qy
    qz qw), then the legs' moving frames from its eight actuator positions, the kinematics in
    one vectorised call for all ticks (RobotFrames.leg_transform_values). Byte for byte
    `tf_message_cdr(frames.transforms(...), stamp)` of each (test/lab/test_visual_channels.py)."""
    names = ((WORLD_FRAME, BASE_FRAME),) + frames.moving_frame_names
    values = np.empty((len(stamps_ns), len(names), 7))
    values[:, 0] = poses
    values[:, 1:] = frames.leg_transform_values(actuators)
    return tfm.tf_messages_cdr(names, values, stamps_ns)


def actuator_positions(data) -> tuple[int, list[float] | None]:
    """(stamp_ns, the eight actuator positions in ACTUATOR_NAMES order) of an actuator-states
    message; None for the positions if it does not name each actuator with a position."""
    fixed = graph_cdr.ACTUATOR_STATES.read(data)  # the sim's layout; others are decoded
    if fixed is not None:
        return fixed[0], list(fixed[1][: len(ACTUATOR_NAMES)])
    states = cdr_joint_state(data)
    order = {name: i for i, name in enumerate(states.name)}
    try:
        return states.stamp_ns, [float(states.position[order[name]]) for name in ACTUATOR_NAMES]
    except (KeyError, IndexError):
        return states.stamp_ns, None


class StampPairs:
    """Each tick's odometry pose and actuator positions, paired by equal stamps."""

    def __init__(self, pending_ticks: int = PENDING_TICKS):
        if pending_ticks < 1:
            raise ValueError(f"pending_ticks = {pending_ticks} must be at least 1")
        self.pending_ticks = int(pending_ticks)
        self._pending = {ODOM_SLOT: {}, STATE_SLOT: {}}

    def offer(self, slot: str, stamp_ns: int, value) -> tuple[int, object, object] | None:
        """(stamp_ns, pose, actuators) once both halves of the tick stamped `stamp_ns` are in
        (this `value` completing it), else None; a pair drops every older pending input."""
        mine = self._pending[slot]
        other = self._pending[STATE_SLOT if slot == ODOM_SLOT else ODOM_SLOT]
        if stamp_ns not in other:
            mine[stamp_ns] = value
            while len(mine) > self.pending_ticks:
                del mine[min(mine)]
            return None
        paired = other.pop(stamp_ns)
        mine.pop(stamp_ns, None)
        for pending in self._pending.values():  # an older unpaired tick never will be
            for old in [s for s in pending if s < stamp_ns]:
                del pending[old]
        pose, actuators = (value, paired) if slot == ODOM_SLOT else (paired, value)
        return stamp_ns, pose, actuators

    def pending(self) -> dict[str, int]:
        """How many inputs of each slot wait for their other half."""
        return {slot: len(p) for slot, p in self._pending.items()}


def tf_period_ns(rate_hz: float) -> int:
    """The sim-time period of a /tf stream of `rate_hz` (ns, at least 1)."""
    if not rate_hz > 0:
        raise ValueError(f"rate_hz = {rate_hz!r} must be positive")
    return max(1, round(NS_PER_S / rate_hz))


class RobotTfStream:
    """The /tf of the ticks that reach each multiple of 1/`rate_hz` in sim time, from the CDR
    bytes of the odometry and the actuator states (module docstring)."""

    def __init__(self, frames, rate_hz: float, pending_ticks: int = PENDING_TICKS):
        self.frames = frames
        self.period_ns = tf_period_ns(rate_hz)
        self.next_ns = 0
        """The sim time the next published tick must reach (ns)."""
        self.pairs = StampPairs(pending_ticks)
        self.published = 0
        self.refused = 0
        """Actuator-states messages that do not name the eight actuators with positions."""

    def static_cdr(self, stamp_ns: int = 0) -> bytes:
        """/tf_static: the fixed frames (RobotFrames.static_transforms), stamped `stamp_ns`."""
        return tfm.tf_message_cdr(self.frames.static_transforms(), stamp_ns)

    def offer_odometry(self, data: bytes) -> list[tuple[int, bytes]]:
        """A nav_msgs/Odometry's CDR; the (stamp_ns, /tf CDR) it completes, if any."""
        stamp = cdr_leading_stamp_ns(data)
        if stamp < self.next_ns:
            return []
        return self._offer(ODOM_SLOT, stamp, cdr_odometry_pose(data))

    def offer_actuator_states(self, data: bytes) -> list[tuple[int, bytes]]:
        """A sensor_msgs/JointState (the actuator states) CDR; the (stamp_ns, /tf CDR) it
        completes, if any."""
        if cdr_leading_stamp_ns(data) < self.next_ns:
            return []
        stamp, positions = actuator_positions(data)
        return self._offer(STATE_SLOT, stamp, positions)

    def _offer(self, slot: str, stamp_ns: int, value) -> list[tuple[int, bytes]]:
        paired = self.pairs.offer(slot, stamp_ns, value)
        if paired is None:
            return []
        stamp, pose, actuators = paired
        if actuators is None:  # not the contract's eight actuators: nothing to draw
            self.refused += 1
            return []
        self.next_ns = (stamp // self.period_ns + 1) * self.period_ns
        self.published += 1
        return list(zip([stamp], self.tick_cdr([stamp], [pose], [actuators])))

    def tick_cdr(self, stamps_ns: Sequence[int], poses, actuators) -> list[bytes]:
        """The /tf of ticks given by their odometry poses (cdr.OdomPose) and actuators."""
        values = [(p.x, p.y, p.z, p.qx, p.qy, p.qz, p.qw) for p in poses]
        return tick_tf_cdr(self.frames, stamps_ns, values, actuators)
