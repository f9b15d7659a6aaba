"""Leg Lagrangian model (pliobot_sim/model/leg_dynamics.py): structure, energy, statics,
linearisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pliobot_sim.model import hinge, piezo
from pliobot_sim.model.leg_dynamics import HINGE_SPRINGS, LegDynamics

H_FD = 1e-8  # m; central differences on a 1e-3 m length scale: truncation ~1e-10 relative


@pytest.fixture(scope="module")
def dyn():
    return LegDynamics.from_config()


def workspace_poses(dyn, n=9):
    """Actuator displacements of an n x n grid over the trajectories' foot box."""
    kin = dyn.kinematics
    X, Y = np.meshgrid(np.linspace(-1.55e-3, 1.55e-3, n), np.linspace(0.0, 1e-3, n))
    return kin.actuators_from_foot(kin.neutral_foot_m[0] + X, kin.neutral_foot_m[1] + Y).reshape(
        -1, 2
    )


def fd_gradient(fun, p, h=H_FD):
    p = np.asarray(p, float)
    return np.stack(
        [(np.asarray(fun(p + e)) - np.asarray(fun(p - e))) / (2 * h) for e in np.eye(2) * h],
        axis=-1,
    )


def test_parameters_from_config_and_table_values(dyn):
    # Table 4: composite linkages 9.6 mm^3 at 0.5 g/cm^3; the documented cross-section gives
    # 9.57 mm^3.
    assert dyn.link_volume_m3 == pytest.approx(9.6e-9, rel=0.05)
    assert dyn.link_mass_kg == pytest.approx(500.0 * dyn.link_volume_m3, rel=1e-12)
    assert dyn.slider_mass_kg == pytest.approx(33 / 140 * 108e-6, rel=1e-3)
    k = hinge.hinge_stiffnesses_nm_per_rad(hinge.load_hinge_params())
    for (_name, table3, _), value in zip(HINGE_SPRINGS, dyn.spring_stiffness):
        assert value == k[table3]
    assert dyn.k_piezo_n_per_m == piezo.series_stiffness_n_per_m(piezo.load_piezo_params())


def test_neutral_pose_is_unstressed(dyn):
    np.testing.assert_allclose(dyn.hinge_rotations_rad([0.0, 0.0]), 0.0, atol=1e-15)
    np.testing.assert_allclose(dyn.spring_force([0.0, 0.0]), 0.0, atol=1e-20)


def test_mass_matrix_symmetric_positive_definite_over_workspace(dyn):
    for p in workspace_poses(dyn):
        M = dyn.mass_matrix(p)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-15 * np.abs(M).max())
        assert np.all(np.linalg.eigvalsh(M) > 0.0)
        # Lower bound independent of the links: at least the sliders' mass on the diagonal.
        assert np.all(np.diag(M) > dyn.slider_mass_kg)


def test_mass_matrix_is_the_kinetic_energy_of_the_bodies(dyn):
    """T = 1/2 pd^T M pd against finite-difference velocities of every body's centre and angle."""
    p, pd = np.array([4e-5, -6e-5]), np.array([0.02, -0.03])
    dt = 1e-9
    bodies_p = dyn._bodies(p + pd * dt)
    bodies_m = dyn._bodies(p - pd * dt)
    angles_p = dyn._angles(p + pd * dt)[0]
    angles_m = dyn._angles(p - pd * dt)[0]
    t = 0.0
    for (_name, m, inertia, _, _, angle), bp, bm in zip(dyn.bodies, bodies_p, bodies_m):
        v = (bp[2] - bm[2]) / (2 * dt)
        w = 0.0 if angle is None else (angles_p[angle] - angles_m[angle]) / (2 * dt)
        t += 0.5 * m * v @ v + 0.5 * inertia * w * w
    assert 0.5 * pd @ dyn.mass_matrix(p) @ pd == pytest.approx(t, rel=1e-6)


def test_derivatives_match_finite_differences(dyn):
    for p in (np.array([5e-5, -7e-5]), np.array([-1.2e-4, 1.1e-4])):
        dM = dyn.mass_matrix_derivative(p)
        np.testing.assert_allclose(
            dM, fd_gradient(dyn.mass_matrix, p), rtol=0, atol=1e-7 * np.abs(dM).max()
        )
        np.testing.assert_allclose(
            dyn.gravity_force(p), fd_gradient(dyn.gravity_potential_j, p), rtol=1e-7
        )
        np.testing.assert_allclose(
            dyn.spring_force(p), fd_gradient(dyn.spring_potential_j, p), rtol=1e-7
        )
        total = lambda q: dyn.gravity_force(q) + dyn.spring_force(q)  # noqa: E731
        np.testing.assert_allclose(dyn.potential_hessian(p), fd_gradient(total, p), rtol=1e-6)


def test_coriolis_passivity(dyn):
    """Christoffel form: Mdot - 2 C is skew-symmetric."""
    p, pd = np.array([8e-5, 3e-5]), np.array([0.05, -0.02])
    mdot = dyn.mass_matrix_derivative(p) @ pd
    n = mdot - 2 * dyn.coriolis_matrix(p, pd)
    np.testing.assert_allclose(n + n.T, 0.0, atol=1e-12 * np.abs(mdot).max())


@pytest.mark.parametrize("mode, dt, duration", [("free", 1e-4, 0.1), ("piezo", 2e-6, 2e-3)])
def test_undamped_free_response_conserves_energy(dyn, mode, dt, duration):
    """RK4 of M pdd + C pd + dUg/dp + K(p) (+ k_piezo p) = 0 from rest at a displaced pose."""
    p_eq = dyn.static_equilibrium(mode)
    e_eq = dyn.energy_j(p_eq, [0.0, 0.0], mode)
    p, pd = p_eq + np.array([8e-5, -8e-5]) * (1.0 if mode == "free" else 0.1), np.zeros(2)
    e0 = dyn.energy_j(p, pd, mode)
    drift = 0.0
    for _ in range(int(round(duration / dt))):
        p, pd = dyn.rk4_step(p, pd, dt, mode)
        drift = max(drift, abs(dyn.energy_j(p, pd, mode) - e0))
    relative = drift / (e0 - e_eq)  # relative to the oscillation energy (Ug has an arbitrary datum)
    print(f"\n{mode}: relative energy drift {relative:.2e} over {duration} s, dt {dt} s")
    assert np.max(np.abs(p - p_eq)) > 1e-7  # it did oscillate
    assert relative < 1e-6


@pytest.mark.parametrize("mode", ["free", "piezo"])
@pytest.mark.parametrize("foot_force", [(0.0, 0.0), (1e-4, -2e-4)])
def test_static_equilibrium_balances_springs(dyn, mode, foot_force):
    p_cmd = (3e-5, -2e-5)
    p = dyn.static_equilibrium(mode, p_cmd, foot_force)
    residual = dyn.static_residual(p, mode, p_cmd, foot_force)
    scale = np.max(np.abs(dyn.gravity_force(p)))
    assert np.max(np.abs(residual)) < 1e-10 * scale
    # Independently: the total potential (gravity + hinges + piezo springs - foot force work) is
    # stationary there, by finite differences of energies alone.
    kp = dyn.k_piezo_n_per_m if mode == "piezo" else 0.0

    def potential(q):
        dq = q - np.asarray(p_cmd)
        return (
            dyn.gravity_potential_j(q)
            + dyn.spring_potential_j(q)
            + 0.5 * kp * dq @ dq
            - np.asarray(foot_force) @ dyn.kinematics.foot_from_actuators(*q)
        )

    grad = fd_gradient(potential, p)
    assert np.max(np.abs(grad)) < 1e-6 * scale
    if mode == "free":
        assert np.max(np.abs(dyn.spring_force(p))) > 0.1 * scale  # the springs do carry the load


def test_locked_actuator_force_is_virtual_work(dyn):
    p = np.array([6e-5, 4e-5])
    force = np.array([2e-4, -5e-4])
    tau = dyn.actuator_force_locked(p, force)

    def potential(q):
        return (
            dyn.gravity_potential_j(q)
            + dyn.spring_potential_j(q)
            - force @ dyn.kinematics.foot_from_actuators(*q)
        )

    np.testing.assert_allclose(tau, fd_gradient(potential, p), rtol=1e-6)
    assert np.all(np.isinf(dyn.natural_frequencies_hz("locked")))
    assert np.all(np.isinf(dyn.foot_stiffness("locked")))


@pytest.mark.parametrize("mode", ["free", "piezo"])
def test_foot_stiffness_matches_loaded_equilibria(dyn, mode):
    kd = dyn.foot_stiffness(mode)
    p0 = dyn.static_equilibrium(mode)
    d0 = dyn.kinematics.foot_from_actuators(*p0)
    compliance = np.linalg.inv(kd)
    for axis in range(2):
        df = np.zeros(2)
        df[axis] = 1e-3 * (1.0 / compliance[axis, axis]) * 1e-3  # about 1 um of foot travel
        p = dyn.static_equilibrium(mode, foot_force=df)
        dd = dyn.kinematics.foot_from_actuators(*p) - d0
        np.testing.assert_allclose(dd, compliance @ df, rtol=2e-3, atol=2e-3 * np.abs(dd).max())
    print(
        f"\n{mode}: foot stiffness k_x = {1 / compliance[0, 0]:.4g} N/m, "
        f"k_y = {1 / compliance[1, 1]:.4g} N/m"
    )


def test_first_natural_frequency_matches_free_response(dyn):
    """Small oscillation along the first mode (free actuators): zero-crossing period vs eig."""
    p_eq = dyn.static_equilibrium("free")
    M = dyn.mass_matrix(p_eq)
    K = dyn.actuator_stiffness(p_eq, "free")
    w2, vec = np.linalg.eig(np.linalg.solve(M, K))
    first = np.argmin(w2.real)
    f_eig = math.sqrt(w2.real[first]) / (2 * math.pi)
    assert f_eig == pytest.approx(dyn.natural_frequencies_hz("free")[0], rel=1e-12)
    mode = vec[:, first].real
    mode = mode / np.max(np.abs(mode)) * 1e-7
    p, pd, dt = p_eq + mode, np.zeros(2), 2e-4
    signal = [mode @ M @ mode]
    crossings, t, prev = [], 0.0, 1.0
    while len(crossings) < 5:
        p, pd = dyn.rk4_step(p, pd, dt, "free")
        t += dt
        s = float((p - p_eq) @ M @ mode)
        if s * prev < 0.0:  # linear interpolation of the crossing time
            crossings.append(t - dt * s / (s - prev))
        prev = s
        signal.append(s)
    period = 2.0 * np.mean(np.diff(crossings))
    assert 1.0 / period == pytest.approx(f_eig, rel=2e-3)
    print(
        f"\nnatural frequencies: free {dyn.natural_frequencies_hz('free')} Hz, "
        f"piezo {dyn.natural_frequencies_hz('piezo')} Hz"
    )
