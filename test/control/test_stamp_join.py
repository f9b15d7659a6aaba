"""The controller's stamp-keyed join (pliobot_control.stamp_join), without rclpy.

Every value offered is tagged with the slot and tick it was sent for, so a joined tick proves its
own pairing: odometry, state and setpoint of one tick, never of another. The expected order and
faults come from the rule as the docstring states it, computed here independently
(`_expected_faults`).
"""

from __future__ import annotations

import random
import subprocess
import sys

import pytest

from pliobot_control.stamp_join import ODOM, SETPOINT, SLOTS, STATE, StampJoin

TS_NS = 1_000_000
WINDOW = 100


def _offer_tick(join: StampJoin, tick: int, slots=SLOTS) -> list[str | None]:
    return [join.offer(slot, tick * TS_NS, (slot, tick)) for slot in slots]


def _drain(join: StampJoin) -> list:
    out = []
    while (joined := join.pop_ready()) is not None:
        out.append(joined)
    return out


def _assert_paired(joined, tick: int, paired: bool = True) -> None:
    assert joined.stamp_ns == tick * TS_NS
    assert joined.odom == (ODOM, tick) and joined.state == (STATE, tick)
    assert joined.setpoint == ((SETPOINT, tick) if paired else None)


def test_the_join_loads_no_ros():
    loaded = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, pliobot_control.stamp_join; "
            "print(sorted(m for m in sys.modules if m.startswith(('rclpy', "
            "'rosidl', 'pliobot'))))",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert loaded.stdout.strip() == "['pliobot_control', 'pliobot_control.stamp_join']"


def test_in_order_each_tick_is_answered_with_its_own_inputs():
    join = StampJoin(TS_NS, WINDOW, paired=True)
    for tick in range(20):
        assert _offer_tick(join, tick) == [None, None, None]
        (joined,) = _drain(join)
        _assert_paired(joined, tick)
        assert joined.dropped == 0 and join.answered_ns == tick * TS_NS


def test_a_measured_tick_waits_for_its_setpoint_and_only_for_it():
    join = StampJoin(TS_NS, WINDOW, paired=True)
    _offer_tick(join, 0, (ODOM, STATE))
    assert join.pop_ready() is None and join.awaiting_setpoint() == 0
    assert join.offer(SETPOINT, 1 * TS_NS, (SETPOINT, 1)) is None  # the next tick's: no use
    assert join.pop_ready() is None and join.awaiting_setpoint() == 0
    assert join.offer(SETPOINT, 0, (SETPOINT, 0)) is None
    (joined,) = _drain(join)
    _assert_paired(joined, 0)
    assert join.awaiting_setpoint() is None


def test_unpaired_a_tick_is_ready_with_its_odometry_and_state():
    join = StampJoin(TS_NS, WINDOW, paired=False)
    _offer_tick(join, 0, (STATE, ODOM))
    (joined,) = _drain(join)
    _assert_paired(joined, 0, paired=False)
    assert join.awaiting_setpoint() is None


@pytest.mark.parametrize("seed", range(5))
def test_out_of_order_every_tick_is_answered_once_in_order(seed):
    """The setpoints run ahead of the states (the mission answers each /clock before the sim's
    state is out), and a tick's odometry and state come in either order: the pairing is by
    stamp alone, every tick answered once, in order."""
    rng = random.Random(seed)
    ticks, ahead = 40, 3
    join = StampJoin(TS_NS, WINDOW, paired=True)
    answered = []
    for tick in range(ahead):
        assert join.offer(SETPOINT, tick * TS_NS, (SETPOINT, tick)) is None
    for tick in range(ticks):
        if tick + ahead < ticks:
            assert join.offer(SETPOINT, (tick + ahead) * TS_NS, (SETPOINT, tick + ahead)) is None
        measured = [ODOM, STATE]
        rng.shuffle(measured)
        for slot in measured:
            assert join.offer(slot, tick * TS_NS, (slot, tick)) is None
            answered += _drain(join)
    assert [j.stamp_ns // TS_NS for j in answered] == list(range(ticks))
    for joined in answered:
        _assert_paired(joined, joined.stamp_ns // TS_NS)
        assert joined.dropped == 0


def test_a_duplicate_is_refused_and_the_first_kept():
    join = StampJoin(TS_NS, WINDOW, paired=True)
    assert join.offer(ODOM, 0, (ODOM, 0)) is None
    assert join.offer(ODOM, 0, ("impostor", 0)) == "duplicate"
    _offer_tick(join, 0, (STATE, SETPOINT))
    (joined,) = _drain(join)
    _assert_paired(joined, 0)


def test_inputs_for_an_answered_tick_are_stale():
    join = StampJoin(TS_NS, WINDOW, paired=True)
    for tick in range(3):
        _offer_tick(join, tick)
        _drain(join)
    assert [join.offer(slot, tick * TS_NS, None) for tick in (0, 2) for slot in SLOTS] == [
        "stale"
    ] * 6
    assert join.pop_ready() is None and join.answered_ns == 2 * TS_NS


def test_answering_a_tick_drops_the_older_pending_inputs_as_stale():
    """Tick 1 lacks its state when tick 2 is complete: tick 2 is answered first, tick 1's two
    inputs are dropped (counted), and its state arriving late is stale."""
    join = StampJoin(TS_NS, WINDOW, paired=True)
    _offer_tick(join, 0)
    _drain(join)
    _offer_tick(join, 1, (ODOM, SETPOINT))
    assert join.pop_ready() is None
    _offer_tick(join, 2)
    (joined,) = _drain(join)
    _assert_paired(joined, 2)
    assert joined.dropped == 2
    assert join.offer(STATE, 1 * TS_NS, (STATE, 1)) == "stale"


@pytest.mark.parametrize("stamp_ns", [-TS_NS, TS_NS // 2, 3 * TS_NS + 1])
def test_a_stamp_off_the_tick_grid_is_refused(stamp_ns):
    join = StampJoin(TS_NS, WINDOW, paired=True)
    assert [join.offer(slot, stamp_ns, None) for slot in SLOTS] == ["refused"] * 3
    _offer_tick(join, 0)
    (joined,) = _drain(join)  # nothing of the foreign stamp is left
    _assert_paired(joined, 0)


def test_beyond_the_window_is_future_and_at_its_edge_taken():
    window = 5
    join = StampJoin(TS_NS, window, paired=True)
    assert join.offer(ODOM, window * TS_NS, None) is None  # before any answer: from 0
    assert join.offer(ODOM, (window + 1) * TS_NS, None) == "future"
    for tick in range(3):
        _offer_tick(join, tick)
    assert [j.stamp_ns for j in _drain(join)] == [0, TS_NS, 2 * TS_NS]
    assert join.offer(STATE, (2 + window) * TS_NS, None) is None
    assert join.offer(STATE, (3 + window) * TS_NS, None) == "future"


def _expected_faults(events, window: int) -> list[str | None]:
    """The rule, restated: each (slot, tick) in turn against the ticks answered so far, where a
    tick is answered as soon as its three inputs are in and it is the earliest such."""
    pending = {slot: set() for slot in SLOTS}
    answered = -1
    out = []
    for slot, tick in events:
        if tick <= answered:
            out.append("stale")
        elif tick in pending[slot]:
            out.append("duplicate")
        elif tick > max(answered, 0) + window:
            out.append("future")
        else:
            out.append(None)
            pending[slot].add(tick)
            while True:
                complete = sorted(set.intersection(*pending.values()))
                measured = sorted(pending[ODOM] & pending[STATE])
                if not measured or not complete or complete[0] != measured[0]:
                    break
                answered = complete[0]
                for ticks in pending.values():
                    ticks -= {t for t in ticks if t <= answered}
    return out


@pytest.mark.parametrize("seed", range(5))
def test_random_traffic_matches_the_rule_restated(seed):
    """Random inputs (repeats, late and early ticks) against `_expected_faults`; every tick
    answered is complete and tagged with its own inputs."""
    rng = random.Random(seed)
    window = 6
    events = []
    for tick in range(100):  # each tick's inputs, and two strays: repeats, late, early, ahead
        events += [(slot, tick) for slot in SLOTS]
        events += [(rng.choice(SLOTS), max(0, tick + rng.randint(-3, 8))) for _ in range(2)]
    for _ in range(len(events)):  # neighbours swapped: out of order
        i = rng.randrange(len(events) - 1)
        events[i], events[i + 1] = events[i + 1], events[i]
    join = StampJoin(TS_NS, window, paired=True)
    got, answered = [], []
    for slot, tick in events:
        got.append(join.offer(slot, tick * TS_NS, (slot, tick)))
        answered += _drain(join)
    assert got == _expected_faults(events, window)
    assert len(answered) > 50 and [j.stamp_ns for j in answered] == sorted(
        {j.stamp_ns for j in answered}
    )
    for joined in answered:
        _assert_paired(joined, joined.stamp_ns // TS_NS)


@pytest.mark.parametrize("period_ns, window", [(0, 1), (TS_NS, 0)])
def test_a_bad_period_or_window_is_refused(period_ns, window):
    with pytest.raises(ValueError, match="period_ns|window_ticks"):
        StampJoin(period_ns, window, paired=True)
