"""The sim node's recorder handshake (docs/decisions.md#recorder-handshake), driven directly:
with `node.recorder_window_ticks` = W, the sim steps to tick k + 1 only while k + 1 is at most W
past the last tick the recorder holds (/pliobot/recorded). A command that comes too early is
held, counted once in `recorder_waits`, and stepped on the announcement that allows it; with no
recorder (W = 0) nothing is held. The sim's tick after every event is checked against that
closed form over a random sequence of commands and announcements."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from pliobot_msgs_py.cdr import NS_PER_S
from pliobot_msgs_py.ros import contract
from pliobot_sim.sim_node import SimNode

RATES = np.zeros(len(contract.ACTUATOR_NAMES))


def _announcement(tick: int, ts_ns: int) -> bytes:
    msg = contract.RECORDED.msg_type()
    msg.clock.sec, msg.clock.nanosec = divmod(tick * ts_ns, NS_PER_S)
    return serialize_message(msg)


@pytest.fixture
def started_sim(ros_context, request):
    """A sim node with the given window, marked started (its readers are not waited for)."""
    sim = SimNode(
        context=ros_context,
        parameter_overrides=[
            Parameter("node.recorder_window_ticks", value=request.param),
            Parameter("node.duration_s", value=1.0),
        ],
    )
    sim.started = True
    try:
        yield sim
    finally:
        sim.destroy_node()


@pytest.mark.parametrize("started_sim", [4], indirect=True)
def test_the_sim_steps_at_most_the_window_past_what_is_recorded(started_sim):
    sim, window = started_sim, 4
    rng = np.random.default_rng(7)
    recorded, commanded, waits = -1, 0, 0
    for _ in range(200):
        if rng.random() < 0.6:  # the controller answers the current tick
            if sim._held_rates is not None:  # a second answer would be a duplicate: skip
                continue
            commanded = sim.state.tick + 1
            allowed = sim.state.tick + 1 - recorded <= window
            waits += not allowed
            sim._on_command(None, sim.state.tick * sim.ts_ns, RATES)
        else:  # the recorder announces a later tick
            recorded = min(recorded + int(rng.integers(1, 4)), sim.state.tick)
            sim._on_recorded(_announcement(recorded, sim.ts_ns))
        assert sim.state.tick == min(commanded, recorded + window), (commanded, recorded)
        held = commanded > recorded + window
        assert sim.waiting_for_recorder() == (
            f"pliobot_recorder (recorded up to tick {recorded}, the sim at tick {sim.state.tick})"
            if held
            else None
        )
    assert sim.recorder_waits == waits > 0


@pytest.mark.parametrize("started_sim", [0], indirect=True)
def test_without_a_recorder_nothing_is_held(started_sim):
    sim = started_sim
    for tick in range(60):
        sim._on_command(None, tick * sim.ts_ns, RATES)
    assert sim.state.tick == 60 and sim.recorder_waits == 0 and sim._held_rates is None
