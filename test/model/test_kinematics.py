"""Leg kinematics (pliobot_sim/model/kinematics.py and its kernels,
pliobot_sim/model/_leg_kernels.py) against closed forms and independent computation
(test/kinematics_oracle.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from kinematics_oracle import NumpyLegKinematics, crank_angles_math, scalar_ik_closure

from pliobot_control.trajectory import foot_offset
from pliobot_msgs_py.params import ParameterError, config_files, load_params
from pliobot_sim.model import _leg_kernels as kn
from pliobot_sim.model import piezo
from pliobot_sim.model.body import LEG_POINTS
from pliobot_sim.model.kinematics import (
    LEG_CONSTANTS,
    SCALAR_IK_CONSTANTS,
    LegGeometry,
    LegKinematics,
)

STEP_MAX_M = 2e-3  # docs/design.md 5.3, Smax
LIFT_M = 1e-3  # docs/design.md 5.5, h
RETRACTION = 0.275  # docs/design.md 5.5, S1 = 0.275 S
STEPS = np.linspace(-STEP_MAX_M, STEP_MAX_M, 41)
PHASES = np.linspace(0.0, 1.0, 401)


@pytest.fixture(scope="module")
def kin():
    return LegKinematics.from_config()


@pytest.fixture(scope="module")
def oracle(kin):
    return NumpyLegKinematics(kin)


def trajectory_targets(kin, kind):
    """Foot targets (x, y) in the leg frame for every (S, phase) sample, shape (41, 401)."""
    dx, dy = foot_offset(
        PHASES[None, :], STEPS[:, None], kind=kind, lift_m=LIFT_M, retraction_ratio=RETRACTION
    )
    return kin.neutral_foot_m[0] + dx, kin.neutral_foot_m[1] + dy


def workspace_box(kin, n=61):
    """The rectangle every trajectory lies in: dx in +-(Smax/2 + S1max), dy in [0, h]."""
    half = STEP_MAX_M / 2 + RETRACTION * STEP_MAX_M
    X, Y = np.meshgrid(np.linspace(-half, half, n), np.linspace(0.0, LIFT_M, n))
    return kin.neutral_foot_m[0] + X, kin.neutral_foot_m[1] + Y


def test_config_loads_and_neutral_pose_is_consistent(kin):
    g = kin.geometry
    assert g == LegGeometry.from_params(load_params(config_files("leg")))
    np.testing.assert_allclose(kin.foot_from_actuators(0.0, 0.0), kin.neutral_foot_m, atol=1e-15)
    np.testing.assert_allclose(kin.actuators_from_foot(*kin.neutral_foot_m), [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        kin.crank_angles_from_actuators(0.0, 0.0),
        [g.crank1_neutral_angle_rad, g.crank2_neutral_angle_rad],
        atol=1e-15,
    )
    # Parallelogram closed form at the neutral angles: D = l1 e(theta1_0) + (l2 + l5) e(theta2_0).
    d = g.crank1_length_m * np.array(
        [math.cos(g.crank1_neutral_angle_rad), math.sin(g.crank1_neutral_angle_rad)]
    ) + (g.coupler1_length_m + g.lower_leg_extension_m) * np.array(
        [math.cos(g.crank2_neutral_angle_rad), math.sin(g.crank2_neutral_angle_rad)]
    )
    np.testing.assert_allclose(kin.neutral_foot_m, d, atol=1e-15)


@pytest.mark.parametrize("kind", ["quintic", "cycloid"])
def test_fk_of_ik_is_identity_along_both_trajectories(kin, kind):
    x, y = trajectory_targets(kin, kind)
    p = kin.actuators_from_foot(x, y)
    foot = kin.foot_from_actuators(p[..., 0], p[..., 1])
    # 1e-9 m is the bound; closed forms in double precision give ~1e-18 m.
    assert np.max(np.abs(foot[..., 0] - x)) < 1e-9
    assert np.max(np.abs(foot[..., 1] - y)) < 1e-9


@pytest.mark.parametrize("kind", ["quintic", "cycloid"])
def test_actuator_strokes_within_free_stroke_along_both_trajectories(kin, kind):
    free = piezo.free_stroke_m(piezo.load_piezo_params())
    p = kin.actuators_from_foot(*trajectory_targets(kin, kind))
    peak = np.max(np.abs(p))
    assert peak <= kin.stroke_limit_m
    assert peak <= 0.8 * free  # at least 20% margin on the piezo's free stroke at max field


def test_whole_workspace_box_reachable_within_stroke_limit(kin):
    X, Y = workspace_box(kin)
    p = kin.actuators_from_foot(X, Y)
    assert np.max(np.abs(p)) <= kin.stroke_limit_m
    foot = kin.foot_from_actuators(p[..., 0], p[..., 1])
    assert np.max(np.abs(foot - np.stack([X, Y], -1))) < 1e-12


def test_scalar_path_matches_vectorised_path(kin, oracle):
    """The scalar path and the array path (a compiled loop over the same kernel) agree to the
    last bit, and with the numpy implementation to rounding."""
    X, Y = workspace_box(kin, n=9)
    vec = kin.actuators_from_foot(X, Y)
    assert vec.shape == X.shape + (2,)
    np.testing.assert_allclose(vec, oracle.actuators_from_foot(X, Y), rtol=0, atol=1e-15)
    for idx in np.ndindex(X.shape):
        scalar = kin.actuators_from_foot(float(X[idx]), float(Y[idx]))
        assert scalar.shape == (2,)
        assert scalar.tobytes() == vec[idx].tobytes()


def test_scalar_ik_is_the_scalar_path_on_plain_floats(kin, oracle):
    """`scalar_ik` (the controller's per-tick IK) takes and gives plain floats, the values of the
    public scalar path, which the numpy implementation confirms to 1e-15 m; its errors name the
    point."""
    X, Y = workspace_box(kin, n=7)
    vec = oracle.actuators_from_foot(X, Y)
    for idx in np.ndindex(X.shape):
        x, y = float(X[idx]), float(Y[idx])
        p1, p2 = kin.scalar_ik(x, y)
        assert type(p1) is float and type(p2) is float
        assert (p1, p2) == tuple(kin.actuators_from_foot(x, y))
        assert (p1, p2) == tuple(kin.actuators_from_foot(np.float64(x), np.array(y)))
        np.testing.assert_allclose((p1, p2), vec[idx], rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match=r"\(x, y\) = \(0\.05, 0\.0\) m is out of the leg's reach"):
        kin.scalar_ik(0.05, 0.0)
    with pytest.raises(ValueError, match="out of the leg's reach"):
        kin.scalar_ik(math.nan, 0.0)


def _annulus_points(kin, n, seed):
    """n foot points over (a little beyond) the two-link arm's annulus."""
    rng = np.random.default_rng(seed)
    l1, ll = kin.geometry.crank1_length_m, kin.geometry.lower_leg_length_m
    r = rng.uniform(0.99 * abs(l1 - ll), 1.01 * (l1 + ll), n)
    a = rng.uniform(-math.pi, math.pi, n)
    return list(zip((r * np.cos(a)).tolist(), (r * np.sin(a)).tolist()))


@pytest.mark.parametrize("arm_factor", [1.0, 4.0])
def test_ik_kernel_is_the_scalar_closure_to_the_last_bit(kin, arm_factor):
    """Over the whole annulus (and with a crank arm 4x longer, where the actuators' lines leave
    the arm's reach), the kernel's displacements are the math-module closure's bit for bit and
    its errors the closure's word for word; the array path names the same first point."""
    leg = LegKinematics(
        kin.geometry.with_crank_arm(arm_factor * kin.geometry.crank_arm_length_m),
        kin.stroke_limit_m,
    )
    closure = scalar_ik_closure(leg)
    reasons = set()
    for x, y in _annulus_points(leg, 4000, 7):
        try:
            want = closure(x, y)
        except ValueError as error:
            with pytest.raises(ValueError) as got:
                leg.scalar_ik(x, y)
            assert str(got.value) == str(error)
            with pytest.raises(ValueError) as got:
                leg.actuators_from_foot(
                    np.array([leg.neutral_foot_m[0], x]), np.array([leg.neutral_foot_m[1], y])
                )
            assert str(got.value) == str(error)
            reasons.add(str(error).split(" m is ")[1])
            continue
        got = leg.scalar_ik(x, y)
        assert struct_bits(got) == struct_bits(want), (x, y)
        assert (
            leg.actuators_from_foot(np.array([x]), np.array([y]))[0].tobytes()
            == np.array(want).tobytes()
        )
    expected = {"out of the leg's reach (outside the annulus |l1 - l_leg| <= |OD| <= l1 + l_leg)"}
    if arm_factor > 1.0:
        expected |= {"out of reach of actuator 1", "out of reach of actuator 2"}
    assert reasons == expected


def struct_bits(values) -> bytes:
    return np.array(values, dtype=float).tobytes()


def test_ik_kernel_status_codes(kin):
    """The kernel's return codes, with the constants where the caller says they start (`base`)."""
    far = LegKinematics(
        kin.geometry.with_crank_arm(4.0 * kin.geometry.crank_arm_length_m), kin.stroke_limit_m
    )
    k = np.concatenate([np.full(3, np.nan), far.ik_constants()])
    out = np.full(4, np.nan)
    statuses = {kn.foot_to_actuators(x, y, k, 3, out, 1) for x, y in _annulus_points(far, 2000, 8)}
    assert statuses == {
        kn.OK,
        kn.OUTSIDE_ANNULUS,
        kn.ACTUATOR1_OUT_OF_REACH,
        kn.ACTUATOR2_OUT_OF_REACH,
    }
    x0, y0 = (float(v) for v in far.neutral_foot_m)
    assert kn.foot_to_actuators(x0, y0, k, 3, out, 1) == kn.OK
    assert out[1:3].tobytes() == far.actuators_from_foot(x0, y0).tobytes()
    assert np.isnan(out[0]) and np.isnan(out[3])  # nothing written outside out[o:o + 2]
    assert kn.foot_to_actuators(0.05, 0.0, k, 3, out, 1) == kn.OUTSIDE_ANNULUS


def test_fk_kernel_is_the_math_closed_form_to_the_last_bit(kin, oracle):
    """The crank angles are the circle-circle intersection in plain floats and libm
    (kinematics_oracle.crank_angles_math) bit for bit, and numpy's form to rounding (its arccos
    and arctan2 are not libm's); the joints and the foot are numpy's closed forms to rounding
    (1e-17 m, an angle's ulp times a link)."""
    rng = np.random.default_rng(6)
    p = rng.uniform(-kin.stroke_limit_m, kin.stroke_limit_m, size=(300, 2))
    th = kin.crank_angles_from_actuators(p[:, 0], p[:, 1])
    for (p1, p2), got in zip(p.tolist(), th):
        assert got.tobytes() == np.array(crank_angles_math(kin, p1, p2)).tobytes()
        assert kin.crank_angles_from_actuators(p1, p2).tobytes() == got.tobytes()
    np.testing.assert_allclose(
        th, oracle.crank_angles_from_actuators(p[:, 0], p[:, 1]), rtol=0, atol=1e-15
    )
    joints, want = kin.joint_positions(p[:, 0], p[:, 1]), oracle.joint_positions(p[:, 0], p[:, 1])
    assert list(joints) == list(want) == list(LEG_POINTS) == list(kn.POINT_NAMES)
    for name in want:
        assert joints[name].shape == want[name].shape
        np.testing.assert_allclose(joints[name], want[name], rtol=0, atol=1e-17, err_msg=name)
    np.testing.assert_array_equal(kin.foot_from_actuators(p[:, 0], p[:, 1]), joints["D"])
    np.testing.assert_allclose(
        kin.foot_from_crank_angles(th[:, 0], th[:, 1]),
        oracle.foot_from_crank_angles(th[:, 0], th[:, 1]),
        rtol=0,
        atol=1e-17,
    )
    np.testing.assert_array_equal(kin.foot_from_crank_angles(th[:, 0], th[:, 1]), joints["D"])
    g = kin.geometry
    assert g.foot_at_crank_angles(float(th[0, 0]), float(th[0, 1])) == tuple(
        joints["D"][0].tolist()
    )
    shaped = kin.joint_positions(p[:6, 0].reshape(2, 3), 0.0)
    assert shaped["D"].shape == (2, 3, 2) and kin.joint_positions(0.0, 0.0)["A1"].shape == (2,)


def test_fk_kernel_status_codes(kin):
    k = np.array(kin.leg_constants())
    pose = np.full(kn.POSE_SIZE, np.nan)
    assert kn.leg_pose(0.0, 0.0, k, 0, pose, 0) == kn.OK
    assert (
        pose[kn.POSE_THETA : kn.POSE_THETA + 2].tolist()
        == kin.crank_angles_from_actuators(0.0, 0.0).tolist()
    )
    assert kn.leg_pose(5e-3, 0.0, k, 0, pose, 0) == kn.LINK1_OPEN
    assert kn.leg_pose(0.0, 5e-3, k, 0, pose, 0) == kn.LINK2_OPEN
    with pytest.raises(
        ValueError, match=r"\(P1, P2\) = \(0\.0, 0\.005\) m cannot be assembled: connecting link 2"
    ):
        kin.foot_from_actuators(np.array([0.0, 0.0]), np.array([0.0, 5e-3]))


def test_leg_constants_are_named_and_the_iks_come_first(kin):
    g = kin.geometry
    named = dict(zip(LEG_CONSTANTS, kin.leg_constants()))
    assert len(named) == len(LEG_CONSTANTS) == kn.LEG_SIZE
    assert SCALAR_IK_CONSTANTS == LEG_CONSTANTS[: kn.IK_SIZE]
    assert kin.leg_constants()[: kn.IK_SIZE] == kin.ik_constants()
    assert (
        named["lm_pow2"] == g.crank_arm_length_m**2
        and named["ln_pow2"] == g.connecting_link_length_m**2
    )
    assert (named["side1"], named["side2"]) == kin.connecting_link_sides
    assert (named["theta1_0"], named["theta2_0"]) == (
        g.crank1_neutral_angle_rad,
        g.crank2_neutral_angle_rad,
    )
    assert named["l4"] == g.crank2_length_m == g.coupler1_length_m
    offsets = {name: getattr(kn, name.upper()) for name in LEG_CONSTANTS}
    assert list(offsets.values()) == list(range(kn.LEG_SIZE))


def test_ik_of_fk_is_identity_over_the_stroke_box(kin, oracle):
    rng = np.random.default_rng(3)
    p = rng.uniform(-kin.stroke_limit_m, kin.stroke_limit_m, size=(500, 2))
    foot = kin.foot_from_actuators(p[:, 0], p[:, 1])
    np.testing.assert_allclose(
        kin.actuators_from_foot(foot[:, 0], foot[:, 1]), p, rtol=0, atol=1e-13
    )
    th = kin.crank_angles_from_actuators(p[:, 0], p[:, 1])
    np.testing.assert_allclose(
        oracle.actuators_from_crank_angles(th[:, 0], th[:, 1]), p, rtol=0, atol=1e-15
    )


def test_joint_positions_keep_every_link_length(kin):
    g = kin.geometry
    rng = np.random.default_rng(4)
    p = rng.uniform(-kin.stroke_limit_m, kin.stroke_limit_m, size=(200, 2))
    j = kin.joint_positions(p[:, 0], p[:, 1])

    def dist(a, b):
        return np.linalg.norm(j[a] - j[b], axis=-1)

    for (a, b), length in {
        ("O", "A1"): g.crank1_length_m,
        ("A1", "P"): g.coupler1_length_m,
        ("A2", "P"): g.coupler2_length_m,
        ("O", "A2"): g.crank2_length_m,
        ("P", "D"): g.lower_leg_extension_m,
        ("O", "F"): g.crank_arm_length_m,
        ("O", "H"): g.crank_arm_length_m,
        ("E", "F"): g.connecting_link_length_m,
        ("G", "H"): g.connecting_link_length_m,
    }.items():
        np.testing.assert_allclose(dist(a, b), length, rtol=1e-12, err_msg=f"|{a}{b}|")
    # D on the line A1P beyond P; actuator tips on their lines.
    np.testing.assert_allclose(dist("A1", "D"), g.lower_leg_length_m, rtol=1e-12)
    np.testing.assert_allclose(j["D"], kin.foot_from_actuators(p[:, 0], p[:, 1]), atol=1e-15)
    np.testing.assert_allclose(
        j["E"], np.array(g.actuator1_neutral_point_m) + p[:, :1] * g.actuator1_direction_xy
    )
    np.testing.assert_allclose(
        j["G"], np.array(g.actuator2_neutral_point_m) + p[:, 1:] * g.actuator2_direction_xy
    )
    np.testing.assert_array_equal(j["O"], 0.0)


def test_sign_convention_p1_lifts_p2_swings_forward(kin):
    d0 = kin.neutral_foot_m
    lift = kin.foot_from_actuators(1e-6, 0.0) - d0  # small: the crank turns 1e-6 / lm = 2.5 mrad
    swing = kin.foot_from_actuators(0.0, 1e-6) - d0
    assert lift[1] > 0 and abs(lift[0]) < 0.01 * lift[1]
    assert swing[0] > 0 and abs(swing[1]) < 0.01 * swing[0]


def test_jacobian_matches_finite_differences(kin):
    rng = np.random.default_rng(5)
    # central differences: truncation ~ h^2 |D'''| ~ 1e-18 m/m^3 scale, roundoff ~ 1e-17 / 1e-9
    h = 1e-9
    for p in rng.uniform(-kin.stroke_limit_m, kin.stroke_limit_m, size=(50, 2)):
        fd = np.stack(
            [
                (kin.foot_from_actuators(*(p + e)) - kin.foot_from_actuators(*(p - e))) / (2 * h)
                for e in np.eye(2) * h
            ],
            axis=-1,
        )
        np.testing.assert_allclose(kin.jacobian(*p), fd, rtol=0, atol=1e-6 * np.max(np.abs(fd)))


def test_crank_angle_second_derivative_matches_finite_differences(kin):
    p = np.array([7e-5, -9e-5])
    h = 1e-7
    _, d1, d2 = kin.crank_angle_derivatives(*p)
    _, d1p, _ = kin.crank_angle_derivatives(*(p + h))
    _, d1m, _ = kin.crank_angle_derivatives(*(p - h))
    np.testing.assert_allclose(d2, (d1p - d1m) / (2 * h), rtol=1e-6)


def test_jacobian_condition_number_over_workspace(kin):
    X, Y = workspace_box(kin)
    p = kin.actuators_from_foot(X, Y)
    cond = np.linalg.cond(kin.jacobian(p[..., 0], p[..., 1]))
    print(
        f"\nJacobian condition number over the workspace: min {cond.min():.3f}, "
        f"max {cond.max():.3f}"
    )
    # At the neutral pose the columns are orthogonal, lengths l1/lm and (l2+l5)/lm:
    # cond = (l2+l5)/l1.
    g = kin.geometry
    assert np.linalg.cond(kin.jacobian(0.0, 0.0)) == pytest.approx(
        g.lower_leg_length_m / g.crank1_length_m, rel=1e-9
    )
    assert cond.max() < 2.0


def test_unreachable_point_raises_naming_the_point(kin):
    with pytest.raises(ValueError, match=r"0\.05"):
        kin.actuators_from_foot(0.05, 0.0)
    with pytest.raises(ValueError, match=r"0\.05"):
        kin.actuators_from_foot(np.array([-6e-3, 0.05]), np.array([-1e-2, 0.0]))
    with pytest.raises(ValueError, match="actuator"):
        kin.foot_from_actuators(5e-3, 0.0)  # connecting link cannot reach the arm


def test_derived_lengths_follow_their_sources(kin):
    """l2 = l4 and l3 = l1 (the parallelogram the closed forms need) and the actuators' stroke
    (the piezo's free stroke, Eq. 6) are derived: a longer crank carries its coupler with it,
    and the legs of a weaker piezo reach less far."""
    g = dataclasses.replace(kin.geometry, crank1_length_m=7e-3, neutral_foot_x_m=-7e-3)
    assert (g.coupler1_length_m, g.coupler2_length_m) == (g.crank2_length_m, 7e-3)
    full = piezo.load_piezo_params()
    assert kin.stroke_limit_m == piezo.free_stroke_m(full)
    half_field = full.max_field_v_per_m / 2
    weak = LegKinematics.from_config({"piezo.max_field_v_per_m": half_field})
    assert weak.stroke_limit_m == piezo.free_stroke_m(
        dataclasses.replace(full, max_field_v_per_m=half_field)
    )
    assert weak.stroke_limit_m == pytest.approx(
        kin.stroke_limit_m / 2, rel=1e-12
    )  # Eq. 6: linear in E3
    with pytest.raises(TypeError, match="coupler2_length_m"):
        dataclasses.replace(g, coupler2_length_m=5e-3)


def test_geometry_validation_names_the_parameter(kin):
    g = kin.geometry
    with pytest.raises(ParameterError, match="actuator1_neutral_point_m"):
        dataclasses.replace(g, actuator1_neutral_point_m=(0.0, 2e-3))
    with pytest.raises(ParameterError, match="neutral_foot_x_m"):
        dataclasses.replace(g, neutral_foot_x_m=-5e-3)
    with pytest.raises(ParameterError, match="actuator2_direction_xy"):
        dataclasses.replace(g, actuator2_direction_xy=(0.0, 2.0))


def test_with_crank_arm_moves_the_actuator_points_with_the_arm(kin):
    """Another transmission: the neutral points keep their connecting link (length ln, along
    the actuator line), the neutral foot does not move, and the foot travel per unit of
    actuator displacement scales as 1 / lm."""
    g = kin.geometry
    h = g.with_crank_arm(2 * g.crank_arm_length_m)
    assert h.actuator1_neutral_point_m == (-h.crank_arm_length_m, g.actuator1_neutral_point_m[1])
    assert h.actuator2_neutral_point_m == (h.crank_arm_length_m, g.actuator2_neutral_point_m[1])
    a, b = LegKinematics(g, kin.stroke_limit_m), LegKinematics(h, kin.stroke_limit_m)
    np.testing.assert_allclose(
        b.foot_from_actuators(0.0, 0.0), a.foot_from_actuators(0.0, 0.0), atol=1e-15
    )
    np.testing.assert_allclose(
        b.jacobian(0.0, 0.0), a.jacobian(0.0, 0.0) / 2, rtol=1e-9, atol=1e-12
    )
