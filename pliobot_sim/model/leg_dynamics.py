"""Lagrangian model of one parallel leg (paper Section 2.2.3, Eqs. 11-23).

Generalised coordinates p = (P1, P2), the actuator displacements (the paper's y_l1, y_l2);
leg frame and geometry as in `pliobot_sim.model.kinematics` (x forward, y up, gravity along -y).

    M(p) pdd + C(p, pd) pd + dUg/dp + K(p) = tau + J_D^T F_D        (Eq. 19)

- Bodies (rigid, planar): crank OA1 with its arm OF (angle theta1), crank OA2 with its arm OH
  (theta2), lower leg A1D (angle theta2: parallelogram), coupler A2P (theta1), connecting links EF
  (angle psi1) and GH (psi2), each a uniform plate of the link cross-section (width w in the leg
  plane, thickness t out of it, density of Table 4): m = rho w t l, I = m (l^2 + w^2) / 12 about
  its centre. Each actuator tip is a slider of mass m_eff = ratio x piezo mass (no rotation).
  An optional point mass sits at the foot D. M = M_rot (sliders) + M_cm (links) (Eq. 13).
- C is the Christoffel form of dM/dp (analytic); gravity dUg/dp (Eq. 15) with every body's
  centre of mass; K(p) = dUs/dp, Us = 1/2 sum k_i delta_i^2 (Eqs. 16, 20), delta_i the relative
  rotation of the two bodies hinge i joins, measured from the neutral pose (P = 0):

      E: EF vs actuator tip E (psi1)        F: crank 1 vs EF (theta1 - psi1)
      O: crank 1 vs body (theta1) and crank 2 vs body (theta2): hinge O is a common axis of two
         flexures, one per crank, each with Table 3's k_O
      A1: lower leg vs crank 1 (theta2 - theta1)    A2: coupler A2P vs crank 2 (theta1 - theta2)
      P: lower leg vs coupler A2P (theta2 - theta1)
      H: crank 2 vs GH (theta2 - psi2)      G: GH vs actuator tip G (psi2)

Actuator configurations (the simulator's pybullet leg is compared against these):
- ``'free'``: no actuator force (tau = 0); only the hinge springs hold the leg.
- ``'piezo'``: each actuator is a series spring k_piezo
  (pliobot_sim.model.piezo.series_stiffness_n_per_m) between its commanded displacement and the
  slider: tau = -k_piezo (p - p_cmd).
- ``'locked'``: p held exactly; the five-bar is then rigid (no motion, infinite stiffness), and
  the only output is the actuator force holding it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.params import config_files, declared_in, from_params, load_params, param
from pliobot_sim.model import hinge, piezo
from pliobot_sim.model.kinematics import LegKinematics

MODES = ("free", "piezo", "locked")

# Hinge springs: (spring name, Table 3 hinge, coefficients over the angles
# (theta1, theta2, psi1, psi2)).
HINGE_SPRINGS = (
    ("E", "E", (0.0, 0.0, 1.0, 0.0)),
    ("F", "F", (1.0, 0.0, -1.0, 0.0)),
    ("O1", "O", (1.0, 0.0, 0.0, 0.0)),
    ("O2", "O", (0.0, 1.0, 0.0, 0.0)),
    ("A1", "A1", (-1.0, 1.0, 0.0, 0.0)),
    ("A2", "A2", (1.0, -1.0, 0.0, 0.0)),
    ("P", "P", (-1.0, 1.0, 0.0, 0.0)),
    ("H", "H", (0.0, 1.0, 0.0, -1.0)),
    ("G", "G", (0.0, 0.0, 0.0, 1.0)),
)


@dataclass(frozen=True)
@declared_in("leg", "leg_dynamics")
class LegDynamicsParams:
    """Mass properties of the leg and the gravity it stands in (config/leg.yaml, section
    `leg_dynamics`); the simulator's body lumps the same links (pliobot_sim.model.body)."""

    link_density_kg_per_m3: float = param("The density of the leg's laminate links.", 10.0, 20000.0)
    link_width_m: float = param("The in-plane width w of every link.", 1e-5, 1e-2)
    link_thickness_m: float = param("The out-of-plane thickness t of every link.", 1e-6, 1e-2)
    foot_mass_kg: float = param("A point mass at the foot D (0: none).", 0.0, 1e-3)
    piezo_effective_mass_ratio: float = param(
        "The share of a piezo's mass that moves with its tip (each actuator slider's mass).",
        0.0,
        1.0,
        low_open=True,
    )
    gravity_m_per_s2: float = param(
        "The gravitational acceleration, on the leg and on the simulated world alike.", 0.0, 100.0
    )

    @property
    def kg_per_m(self) -> float:
        """A link's mass per unit length, rho w t."""
        return self.link_density_kg_per_m3 * self.link_width_m * self.link_thickness_m

    @classmethod
    def from_params(cls, params) -> LegDynamicsParams:
        return from_params(cls, params, prefix="leg_dynamics")


class LegDynamics:
    """M(p), C(p, pd), dUg/dp, K(p), their linearisation, statics and natural frequencies."""

    def __init__(
        self,
        kinematics: LegKinematics,
        params: LegDynamicsParams,
        hinge_stiffness_nm_per_rad: dict[str, float],
        piezo_mass_kg: float,
        piezo_series_stiffness_n_per_m: float,
    ):
        self.kinematics = kin = kinematics
        self.params = params
        g = kin.geometry
        self.k_piezo_n_per_m = float(piezo_series_stiffness_n_per_m)
        self.slider_mass_kg = params.piezo_effective_mass_ratio * float(piezo_mass_kg)
        self.gravity_m_per_s2 = params.gravity_m_per_s2
        self.spring_names = tuple(name for name, _, _ in HINGE_SPRINGS)
        self.spring_stiffness = np.array(
            [float(hinge_stiffness_nm_per_rad[h]) for _, h, _ in HINGE_SPRINGS]
        )
        self._coeff = np.array([c for _, _, c in HINGE_SPRINGS])  # (9, 4)
        self._u = np.array([g.actuator1_direction_xy, g.actuator2_direction_xy], dtype=float)
        self._e0 = np.array([g.actuator1_neutral_point_m, g.actuator2_neutral_point_m], dtype=float)
        self._beta = np.array([g.crank_arm1_offset_rad, g.crank_arm2_offset_rad])
        self._lm, self._ln = g.crank_arm_length_m, g.connecting_link_length_m
        rho_wt = params.kg_per_m
        w = params.link_width_m
        l1, l4, lleg, lm, ln = (
            g.crank1_length_m,
            g.crank2_length_m,
            g.lower_leg_length_m,
            g.crank_arm_length_m,
            g.connecting_link_length_m,
        )
        b1, b2 = g.crank_arm1_offset_rad, g.crank_arm2_offset_rad

        def plate(length):
            m = rho_wt * length
            return m, m * (length**2 + w**2) / 12.0

        # (name, mass, inertia, crank terms [(actuator, radius, offset)],
        # tip terms [(actuator, weight)], angle index)
        bodies = [
            ("OA1", *plate(l1), [(0, l1 / 2, 0.0)], [], 0),
            ("OF", *plate(lm), [(0, lm / 2, b1)], [], 0),
            ("OA2", *plate(l4), [(1, l4 / 2, 0.0)], [], 1),
            ("OH", *plate(lm), [(1, lm / 2, b2)], [], 1),
            ("A1D", *plate(lleg), [(0, l1, 0.0), (1, lleg / 2, 0.0)], [], 1),
            ("A2P", *plate(l1), [(1, l4, 0.0), (0, l1 / 2, 0.0)], [], 0),
            ("EF", *plate(ln), [(0, lm / 2, b1)], [(0, 0.5)], 2),
            ("GH", *plate(ln), [(1, lm / 2, b2)], [(1, 0.5)], 3),
            ("slider1", self.slider_mass_kg, 0.0, [], [(0, 1.0)], None),
            ("slider2", self.slider_mass_kg, 0.0, [], [(1, 1.0)], None),
        ]
        if params.foot_mass_kg > 0.0:
            bodies.append(("foot", params.foot_mass_kg, 0.0, [(0, l1, 0.0), (1, lleg, 0.0)], [], 1))
        self.bodies = bodies
        self._mass = np.array([b[1] for b in bodies])
        self._inertia = np.array([b[2] for b in bodies])
        self.link_mass_kg = float(
            sum(b[1] for b in bodies if not b[0].startswith("slider") and b[0] != "foot")
        )
        self.link_volume_m3 = self.link_mass_kg / params.link_density_kg_per_m3
        self._foot_terms = [(0, l1, 0.0), (1, lleg, 0.0)]
        self._angles0 = self._angles(np.zeros(2))[0]

    @classmethod
    def from_config(cls, params=None) -> LegDynamics:
        """From config/leg.yaml, with hinges (config/hinges.yaml) and piezo (config/piezo.yaml)."""
        if params is None:
            params = load_params(config_files("leg"))
        piezo_params = piezo.load_piezo_params()
        return cls(
            LegKinematics.from_config(params),
            LegDynamicsParams.from_params(params),
            hinge.hinge_stiffnesses_nm_per_rad(hinge.load_hinge_params()),
            piezo.mass_kg(piezo_params),
            piezo.series_stiffness_n_per_m(piezo_params),
        )

    # -- kinematic building blocks ---------------------------------------------------------

    def _cranks(self, p):
        th, d1, d2 = self.kinematics.crank_angle_derivatives(p[0], p[1])
        return th, d1, d2

    def _angles(self, p, cranks=None):
        """Angles (theta1, theta2, psi1, psi2), their first and second derivatives, each (4,).

        Each angle depends on one actuator only, so dA/dp is (4, 2) with one non-zero per row and
        the only non-zero second derivative of angle a is d^2 a / dP_i^2 (returned as (4,))."""
        th, d1, d2 = self._cranks(p) if cranks is None else cranks
        psi, dpsi, ddpsi = np.empty(2), np.empty(2), np.empty(2)
        lm, ln2 = self._lm, self._ln**2
        for i in range(2):
            a = th[i] + self._beta[i]
            e, ep = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
            r = lm * e - self._e0[i] - p[i] * self._u[i]  # E -> F (G -> H)
            rp = lm * ep * d1[i] - self._u[i]
            rpp = lm * (-e * d1[i] ** 2 + ep * d2[i])
            psi[i] = math.atan2(r[1], r[0])
            dpsi[i] = (r[0] * rp[1] - r[1] * rp[0]) / ln2  # |r| = ln is constant
            ddpsi[i] = (r[0] * rpp[1] - r[1] * rpp[0]) / ln2
        angles = np.concatenate([th, psi])
        owner = np.array([0, 1, 0, 1])
        jac = np.zeros((4, 2))
        jac[np.arange(4), owner] = np.concatenate([d1, dpsi])
        second = np.concatenate([d2, ddpsi])
        return angles, jac, second, owner

    def _point(self, terms, tips, p, th, d1, d2):
        """Position (2,), Jacobian (2, 2) and column-wise second derivative (2, 2) of a point."""
        pos, jac, sec = np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2))
        for i, radius, offset in terms:
            a = th[i] + offset
            e, ep = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
            pos += radius * e
            jac[:, i] += radius * ep * d1[i]
            sec[:, i] += radius * (-e * d1[i] ** 2 + ep * d2[i])
        for i, weight in tips:
            pos += weight * (self._e0[i] + p[i] * self._u[i])
            jac[:, i] += weight * self._u[i]
        return pos, jac, sec

    def _bodies(self, p, cranks=None, angles=None):
        """Per body: (mass, inertia, centre, d centre/dp, column-wise second derivative,
        d angle/dp, d^2 angle/dP_i^2 per column)."""
        p = np.asarray(p, float)
        th, d1, d2 = self._cranks(p) if cranks is None else cranks
        _, ajac, asec, owner = self._angles(p, (th, d1, d2)) if angles is None else angles
        out = []
        for _name, m, inertia, terms, tips, angle in self.bodies:
            pos, jac, sec = self._point(terms, tips, p, th, d1, d2)
            if angle is None:
                wj, ws = np.zeros(2), np.zeros(2)
            else:
                wj = ajac[angle].copy()
                ws = np.zeros(2)
                ws[owner[angle]] = asec[angle]
            out.append((m, inertia, pos, jac, sec, wj, ws))
        return out

    def _terms(self, p):
        """M, dM/dp, dUg/dp and K(p) from one evaluation of the kinematics
        (the integrator's path)."""
        p = np.asarray(p, float)
        cranks = self._cranks(p)
        angles = self._angles(p, cranks)
        bodies = self._bodies(p, cranks, angles)
        return (
            self._mass_matrix(bodies),
            self._mass_matrix_derivative(bodies),
            self._gravity_force(bodies),
            self._spring_force(angles),
        )

    def mass_matrix(self, p) -> np.ndarray:
        """M(p) (Eq. 13), 2 x 2, kg."""
        return self._mass_matrix(self._bodies(p))

    @staticmethod
    def _mass_matrix(bodies):
        M = np.zeros((2, 2))
        for m, inertia, _, jac, _, wj, _ in bodies:
            M += m * jac.T @ jac + inertia * np.outer(wj, wj)
        return M

    def mass_matrix_derivative(self, p) -> np.ndarray:
        """dM/dp_k as (2, 2, 2) array [i, j, k], analytic."""
        return self._mass_matrix_derivative(self._bodies(p))

    @staticmethod
    def _mass_matrix_derivative(bodies):
        dM = np.zeros((2, 2, 2))
        for m, inertia, _, jac, sec, wj, ws in bodies:
            for k in range(2):
                djac = np.zeros((2, 2))
                djac[:, k] = sec[:, k]
                dw = np.zeros(2)
                dw[k] = ws[k]
                dM[:, :, k] += m * (djac.T @ jac + jac.T @ djac) + inertia * (
                    np.outer(dw, wj) + np.outer(wj, dw)
                )
        return dM

    def coriolis_matrix(self, p, pd) -> np.ndarray:
        """C(p, pd) (Eqs. 21-23) in Christoffel form:
        C_ij = sum_k 1/2 (dM_ij/dp_k + dM_ik/dp_j - dM_jk/dp_i) pd_k."""
        return self._coriolis(self.mass_matrix_derivative(p), pd)

    @staticmethod
    def _coriolis(dM, pd):
        gamma = 0.5 * (dM + dM.transpose(0, 2, 1) - dM.transpose(2, 1, 0))  # [i, j, k]
        return gamma @ np.asarray(pd, float)

    def gravity_potential_j(self, p) -> float:
        """Ug (Eq. 15), J."""
        return self.gravity_m_per_s2 * sum(m * pos[1] for m, _, pos, *_ in self._bodies(p))

    def gravity_force(self, p) -> np.ndarray:
        """dUg/dp, N."""
        return self._gravity_force(self._bodies(p))

    def _gravity_force(self, bodies):
        return self.gravity_m_per_s2 * sum(m * jac[1] for m, _, _, jac, *_ in bodies)

    def hinge_rotations_rad(self, p) -> np.ndarray:
        """delta_i of HINGE_SPRINGS (`spring_names`) from the neutral pose, rad."""
        return self._rotations(self._angles(np.asarray(p, float))[0])

    def _rotations(self, angles):
        diff = (angles - self._angles0 + math.pi) % (2.0 * math.pi) - math.pi
        return self._coeff @ diff

    def spring_potential_j(self, p) -> float:
        """Us = 1/2 sum k_i delta_i^2 (Eq. 16), J."""
        delta = self.hinge_rotations_rad(p)
        return 0.5 * float(self.spring_stiffness @ delta**2)

    def spring_force(self, p) -> np.ndarray:
        """K(p) = dUs/dp (Eq. 20), N."""
        return self._spring_force(self._angles(np.asarray(p, float)))

    def _spring_force(self, angles):
        values, ajac, _, _ = angles
        return ajac.T @ (self._coeff.T @ (self.spring_stiffness * self._rotations(values)))

    def potential_hessian(self, p) -> np.ndarray:
        """d^2 (Ug + Us) / dp^2, N/m: the leg's own stiffness in actuator coordinates."""
        p = np.asarray(p, float)
        _, ajac, asec, owner = self._angles(p)
        b = self._coeff @ ajac  # d delta / dp, (9, 2)
        hess = b.T @ (self.spring_stiffness[:, None] * b)
        torque = self._coeff.T @ (
            self.spring_stiffness * self.hinge_rotations_rad(p)
        )  # dUs/d angle
        for a in range(4):
            hess[owner[a], owner[a]] += torque[a] * asec[a]
        for m, _, _, _, sec, _, _ in self._bodies(p):
            hess[0, 0] += self.gravity_m_per_s2 * m * sec[1, 0]
            hess[1, 1] += self.gravity_m_per_s2 * m * sec[1, 1]
        return hess

    def foot_jacobian(self, p) -> np.ndarray:
        """J_D = d(foot x, y)/dp (Eq. 19), the kinematics' analytic Jacobian."""
        return self.kinematics.jacobian(p[0], p[1])

    def _foot_force_hessian(self, p, foot_force) -> np.ndarray:
        """d(J_D^T F_D)/dp for a constant foot force."""
        p = np.asarray(p, float)
        th, d1, d2 = self._cranks(p)
        _, _, sec = self._point(self._foot_terms, [], p, th, d1, d2)
        return np.diag(sec.T @ np.asarray(foot_force, float))

    # -- the equation of motion --------------------------------------------------------------

    def actuator_force(self, p, mode: str, p_cmd=(0.0, 0.0)) -> np.ndarray:
        """tau for 'free' (0) or 'piezo' (-k_piezo (p - p_cmd)), N."""
        if mode == "free":
            return np.zeros(2)
        if mode == "piezo":
            return -self.k_piezo_n_per_m * (np.asarray(p, float) - np.asarray(p_cmd, float))
        raise ValueError(f"argument 'mode' must be 'free' or 'piezo' here, got {mode!r}")

    def acceleration(
        self, p, pd, mode: str = "free", p_cmd=(0.0, 0.0), foot_force=(0.0, 0.0)
    ) -> np.ndarray:
        """pdd from Eq. 19: M pdd = tau + J_D^T F_D - C pd - dUg/dp - K(p)."""
        p, pd = np.asarray(p, float), np.asarray(pd, float)
        M, dM, gravity, spring = self._terms(p)
        rhs = self.actuator_force(p, mode, p_cmd) - self._coriolis(dM, pd) @ pd - gravity - spring
        if np.any(foot_force):
            rhs = rhs + self.foot_jacobian(p).T @ np.asarray(foot_force, float)
        return np.linalg.solve(M, rhs)

    def energy_j(self, p, pd, mode: str = "free", p_cmd=(0.0, 0.0)) -> float:
        """T + Ug + Us (+ the piezo springs' energy in 'piezo' mode), J."""
        pd = np.asarray(pd, float)
        energy = (
            0.5 * pd @ self.mass_matrix(p) @ pd
            + self.gravity_potential_j(p)
            + self.spring_potential_j(p)
        )
        if mode == "piezo":
            dp = np.asarray(p, float) - np.asarray(p_cmd, float)
            energy += 0.5 * self.k_piezo_n_per_m * float(dp @ dp)
        return float(energy)

    def rk4_step(self, p, pd, dt: float, mode: str = "free", p_cmd=(0.0, 0.0)):
        """One classical Runge-Kutta step of the unforced Eq. 19 (tau from `mode`, F_D = 0)."""

        def f(q, qd):
            return qd, self.acceleration(q, qd, mode, p_cmd)

        p, pd = np.asarray(p, float), np.asarray(pd, float)
        k1 = f(p, pd)
        k2 = f(p + 0.5 * dt * k1[0], pd + 0.5 * dt * k1[1])
        k3 = f(p + 0.5 * dt * k2[0], pd + 0.5 * dt * k2[1])
        k4 = f(p + dt * k3[0], pd + dt * k3[1])
        return (
            p + dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            pd + dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
        )

    # -- statics -----------------------------------------------------------------------------

    def static_residual(self, p, mode: str, p_cmd=(0.0, 0.0), foot_force=(0.0, 0.0)) -> np.ndarray:
        """dUg/dp + K(p) - tau - J_D^T F_D, N (zero at a static equilibrium)."""
        return (
            self.gravity_force(p)
            + self.spring_force(p)
            - self.actuator_force(p, mode, p_cmd)
            - self.foot_jacobian(p).T @ np.asarray(foot_force, float)
        )

    def actuator_force_locked(self, p, foot_force=(0.0, 0.0)) -> np.ndarray:
        """'locked': the force each actuator exerts to hold the leg at p under gravity and
        F_D, N."""
        return self.static_residual(p, "free", foot_force=foot_force)

    def static_equilibrium(
        self,
        mode: str = "piezo",
        p_cmd=(0.0, 0.0),
        foot_force=(0.0, 0.0),
        tol_n: float = 1e-14,
        max_iter: int = 50,
    ) -> np.ndarray:
        """p at rest under gravity and a constant foot force F_D (N, leg frame), by Newton's method.

        'free': tau = 0, the hinge springs alone carry the load. 'piezo': actuators commanded to
        p_cmd behind their series springs. 'locked': p = p_cmd (see actuator_force_locked)."""
        if mode == "locked":
            return np.asarray(p_cmd, float).copy()
        p = np.asarray(p_cmd, float).copy()
        k_act = self.k_piezo_n_per_m if mode == "piezo" else 0.0
        for _ in range(max_iter):
            res = self.static_residual(p, mode, p_cmd, foot_force)
            if np.max(np.abs(res)) <= tol_n:
                return p
            hess = (
                self.potential_hessian(p)
                + k_act * np.eye(2)
                - self._foot_force_hessian(p, foot_force)
            )
            step = np.linalg.solve(hess, res)
            p = p - step
            if np.max(np.abs(step)) < 1e-18:
                return p
        raise RuntimeError(
            f"static equilibrium ({mode}, p_cmd={tuple(p_cmd)}, F_D={tuple(foot_force)}) "
            f"did not converge: residual {res} N"
        )

    def actuator_stiffness(self, p, mode: str) -> np.ndarray:
        """Total stiffness in actuator coordinates, N/m: d^2(Ug + Us)/dp^2
        (+ k_piezo I for 'piezo')."""
        hess = self.potential_hessian(p)
        if mode == "piezo":
            hess = hess + self.k_piezo_n_per_m * np.eye(2)
        elif mode != "free":
            raise ValueError(f"argument 'mode' must be 'free' or 'piezo' here, got {mode!r}")
        return hess

    def foot_stiffness(self, mode: str = "piezo", p_cmd=(0.0, 0.0)) -> np.ndarray:
        """Foot stiffness matrix K_D (2 x 2, N/m, leg frame x, y): dF_D = K_D dD for a small extra
        foot force about the equilibrium under gravity with the actuators commanded to p_cmd.

        K_D = J^-T K_p J^-1 with K_p = actuator_stiffness. The stiffness a test measures by pushing
        along x alone (y free) is 1 / (K_D^-1)_xx, likewise for y. 'locked' is rigid: inf."""
        if mode == "locked":
            return np.full((2, 2), np.inf)
        p = self.static_equilibrium(mode, p_cmd)
        jinv = np.linalg.inv(self.foot_jacobian(p))
        return jinv.T @ self.actuator_stiffness(p, mode) @ jinv

    def natural_frequencies_hz(self, mode: str = "piezo", p_cmd=(0.0, 0.0)) -> np.ndarray:
        """Natural frequencies (ascending, Hz) of the leg linearised about its equilibrium under
        gravity with actuators commanded to p_cmd: eig(M^-1 K_p). 'locked' is rigid: inf."""
        if mode == "locked":
            return np.full(2, np.inf)
        p = self.static_equilibrium(mode, p_cmd)
        omega2 = np.linalg.eigvals(
            np.linalg.solve(self.mass_matrix(p), self.actuator_stiffness(p, mode))
        )
        return np.sort(np.sqrt(np.real(omega2))) / (2.0 * math.pi)
