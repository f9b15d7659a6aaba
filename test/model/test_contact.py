"""Foot-ground contact law (Eqs. 24-36, Table 5) against closed forms, independent solutions and
its numpy oracle (test/contact_oracle.py): the compiled kernels (model/_contact_kernels.py) that
contact.py's entry points and the simulator's contact call."""

import dataclasses
import math

import contact_oracle
import numpy as np
import pytest

from pliobot_msgs_py.params import ParameterError, load
from pliobot_sim.model import _contact_kernels as kn
from pliobot_sim.model import contact
from pliobot_sim.model.contact import ContactParams

P = contact.load_contact_params()
GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(40)


def _gauss(f, lo, hi):
    x = lo + (hi - lo) * (GAUSS_X + 1.0) / 2.0
    return float(np.sum(GAUSS_W * f(x)) * (hi - lo) / 2.0)


def _depth(x, y, zc, pitch, roll):
    """Penetration of sole point (x, y) of a rigid flat foot, from the same geometry as Eq. 25."""
    return np.maximum(-(zc - x * np.sin(pitch) + y * np.sin(roll)), 0.0)


def test_table_5_converted_to_si():
    assert P.stiffness_si == pytest.approx(1000.0 * 100.0**2.1, rel=1e-12)  # N/cm^2.1 -> N/m^2.1
    assert P.damping_max_n_s_per_m == pytest.approx(0.5)
    assert P.damping_depth_m == pytest.approx(30e-6)
    assert P.stiction_velocity_m_per_s == pytest.approx(1e-4)
    assert P.friction_velocity_m_per_s == pytest.approx(3e-4)


def test_step_end_points_and_midpoint():
    assert contact.step([-1.0, 0.0, 0.5, 1.0, 2.0], 0.0, 1.0, 1.0, 3.0) == pytest.approx(
        [1.0, 1.0, 2.0, 3.0, 3.0]
    )


RNG = np.random.default_rng(26)
DEPTHS = np.concatenate([RNG.uniform(-2e-5, 8e-5, 4000), [0.0, -0.0, 30e-6, 1e-300, 5e-324]])
RATES = np.concatenate([RNG.uniform(-0.05, 0.05, 4000), [0.3, -0.3, -1e-3, 1.0, -1.0]])
SPEEDS = np.concatenate([RNG.uniform(0.0, 6e-4, 4000), [0.0, 1e-4, 3e-4, 1.0, 5e-324]])


@pytest.mark.parametrize("fraction", [1.0, 0.25])
def test_normal_force_is_the_oracle_to_the_bit(fraction):
    """fraction 1 or a power of two scales k and cmax exactly, so the kernel's fraction k delta^e
    + (fraction STEP) rate is the oracle's fraction (k delta^e + STEP rate) to the last bit."""
    got = contact.normal_force_n(DEPTHS, RATES, P, fraction)
    want = contact_oracle.normal_force_n(DEPTHS, RATES, P, fraction)
    assert np.count_nonzero(got) > 1000 and np.count_nonzero(got == 0.0) > 1000
    np.testing.assert_array_equal(got, want)
    corners = contact.corner_normal_forces_n(-DEPTHS.reshape(-1, 5), -RATES.reshape(-1, 5), P)
    np.testing.assert_array_equal(
        corners, contact_oracle.normal_force_n(DEPTHS, RATES, P, P.corner_fraction).reshape(-1, 5)
    )


def test_normal_force_at_any_fraction_is_the_oracle_to_rounding():
    """0.3 k and 0.3 cmax round: within a few ulps of the two terms' size (a small force is the
    difference of larger ones)."""
    got = contact.normal_force_n(DEPTHS, RATES, P, 0.3)
    terms = 0.3 * (
        P.stiffness_si * np.maximum(DEPTHS, 0.0) ** P.force_exponent
        + P.damping_max_n_s_per_m * np.abs(RATES)
    )
    assert np.all(
        np.abs(got - contact_oracle.normal_force_n(DEPTHS, RATES, P, 0.3)) <= 1e-15 * terms
    )


def test_ground_law_terms_and_slope():
    """ground_law's three terms: k d^e, the damping STEP, and its slope, which is the derivative
    of the damping (central difference) and continuous at d (zero on both sides)."""
    k, e, d, cmax = P.stiffness_si, P.force_exponent, P.damping_depth_m, P.damping_max_n_s_per_m
    for depth in (1e-7, 7e-6, 15e-6, 29e-6, 45e-6):
        spring, damping, slope = kn.ground_law(depth, k, e, d, cmax)
        assert spring == k * depth**e
        assert damping == float(contact_oracle.step(depth, 0.0, 0.0, d, cmax))
        h = 1e-12
        numeric = (
            kn.ground_law(depth + h, k, e, d, cmax)[1] - kn.ground_law(depth - h, k, e, d, cmax)[1]
        ) / (2 * h)
        assert slope == pytest.approx(numeric, rel=1e-5, abs=1e-3)
    assert (
        kn.ground_law(d, k, e, d, cmax)[2] == 0.0
        and kn.ground_law(d * (1 - 1e-12), k, e, d, cmax)[2] < 1e-6
    )
    assert kn.ground_law(0.0, k, e, d, cmax) == (0.0, 0.0, 0.0)
    assert kn.ground_law(-1e-6, k, e, d, cmax) == (0.0, 0.0, 0.0)


def test_step_is_the_oracle_to_the_bit():
    x = RNG.uniform(-1.0, 3.0, 1000)
    np.testing.assert_array_equal(
        contact.step(x, 0.2, -1.5, 2.0, 4.0), contact_oracle.step(x, 0.2, -1.5, 2.0, 4.0)
    )
    assert contact.step(x.reshape(10, 100), 0.2, -1.5, 2.0, 4.0).shape == (10, 100)


def test_friction_is_the_oracle_to_the_bit():
    np.testing.assert_array_equal(
        contact.friction_coefficient(SPEEDS, P), contact_oracle.friction_coefficient(SPEEDS, P)
    )
    np.testing.assert_array_equal(
        contact.friction_coefficient(-SPEEDS, P), contact_oracle.friction_coefficient(SPEEDS, P)
    )
    v = RNG.uniform(-4e-4, 4e-4, (500, 2))
    v[:3] = [[0.0, 0.0], [1e-13, 0.0], [0.0, -2e-4]]
    fn = RNG.uniform(0.0, 3e-3, 500)
    got = contact.friction_force_n(v, fn, P)
    np.testing.assert_array_equal(
        got, contact_oracle.friction_force_n(v, fn, P, kn.SPEED_FLOOR_M_PER_S)
    )
    # Beyond the floor the direction is v / |v|, as without it.
    np.testing.assert_array_equal(got[3:], contact_oracle.friction_force_n(v[3:], fn[3:], P))
    assert np.all(got[0] == 0.0)
    # Fn broadcast over v's leading axes.
    np.testing.assert_array_equal(
        contact.friction_force_n(v.reshape(5, 100, 2), 1e-3, P),
        contact_oracle.friction_force_n(v, np.full(500, 1e-3), P, kn.SPEED_FLOOR_M_PER_S).reshape(
            5, 100, 2
        ),
    )


@pytest.mark.parametrize("mu_s, mu_k", [(1.0, 0.2), (0.8, 0.5), (0.6, 0.6)])
def test_sliding_friction_is_at_least_kinetic(mu_s, mu_k):
    """A sliding corner's mu: the friction coefficient where it exceeds mu_k, mu_k elsewhere;
    exactly mu_k beyond vt for Table 5's values."""
    q = dataclasses.replace(P, static_friction=mu_s, kinetic_friction=mu_k)
    vs, vt = q.stiction_velocity_m_per_s, q.friction_velocity_m_per_s
    mu = contact_oracle.friction_coefficient(SPEEDS, q)
    got = np.array(
        [kn.sliding_friction_coefficient(v, vs, vt, mu_s, mu_k) for v in SPEEDS.tolist()]
    )
    np.testing.assert_array_equal(got, np.maximum(mu, mu_k))
    assert np.all(got >= mu_k)
    if (mu_s, mu_k) == (1.0, 0.2):
        assert kn.sliding_friction_coefficient(2 * vt, vs, vt, mu_s, mu_k) == mu_k


def test_frame_plate_wrench_sums_eq_31_and_kinetic_friction():
    """frame_plate_wrench against the law written out per corner (oracle forms): a level plate
    1 um into the ground, sinking and sliding, its damping under the bound; and the bound: a
    light robot's corner damping is capped at m / (n dt), n = 5 corners here."""
    c = P.corner_fraction
    prm = np.array(
        [
            c * P.stiffness_si,
            P.force_exponent,
            P.damping_depth_m,
            c * P.damping_max_n_s_per_m,
            P.static_friction,
            P.kinetic_friction,
            P.stiction_velocity_m_per_s,
            P.friction_velocity_m_per_s,
            200.0,
            0.05,
        ]
    )
    box = np.array(
        [[x, y, -1e-3] for x in (-2e-3, 2e-3) for y in (-1e-3, 1e-3)] + [[0.0, 0.0, 1e-3]]
    )
    rot = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    pz, lin, ang, dt = 1e-3 - 1e-6, (2e-4, -1e-4, -1e-3), (0.0, 0.0, 0.0), 1e-5
    start = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    for mass, bound in ((1.0, None), (1e-9, 1e-9 / (5 * dt))):
        w = kn.frame_plate_wrench(start, rot, pz, lin, ang, box, dt, prm, mass)
        want = np.array(start)
        for arm in box[:4]:
            damping = float(
                contact_oracle.step(1e-6, 0.0, 0.0, P.damping_depth_m, c * P.damping_max_n_s_per_m)
            )
            if bound is not None:
                assert damping > bound
                damping = bound
            fn = c * P.stiffness_si * 1e-6**P.force_exponent + damping * 1e-3
            ft = contact_oracle.friction_force_n(np.array(lin[:2]), fn, P)
            f = np.array([ft[0], ft[1], fn])
            want = want + np.concatenate([f, np.cross(arm, f)])
        np.testing.assert_allclose(w, want, rtol=1e-12, atol=0.0)
    # Out of the ground: the wrench is left as it was.
    assert kn.frame_plate_wrench(start, rot, 2e-3, lin, ang, box, dt, prm, 1.0) == start


@pytest.mark.parametrize("load_n", [1e-4, 2.5e-3, 1e-2])
def test_static_penetration_solves_equilibrium(load_n):
    closed = contact.static_penetration_m(load_n, P)
    assert closed == pytest.approx((load_n / P.stiffness_si) ** (1 / 2.1), rel=1e-12)
    # Independently: bisect the four-corner law of a flat foot at rest for the depth that carries
    # the load.
    lo, hi = 0.0, 1e-3
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        z = contact.foot_corner_heights_m(-mid, 0.0, 0.0, P)
        lo, hi = (
            (mid, hi)
            if contact.corner_normal_forces_n(z, np.zeros(4), P).sum() < load_n
            else (lo, mid)
        )
    assert lo == pytest.approx(closed, rel=1e-12)


def test_dropped_mass_settles_at_static_penetration():
    # A 0.25 g point mass (a quarter of the robot) lands on one foot at 1 mm/s and settles under
    # gravity; semi-implicit Euler at 1 us over 50 ms (the contact's period is about 6 ms, damping
    # ratio about 0.8), so the residual motion is far below the 0.1 % tolerance.
    mass, g, dt = 2.5e-4, 9.81, 1e-6
    z, vz = 0.0, -1e-3
    for _ in range(50_000):
        fn = contact.normal_force_n(-z, -vz, P)
        vz += (fn / mass - g) * dt
        z += vz * dt
    assert -z == pytest.approx(contact.static_penetration_m(mass * g, P), rel=1e-3)


def test_no_damping_at_first_touch_and_never_pulling():
    rates = np.array([-1.0, -1e-3, 0.0, 1e-3, 1.0])
    assert np.all(contact.normal_force_n(np.zeros(5), rates, P) == 0.0)
    assert np.all(contact.normal_force_n(np.full(5, -1e-6), rates, P) == 0.0)
    # Just past touch the damping term is STEP ~ 3 cmax (delta/d)^2: continuous from zero.
    tiny = 1e-9
    assert contact.normal_force_n(tiny, 1.0, P) == pytest.approx(
        P.stiffness_si * tiny**2.1 + 3 * 0.5 * (tiny / 30e-6) ** 2, rel=1e-6
    )
    # Fast rebound would pull: clamped to zero.
    assert contact.normal_force_n(20e-6, -10.0, P) == 0.0
    # Full damping beyond d.
    assert contact.normal_force_n(40e-6, 1e-3, P) == pytest.approx(
        P.stiffness_si * 40e-6**2.1 + 0.5e-3
    )


def test_vectorised_over_corner_arrays():
    rng = np.random.default_rng(3)
    delta, rate = rng.uniform(-2e-5, 5e-5, (6, 4)), rng.uniform(-0.02, 0.02, (6, 4))
    batch = contact.normal_force_n(delta, rate, P)
    assert batch.shape == (6, 4)
    singles = [
        [float(contact.normal_force_n(d, r, P)) for d, r in zip(dr, rr)]
        for dr, rr in zip(delta, rate)
    ]
    assert batch == pytest.approx(np.array(singles), rel=1e-15)


def test_friction_coefficient_limits_and_continuity():
    vs, vt = 1e-4, 3e-4
    mu = lambda v: float(contact.friction_coefficient(v, P))  # noqa: E731
    assert mu(0.0) == 0.0
    assert mu(vs) == pytest.approx(1.0) and mu(vt) == pytest.approx(0.2)
    assert mu(1.0) == pytest.approx(0.2) and mu(-vt * 2) == pytest.approx(0.2)
    eps = 1e-13
    for v in (vs, vt):
        assert abs(mu(v + eps) - mu(v - eps)) < 1e-8
    v = np.linspace(0, vs, 101)
    assert np.all(np.diff(contact.friction_coefficient(v, P)) >= 0)
    assert mu(vs / 2) == pytest.approx(0.5) and mu(2e-4) == pytest.approx(0.6)  # STEP midpoints


def test_friction_force_opposes_velocity():
    v = np.array([[3e-4, -4e-4], [0.0, 0.0], [1e-5, 0.0]])
    fn = np.array([2e-3, 2e-3, 1e-3])
    f = contact.friction_force_n(v, fn, P)
    assert f[0] == pytest.approx(-0.2 * 2e-3 * np.array([0.6, -0.8]))
    assert np.all(f[1] == 0.0)
    assert f[2] == pytest.approx([-float(contact.friction_coefficient(1e-5, P)) * 1e-3, 0.0])


def test_corner_heights_follow_eq_25_in_paper_angles():
    # Paper: alpha > 0 lifts the front edge (P2, P3), beta > 0 lifts the right edge (P3, P4).
    a = b = 1e-3
    alpha, beta, zc = 0.05, 0.02, 1e-5
    z = contact.foot_corner_heights_m(zc, -alpha, -beta, P)
    sa, sb = a / 2 * math.sin(alpha), b / 2 * math.sin(beta)
    assert z == pytest.approx([zc - sa - sb, zc + sa - sb, zc + sa + sb, zc - sa + sb], rel=1e-12)
    assert contact.foot_corner_heights_m(np.zeros(3), np.zeros(3), np.zeros(3), P).shape == (3, 4)


def test_line_contact_closed_form_equals_integral():
    # Rear edge P1P4 down (beta = 0, Eqs. 27-28): delta(y) from the rigid-foot geometry,
    # integrated as Eq. 34.
    a, b, kbar, alpha = P.foot_length_m, P.foot_width_m, P.stiffness_per_area_si, 0.04
    depth = contact.line_contact_depth_m(alpha, a)
    assert depth == pytest.approx(a / 2 * math.sin(alpha))
    integral = _gauss(
        lambda y: kbar * b * _depth(-a / 2, y, 0.0, -alpha, 0.0) ** 2.1, -b / 2, b / 2
    )
    closed = contact.line_contact_force_n(depth, b, P)
    assert closed == pytest.approx(integral, rel=1e-12)
    # Left edge P1P2 down (alpha = 0, Eq. 29): the same law along x, length a.
    beta = 0.03
    depth_x = b / 2 * math.sin(beta)
    integral_x = _gauss(
        lambda x: kbar * a * _depth(x, b / 2, 0.0, 0.0, -beta) ** 2.1, -a / 2, a / 2
    )
    assert contact.line_contact_force_n(depth_x, a, P) == pytest.approx(integral_x, rel=1e-12)


def test_surface_contact_closed_form_equals_integral_and_corner_sum():
    a, b, kbar, delta0 = P.foot_length_m, P.foot_width_m, P.stiffness_per_area_si, 1.5e-5
    integral = _gauss(
        lambda x: np.array(
            [
                _gauss(
                    lambda y, xi=xi: kbar * _depth(xi, y, -delta0, 0.0, 0.0) ** 2.1, -b / 2, b / 2
                )
                for xi in x
            ]
        ),
        -a / 2,
        a / 2,
    )
    closed = contact.surface_contact_force_n(delta0, P)
    assert closed == pytest.approx(integral, rel=1e-12)
    assert closed == pytest.approx(P.stiffness_si * delta0**2.1, rel=1e-12)
    corners = contact.corner_normal_forces_n(
        contact.foot_corner_heights_m(-delta0, 0.0, 0.0, P), np.zeros(4), P
    )
    assert corners.sum() == pytest.approx(closed, rel=1e-12)


def test_corner_line_contact_is_a_over_2b_of_eq_35():
    # The documented gap between the four-corner law and Eq. 35 (module docstring).
    alpha = 0.04
    depth = contact.line_contact_depth_m(alpha, P.foot_length_m)
    z = contact.foot_corner_heights_m(0.0, -alpha, 0.0, P)
    corners = contact.corner_normal_forces_n(z, np.zeros(4), P)
    assert corners[[1, 2]].sum() == 0.0  # front edge lifted
    ratio = corners.sum() / contact.line_contact_force_n(depth, P.foot_width_m, P)
    assert ratio == pytest.approx(P.foot_length_m / (2 * P.foot_width_m), rel=1e-12)


@pytest.mark.parametrize(
    "call, argument",
    [
        (lambda: contact.normal_force_n(np.array([1e-5, np.nan]), 0.0, P), "penetration_m"),
        (lambda: contact.normal_force_n(1e-5, np.inf, P), "penetration_rate_m_per_s"),
        (lambda: contact.line_contact_depth_m(0.1, -1e-3), "foot_length_m"),
        (lambda: contact.line_contact_force_n(1e-5, 0.0, P), "edge_length_m"),
        (
            lambda: contact.friction_force_n([[np.nan, 0.0]], [1.0], P),
            "tangential_velocity_m_per_s",
        ),
        (lambda: contact.friction_force_n([1e-4, 0.0, 0.0], 1.0, P), "tangential_velocity_m_per_s"),
        (lambda: contact.static_penetration_m(-1.0, P), "load_n"),
        (lambda: contact.foot_corner_heights_m(0.0, np.nan, 0.0, P), "pitch_rad"),
    ],
)
def test_bad_inputs_name_the_argument(call, argument):
    with pytest.raises(ValueError, match=argument):
        call()


@pytest.mark.parametrize(
    "field, value",
    [
        ("foot_length_m", -1e-3),
        ("kinetic_friction", 1.5),
        ("friction_velocity_cm_per_s", 0.005),
        ("force_exponent", 0.5),
        ("corner_fraction", 2.0),
        ("damping_depth_cm", float("nan")),
    ],
)
def test_params_refuse_bad_fields(field, value):
    with pytest.raises(ParameterError, match=f"contact.{field}"):
        load(ContactParams, {field: value})
