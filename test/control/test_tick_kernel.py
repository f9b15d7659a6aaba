"""The compiled pair tick (pliobot_control/_tick_kernel.py) against the Python closure it compiles.

`LocomotionController._tick` (controller._pair_tick) is the documented reference; the kernel must
give its values to the last bit: phases, foot targets, IK displacements, limited rates,
commanded positions and both limit counts, for random times (negative, large, on the pieces'
joins, where `%` gives 1.0), steps (clamped and not, equal within a pair or not, ints, numpy
floats, signed zeros) and positions (near and far, so both limits act), for both gaits, both
blends and two swing fractions. A foot point out of reach gives the closure's ValueError.
"""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest

from pliobot_control import _tick_kernel as tk
from pliobot_control.controller import ControllerConfig, LocomotionController
from pliobot_sim.model.kinematics import SCALAR_IK_CONSTANTS, LegKinematics


@pytest.fixture(scope="module")
def leg():
    return LegKinematics.from_config()


def _bits(values) -> bytes:
    return b"".join(struct.pack("<d", float(v)) for v in values)


def _compiled(ctl, t_s, steps, current):
    out = np.full(tk.OUT_SIZE, np.nan)
    counts = ctl._kernel(t_s, tuple(steps), tuple(current), ctl._constants, out)
    return out, counts


def _assert_same(ctl, t_s, steps, current):
    """The kernel's values equal the closure's bit for bit; True if the point was in reach."""
    try:
        want = ctl._tick(t_s, steps, current)
    except ValueError:
        want = None
    out, (n_amp, n_rate) = _compiled(ctl, t_s, steps, current)
    if want is None:
        assert (n_amp, n_rate) == (-1, 0), (t_s, steps)
        return False
    phases, xs, ys, targets, rates, commanded, want_amp, want_rate = want
    got = out.tolist()
    where = f"t_s={t_s!r} steps={steps!r}"
    assert _bits(got[tk.O_PHASES:tk.O_PHASES + 4]) == _bits(phases), where
    assert _bits(got[tk.O_XS:tk.O_XS + 4]) == _bits(xs), where
    assert _bits(got[tk.O_YS:tk.O_YS + 4]) == _bits(ys), where
    assert _bits(got[tk.O_TARGETS:tk.O_TARGETS + 8]) == _bits(targets), where
    assert _bits(got[tk.O_RATES:tk.O_RATES + 8]) == _bits(rates), where
    assert _bits(got[tk.O_COMMANDED:tk.O_COMMANDED + 8]) == _bits(commanded), where
    assert (n_amp, n_rate) == (want_amp, want_rate), where
    return True


def _times(rng, config, n):
    f, ts = config.frequency_hz, config.control_period_s
    joins = [0.0, 0.5, config.swing_fraction / 4.0, config.swing_fraction / 2.0,
             0.75 * config.swing_fraction, config.swing_fraction, 1.0]
    special = [0.0, -0.0, -ts, math.nextafter(-ts, -1.0), math.nextafter(-ts, 0.0), -1e-20,
               1e-20, 1e6, -1e6, 12345.678]
    special += [j / f - ts + d for j in joins for d in (0.0, 1e-15, -1e-15)]  # at the joins
    special += [(k + j) / f - ts for k in (-3, 7, 4001) for j in joins]
    return special + list(rng.uniform(-2.0, 2.0, n)) + list(rng.uniform(0.0, 600.0, n // 4))


def _steps(rng, smax):
    kind = rng.integers(6)
    if kind == 0:   # Eq. 48's form: right, right, left, left, clamped
        r, l = np.clip(rng.uniform(-1.5 * smax, 1.5 * smax, 2), -smax, smax).tolist()
        return (r, r, l, l)
    if kind == 1:   # all equal (pace and trot pairs share their point)
        s = float(rng.uniform(-smax, smax))
        return (s, s, s, s)
    if kind == 2:   # the clamp's values exactly, signed zeros and ints
        pick = [smax, -smax, 0.0, -0.0, 0]
        return tuple(pick[i] for i in rng.integers(len(pick), size=4))
    if kind == 3:   # numpy floats, as the open loop's from rng.uniform
        return tuple(rng.uniform(-smax, smax, 4))
    return tuple(rng.uniform(-smax, smax, 4).tolist())


def _current(rng, ctl, t_s, steps):
    """Positions near the closure's own targets (no limit), a little off (the rate limit) or
    anywhere in a wide box (both limits)."""
    kind = rng.integers(3)
    if kind == 2:
        return rng.uniform(-3e-4, 3e-4, 8).tolist()
    try:
        targets = ctl._tick(t_s, steps, [0.0] * 8)[3]
    except ValueError:
        return [0.0] * 8
    noise = (1e-9, 1e-4)[kind]
    return (np.array(targets) + noise * rng.standard_normal(8)).tolist()


@pytest.mark.parametrize("gait", ["trot", "pace"])
@pytest.mark.parametrize("trajectory,swing_fraction", [("quintic", 0.5), ("cycloid", 0.5),
                                                       ("quintic", 0.3), ("cycloid", 0.3)])
@pytest.mark.parametrize("limits", [{}, {"rate_limit_m_per_s": 0.02, "stroke_fraction": 0.1}])
def test_compiled_tick_equals_the_python_closure(leg, gait, trajectory, swing_fraction, limits):
    config = ControllerConfig.from_config(gait=gait, trajectory=trajectory,
                                          swing_fraction=swing_fraction, **limits)
    ctl = LocomotionController(config, leg)
    assert ctl._kernel is not None and ctl._tick is not None
    rng = np.random.default_rng(zlib.crc32(f"{gait} {trajectory} {swing_fraction} {limits}".encode()))
    limited = [0, 0]
    for t_s in _times(rng, config, 1500):
        steps = _steps(rng, config.max_step_m)
        current = _current(rng, ctl, t_s, steps)
        assert _assert_same(ctl, t_s, steps, current)
        _, (n_amp, n_rate) = _compiled(ctl, t_s, steps, current)
        limited[0] += n_amp > 0
        limited[1] += n_rate > 0
    assert limited[1] > 100           # the rate limit acted
    if limits:
        assert limited[0] > 100       # and the stroke


def test_phase_wraps_as_python_does(leg):
    """-8.7e-18 % 1.0 is 1.0 in Python (a rounding): the shape wraps it again, to phase 0.0's
    values, while the recorded phase stays 1.0; the kernel does the same."""
    config = ControllerConfig.from_config(gait="pace")
    ctl = LocomotionController(config, leg)
    t_s = math.nextafter(-config.control_period_s, -math.inf)   # f (t + Ts) = -8.7e-18
    phases = ctl._tick(t_s, (1e-3,) * 4, [0.0] * 8)[0]
    assert 1.0 in phases
    assert _assert_same(ctl, t_s, (1e-3,) * 4, [0.0] * 8)


def test_out_of_reach_gives_the_closures_value_error(leg):
    config = ControllerConfig.from_config(gait="trot")
    ctl = LocomotionController(config, leg)
    for steps in ((0.05, 0.05, 0.05, 0.05), (1e-3, 0.05, 1e-3, 1e-3), (1e-3, 1e-3, 1e-3, 0.05),
                  (math.nan, 0.0, 0.0, 0.0)):
        assert not _assert_same(ctl, 0.0123, steps, [0.0] * 8)
        with pytest.raises(ValueError) as python:
            ctl._tick(0.0123, steps, [0.0] * 8)
        with pytest.raises(ValueError) as compiled:
            ctl._drive(0.0123, steps, None, 0.0, 0.0, False)
        assert str(compiled.value) == str(python.value)
        assert "out of" in str(compiled.value)
    # the public path to it: a NaN yaw makes NaN steps
    with pytest.raises(ValueError, match=r"foot point \(x, y\) = \(nan"):
        ctl.update(0.0, math.nan, 0.0)


class _ScalarOnlyLeg:
    """A leg with the scalar IK but not its constants: the controller keeps the Python closure."""

    def __init__(self, leg):
        self.neutral_foot_m = leg.neutral_foot_m
        self.actuators_from_foot = leg.actuators_from_foot
        self.scalar_ik = leg.scalar_ik


@pytest.mark.parametrize("gait", ["trot", "pace"])
def test_a_leg_without_ik_constants_keeps_the_closure_with_the_same_values(leg, gait):
    config = ControllerConfig.from_config(gait=gait, rate_limit_m_per_s=0.03)
    python = LocomotionController(config, _ScalarOnlyLeg(leg))
    compiled = LocomotionController(config, leg)
    assert python._kernel is None and python._tick is not None and compiled._kernel is not None
    rng = np.random.default_rng(3)
    for k in range(400):
        t = 1e-3 * k
        yaw, setpoint = 0.3 * math.sin(5.0 * t), 0.2
        positions = None if k % 3 else rng.uniform(-3e-5, 3e-5, 8)
        a = python.update(t, yaw, setpoint, positions)
        b = compiled.update(t, yaw, setpoint, positions)
        assert a.tobytes() == b.tobytes()
        assert python.last == compiled.last
        assert python._commanded == compiled._commanded
    for k in range(100):
        a = python.update_open_loop(0.4 + 1e-3 * k, 2e-3, -1e-3)
        b = compiled.update_open_loop(0.4 + 1e-3 * k, 2e-3, -1e-3)
        assert a.tobytes() == b.tobytes() and python.last == compiled.last


def test_rates_are_a_fresh_array_per_tick(leg):
    ctl = LocomotionController(ControllerConfig.from_config(), leg)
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
