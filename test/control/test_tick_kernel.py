"""The compiled tick (pliobot_control/_tick_kernel.py) against the plain-Python oracle's.

`ReferenceController.tick` (test/control/reference_controller.py) is the reference; the kernel
must give its values to the last bit: phases, foot targets, IK displacements, limited rates,
commanded positions and both limit counts, for random times (negative, large, on the pieces'
joins, where `%` gives 1.0), steps (clamped and not, equal within a pair or not, ints, numpy
floats, signed zeros) and positions (near and far, so both limits act), for both gaits, both
blends and two swing fractions, and for phase offsets that are not two pairs. A foot point out of
reach comes back as the kernel's code naming the leg, and the controller raises the leg's own
ValueError naming the oracle's point.
"""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest
from reference_controller import FootOutOfReach, ReferenceController

from pliobot_control import _tick_kernel as tk
from pliobot_control.controller import ControllerConfig, LocomotionController, PlantLimits
from pliobot_control.gait import GAIT_OFFSETS
from pliobot_sim.model.kinematics import SCALAR_IK_CONSTANTS, LegKinematics

plant = PlantLimits.from_config
"""The plant of config/timing.yaml and config/piezo.yaml, read when called."""


@pytest.fixture(scope="module")
def leg():
    return LegKinematics.from_config()


def _bits(values) -> bytes:
    return b"".join(struct.pack("<d", float(v)) for v in values)


def _compiled(ctl, t_s, steps, current):
    out = np.full(tk.OUT_SIZE, np.nan)
    counts = ctl._kernel(t_s, tuple(steps), tuple(current), ctl._constants, out)
    return out, counts


def _assert_same(ctl, ref, t_s, steps, current):
    """The kernel's values equal the oracle's bit for bit; True if the points were in reach."""
    try:
        want = ref.tick(t_s, steps, current)
    except FootOutOfReach as error:
        out, (code, n_rate) = _compiled(ctl, t_s, steps, current)
        assert code < 0 and n_rate == 0, (t_s, steps)
        i = -1 - code
        assert _bits((out[tk.O_XS + i], out[tk.O_YS + i])) == _bits(error.point), (t_s, steps)
        return False
    out, (n_amp, n_rate) = _compiled(ctl, t_s, steps, current)
    phases, xs, ys, targets, rates, commanded, want_amp, want_rate = want
    got = out.tolist()
    where = f"t_s={t_s!r} steps={steps!r}"
    assert _bits(got[tk.O_PHASES : tk.O_PHASES + 4]) == _bits(phases), where
    assert _bits(got[tk.O_XS : tk.O_XS + 4]) == _bits(xs), where
    assert _bits(got[tk.O_YS : tk.O_YS + 4]) == _bits(ys), where
    assert _bits(got[tk.O_TARGETS : tk.O_TARGETS + 8]) == _bits(targets), where
    assert _bits(got[tk.O_RATES : tk.O_RATES + 8]) == _bits(rates), where
    assert _bits(got[tk.O_COMMANDED : tk.O_COMMANDED + 8]) == _bits(commanded), where
    assert (n_amp, n_rate) == (want_amp, want_rate), where
    return True


def _times(rng, config, n):
    f, ts = config.frequency_hz, plant().control_period_s
    joins = [
        0.0,
        0.5,
        config.swing_fraction / 4.0,
        config.swing_fraction / 2.0,
        0.75 * config.swing_fraction,
        config.swing_fraction,
        1.0,
    ]
    special = [
        0.0,
        -0.0,
        -ts,
        math.nextafter(-ts, -1.0),
        math.nextafter(-ts, 0.0),
        -1e-20,
        1e-20,
        1e6,
        -1e6,
        12345.678,
    ]
    special += [j / f - ts + d for j in joins for d in (0.0, 1e-15, -1e-15)]  # at the joins
    special += [(k + j) / f - ts for k in (-3, 7, 4001) for j in joins]
    return special + list(rng.uniform(-2.0, 2.0, n)) + list(rng.uniform(0.0, 600.0, n // 4))


def _steps(rng, smax):
    kind = rng.integers(6)
    if kind == 0:  # Eq. 48's form: right, right, left, left, clamped
        right, left = np.clip(rng.uniform(-1.5 * smax, 1.5 * smax, 2), -smax, smax).tolist()
        return (right, right, left, left)
    if kind == 1:  # all equal (pace and trot pairs share their point)
        s = float(rng.uniform(-smax, smax))
        return (s, s, s, s)
    if kind == 2:  # the clamp's values exactly, signed zeros and ints
        pick = [smax, -smax, 0.0, -0.0, 0]
        return tuple(pick[i] for i in rng.integers(len(pick), size=4))
    if kind == 3:  # numpy floats, as the open loop's from rng.uniform
        return tuple(rng.uniform(-smax, smax, 4))
    return tuple(rng.uniform(-smax, smax, 4).tolist())


def _current(rng, ref, t_s, steps):
    """Positions near the oracle's own targets (no limit), a little off (the rate limit) or
    anywhere in a wide box (both limits)."""
    kind = rng.integers(3)
    if kind == 2:
        return rng.uniform(-3e-4, 3e-4, 8).tolist()
    try:
        targets = ref.tick(t_s, steps, [0.0] * 8)[3]
    except FootOutOfReach:
        return [0.0] * 8
    noise = (1e-9, 1e-4)[kind]
    return (np.array(targets) + noise * rng.standard_normal(8)).tolist()


@pytest.mark.parametrize("gait", ["trot", "pace"])
@pytest.mark.parametrize(
    "trajectory,swing_fraction",
    [("quintic", 0.5), ("cycloid", 0.5), ("quintic", 0.3), ("cycloid", 0.3)],
)
@pytest.mark.parametrize("limits", [{}, {"rate_limit_m_per_s": 0.02, "stroke_fraction": 0.1}])
def test_compiled_tick_equals_the_oracle(leg, gait, trajectory, swing_fraction, limits):
    config = ControllerConfig.from_config(
        gait=gait, trajectory=trajectory, swing_fraction=swing_fraction, **limits
    )
    ctl, ref = LocomotionController(config, leg, plant()), ReferenceController(config, leg, plant())
    rng = np.random.default_rng(
        zlib.crc32(f"{gait} {trajectory} {swing_fraction} {limits}".encode())
    )
    limited = [0, 0]
    for t_s in _times(rng, config, 1500):
        steps = _steps(rng, config.max_step_m)
        current = _current(rng, ref, t_s, steps)
        assert _assert_same(ctl, ref, t_s, steps, current)
        _, (n_amp, n_rate) = _compiled(ctl, t_s, steps, current)
        limited[0] += n_amp > 0
        limited[1] += n_rate > 0
    assert limited[1] > 100  # the rate limit acted
    if limits:
        assert limited[0] > 100  # and the stroke


@pytest.mark.parametrize(
    "offsets",
    [(0.0, 0.25, 0.5, 0.75), (0.0, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0), (0.3, 0.7, 0.3, 0.3)],
)
def test_any_phase_offsets_go_through_the_kernel(leg, offsets):
    """Groups of one, of four, of three and one, in any leg order: the kernel evaluates the
    legs grouped by offset, as the oracle does, and gives its values (this is what a new gait
    in GAIT_OFFSETS would run)."""
    config = ControllerConfig.from_config(rate_limit_m_per_s=0.03)
    ctl, ref = LocomotionController(config, leg, plant()), ReferenceController(config, leg, plant())
    ref.offsets = offsets
    ctl._constants = tk.pack(
        config.frequency_hz,
        ctl.control_period_s,
        offsets,
        ctl._neutral_x,
        ctl._neutral_y,
        config.lift_m,
        ctl.driving.amplitude_limit_m,
        ctl.driving.max_step_m,
        ctl.driving.inv_ts,
        ctl.trajectory.constants,
        leg.ik_constants(),
    )
    rng = np.random.default_rng(zlib.crc32(repr(offsets).encode()))
    for t_s in _times(rng, config, 300):
        steps = _steps(rng, config.max_step_m)
        assert _assert_same(ctl, ref, t_s, steps, _current(rng, ref, t_s, steps))


def test_every_gait_is_grouped_as_the_oracle_groups_it():
    for name, offsets in GAIT_OFFSETS.items():
        order, first = tk.groups(offsets)
        assert sorted(order) == [0, 1, 2, 3], name
        assert all(
            offsets[first[i]] == offsets[i] and order.index(first[i]) <= order.index(i)
            for i in range(4)
        ), name
    assert tk.groups((0.0, 0.5, 0.5, 0.0)) == ((0, 3, 1, 2), (0, 1, 1, 0))  # trot


def test_phase_wraps_as_python_does(leg):
    """-8.7e-18 % 1.0 is 1.0 in Python (a rounding): the shape wraps it again, to phase 0.0's
    values, while the recorded phase stays 1.0; the kernel does the same."""
    config = ControllerConfig.from_config(gait="pace")
    ctl, ref = LocomotionController(config, leg, plant()), ReferenceController(config, leg, plant())
    t_s = math.nextafter(-ctl.control_period_s, -math.inf)  # f (t + Ts) = -8.7e-18
    phases = ref.tick(t_s, (1e-3,) * 4, [0.0] * 8)[0]
    assert 1.0 in phases
    assert _assert_same(ctl, ref, t_s, (1e-3,) * 4, [0.0] * 8)


def test_out_of_reach_names_the_oracles_point_through_the_legs_value_error(leg):
    config = ControllerConfig.from_config(gait="trot")
    ctl, ref = LocomotionController(config, leg, plant()), ReferenceController(config, leg, plant())
    for steps in (
        (0.05, 0.05, 0.05, 0.05),
        (1e-3, 0.05, 1e-3, 1e-3),
        (1e-3, 1e-3, 1e-3, 0.05),
        (math.nan, 0.0, 0.0, 0.0),
    ):
        assert not _assert_same(ctl, ref, 0.0123, steps, [0.0] * 8)
        with pytest.raises(FootOutOfReach) as oracle:
            ref.tick(0.0123, steps, [0.0] * 8)
        with pytest.raises(ValueError) as own:
            leg.actuators_from_foot(*oracle.value.point)
        with pytest.raises(ValueError) as compiled:
            ctl._drive(0.0123, steps, None, 0.0, 0.0, False)
        assert str(compiled.value) == str(own.value)
        x, y = oracle.value.point
        assert f"foot point (x, y) = ({x!r}, {y!r}) m is out of" in str(compiled.value)
    # the public path to it: a NaN yaw makes NaN steps
    with pytest.raises(ValueError, match=r"foot point \(x, y\) = \(nan"):
        ctl.update(0.0, math.nan, 0.0)


def test_rates_are_a_fresh_array_per_tick(leg):
    ctl = LocomotionController(ControllerConfig.from_config(), leg, plant())
    a = ctl.update(0.0, 0.0, 0.1)
    b = ctl.update(1e-3, 0.0, 0.1)
    assert a.flags.owndata and a.flags.c_contiguous and a.shape == (8,) and a.dtype == np.float64
    assert not np.shares_memory(a, b)
    record = ctl.last
    assert record.t_s == 1e-3 and all(type(v) is float for v in record.commanded_m)


def test_ik_constants_are_the_scalar_iks(leg):
    constants = leg.ik_constants()
    assert len(constants) == len(SCALAR_IK_CONSTANTS) == tk.IK_SIZE
    assert all(type(v) is float for v in constants)
    named = dict(zip(SCALAR_IK_CONSTANTS, constants))
    assert named["l1_sq"] == named["l1"] * named["l1"]
    assert named["neg_l_leg"] == -named["l_leg"]
