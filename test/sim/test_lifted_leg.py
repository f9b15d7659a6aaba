"""One leg lifted in pybullet (pliobot_sim/validation/lifted_leg.py) against the Lagrangian
(leg_dynamics).

The requirement: the lifted leg's static stiffness and first natural frequency match the
Lagrangian model within 10%. The pybullet model is built from the same config but not from
leg_dynamics: Bullet's closed-chain dynamics (three point-to-point loop closures), hinge torques
from its joint angles, piezo springs on its sliders. Each check asserts the requirement's 10% and,
separately, the bound that the numerics explain (the measured errors are below 0.01%), so that a
regression far inside 10% is still caught.
"""

from __future__ import annotations

import numpy as np
import pytest

from pliobot_sim.model.body import LINKS_PER_LEG
from pliobot_sim.model.leg_dynamics import LegDynamics
from pliobot_sim.validation.lifted_leg import LiftedLeg, load_lifted_leg_params, measure
from pliobot_sim.validation.spectra import spectral_peaks_hz

REQUIREMENT = 0.10  # within 10%
# Statics: the +-probe central difference leaves the cubic term, (deflection / leg length)^2, up to
# (23 um / 10 mm)^2 = 5e-6 in 'free'; the settle leaves < 1e-7 of the deflection; the loops stay
# closed to ~3e-12 m on 2-23 um deflections. 1e-4 bounds them (measured <= 4e-6).
STIFFNESS_RTOL = 1e-4
# Dynamics: Bullet's semi-implicit Euler raises a frequency by (omega dt)^2 / 24 = 6e-5 at 625 Hz
# and dt = 1e-5 s; the interpolated spectral peak is within 1e-5 of a tone (test_spectral_peaks_
# closed_form) when one mode is released, biased by the other's leakage when both are (off-neutral
# pose, 60 ms record, modes 235 Hz apart). 1e-3 bounds them (measured <= 6.5e-5 at the neutral
# pose, 7.6e-5 off it).
FREQUENCY_RTOL = 1e-3


@pytest.fixture(scope="module")
def model():
    return LegDynamics.from_config()


@pytest.fixture(scope="module")
def runs():
    return load_lifted_leg_params()[1]


@pytest.fixture(scope="module")
def leg():
    leg = LiftedLeg.from_config()
    yield leg
    leg.close()


@pytest.fixture(scope="module")
def piezo(leg, runs):
    return measure(leg, "piezo", runs["piezo"])


@pytest.fixture(scope="module")
def free(leg, runs):
    return measure(leg, "free", runs["free"])


def test_built_leg_is_the_lagrangians_leg(leg, model):
    """Bullet's bodies: hinge points where the kinematics puts them, the inertias held, and the
    tree's mass matrix reduced by the closed chain equal to M(p) (same bodies, Eq. 13)."""
    leg.reset("piezo", 1e-5)
    pts = leg.layout.points
    for k in range(LINKS_PER_LEG):
        origin = leg.layout.link_origin_leg[k]
        at = leg.world_point(k, np.array([*(origin - leg.layout.link_com_leg[k]), 0.0]))
        assert np.allclose(at[:2], origin, rtol=0, atol=1e-15)
    assert np.allclose(leg.foot_position_m(), pts["D"], rtol=0, atol=1e-15)
    assert leg.loop_error_m() < 1e-15
    leg.check_inertia()
    # Central differences of the tree coordinates with h = 1e-7 m on the 0.8 mm crank arm: ~1e-8
    # relative.
    for p in ((0.0, 0.0), (1e-4, -1e-4)):
        assert np.allclose(
            leg.reduced_mass_matrix(p), model.mass_matrix(p), rtol=1e-6, atol=1e-6 * 1.4e-4
        )
    moving = sum(float(leg.client.getDynamicsInfo(leg.body_id, k)[0]) for k in range(LINKS_PER_LEG))
    assert moving == pytest.approx(model.link_mass_kg + 2 * model.slider_mass_kg, rel=1e-12)


def test_spectral_peaks_closed_form():
    """Tones of known frequency: one of 1072 Hz (the piezo leg's first mode) in 20 ms at 1e-5 s,
    and 17.9 + 40.5 Hz (the free leg's) in 1 s at 1e-4 s, each found within 1e-5 relative at
    any phase. Two modes 108 Hz apart need a record longer than 20 ms (Hann main lobe 2/T):
    the piezo leg is released along x and along y, one mode each."""
    for phase in (0.0, 0.7, 2.0):
        t = np.arange(2000) * 1e-5
        peaks = spectral_peaks_hz(np.cos(2 * np.pi * 1072.0 * t + phase), 1e-5)
        assert peaks[:, 0] == pytest.approx([1072.0], rel=1e-5)
        t = np.arange(10000) * 1e-4
        x = np.cos(2 * np.pi * 17.9 * t + phase) + 0.3 * np.cos(2 * np.pi * 40.5 * t + 1.0)
        assert spectral_peaks_hz(x, 1e-4)[:, 0] == pytest.approx([17.9, 40.5], rel=1e-5)


def _assert_stiffness(measured, expected):
    k, k_model = measured.foot_stiffness_n_per_m, expected
    # The requirement, on the two stiffnesses of the foot (diagonal) and on the matrix as a whole
    # (the off-diagonal of the neutral pose is 1e-3 of the diagonal: relative to itself it is
    # noise).
    assert np.all(np.abs(np.diag(k) / np.diag(k_model) - 1) < REQUIREMENT)
    assert np.linalg.norm(k - k_model) < REQUIREMENT * np.linalg.norm(k_model)
    assert np.diag(k) == pytest.approx(np.diag(k_model), rel=STIFFNESS_RTOL)
    assert np.linalg.norm(k - k_model) < STIFFNESS_RTOL * np.linalg.norm(k_model)


def _assert_frequencies(measured, expected):
    f = measured.natural_frequencies_hz
    assert len(f) == 2  # the two modes of the two-degree-of-freedom leg, nothing else
    assert abs(f[0] / expected[0] - 1) < REQUIREMENT  # the first natural frequency
    assert f == pytest.approx(expected, rel=FREQUENCY_RTOL)


def test_piezo_leg_stiffness_matches_lagrangian(piezo, model):
    # 10.5 N/m fore-aft, 29.1 N/m vertical: k_piezo through the transmission (lm = 0.4 mm).
    _assert_stiffness(piezo, model.foot_stiffness("piezo"))


def test_piezo_leg_first_natural_frequency_matches_lagrangian(piezo, model):
    # 558 Hz (foot vertical, P1) and 625 Hz (fore-aft, P2).
    _assert_frequencies(piezo, model.natural_frequencies_hz("piezo"))


def test_free_leg_matches_lagrangian(free, model):
    """No actuator force: the Table 3 hinges and gravity alone (0.03-0.09 N/m, 17.9 and 40.5 Hz),
    the case in which the hinge springs, which the piezo springs hide, are checked."""
    _assert_stiffness(free, model.foot_stiffness("free"))
    _assert_frequencies(free, model.natural_frequencies_hz("free"))


def test_rest_under_gravity_matches_lagrangian(piezo, free, model):
    """The leg's own weight sags it 0.07 um on the piezo springs and 96 um on the hinges alone."""
    for m in (piezo, free):
        expected = model.static_equilibrium(m.mode)
        # Settled to < 1e-7 of the sag (measured: equal to 4e-17 m).
        assert np.allclose(m.equilibrium_actuator_m, expected, rtol=1e-6, atol=1e-13)


def test_loops_hold_and_free_vibration_is_undamped(piezo, free):
    """Nothing but the settle damper dissipates: the released vertical vibration of the piezo leg
    (one mode) keeps its amplitude to 1e-3 over 21 periods; the loops stay closed (< 1e-10 m on
    deflections of 2-23 um; measured < 3e-12)."""
    assert piezo.max_loop_error_m < 1e-10 and free.max_loop_error_m < 1e-10
    y = piezo.release_foot_m[1, :, 1]
    period = int(round(1.0 / (piezo.natural_frequencies_hz[0] * piezo.physics_dt_s)))
    assert np.ptp(y[-period:]) == pytest.approx(np.ptp(y[:period]), rel=1e-3)


def test_off_neutral_pose_matches_lagrangian(leg, runs, model):
    """At P = (100, 100) um the transmission is no longer diagonal (K_xy = -20 N/m): the check
    covers the geometry of the chain, not only its neutral pose."""
    cmd = (1.0e-4, 1.0e-4)
    m = measure(leg, "piezo", runs["piezo"], cmd)
    k_model = model.foot_stiffness("piezo", cmd)
    assert abs(k_model[0, 1]) > 0.1 * k_model[0, 0]
    _assert_stiffness(m, k_model)
    assert m.foot_stiffness_n_per_m[0, 1] == pytest.approx(k_model[0, 1], rel=STIFFNESS_RTOL)
    _assert_frequencies(m, model.natural_frequencies_hz("piezo", cmd))
