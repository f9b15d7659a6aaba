"""Kinematics of PLioBot's parallel five-bar leg (paper Section 2.2.3, Fig. 9, Table 1).

Leg frame: x forward, y up, origin at the common crank hinge O (fixed to the body); all four legs
are identical in it (config/leg.yaml says why). The mechanism:

- cranks OA1 (l1, angle theta1) and OA2 (l4, theta2) turn about O;
- couplers A1P (l2) and A2P (l3) meet at P; the lower leg continues A1P past P by l5 to the foot D;
- O-A1-P-A2 is a parallelogram (l3 = l1, l2 = l4), so A1P is parallel to OA2 and
  ``D = l1 e(theta1) + (l2 + l5) e(theta2)`` with ``e(a) = (cos a, sin a)`` -- a two-link arm
  with absolute link angles, closed-form both ways;
- crank i carries a rigid arm (OF for crank 1, OH for crank 2, length lm, at angle
  theta_i + beta_i); a connecting link (EF, GH, length ln) joins the arm's end to the actuator tip
  (E, G), which translates along a fixed line: ``E = E0 + P1 u1``, ``G = G0 + P2 u2``.

Each crank depends on its own actuator only (theta1(P1), theta2(P2): a circle-circle
intersection), so every map here is closed form: no iteration anywhere. Assembly branches (elbow
of the two-link arm, side of each connecting link, root of the actuator quadratic) are the ones of
the neutral pose P1 = P2 = 0, found once at construction.

The maps are computed once, compiled: pliobot_sim/model/_leg_kernels.py, over the leg's
constants array (`LegKinematics.leg_constants()`), which the controller's and the simulator's
kernels call too; `LegKinematics` is their Python entry (scalars, or arrays of any shape).

With the default config, P1 > 0 lifts the foot and P2 > 0 swings it forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from pliobot_msgs_py.angles import wrap_rad
from pliobot_msgs_py.compiled import entry_point
from pliobot_msgs_py.params import (
    ParameterError,
    config_files,
    declared_in,
    from_params,
    load_params,
    param,
    require_positive,
)
from pliobot_sim.model import _leg_kernels as kn
from pliobot_sim.model import piezo


@dataclass(frozen=True)
@declared_in("leg", "leg")
class LegGeometry:
    """Link lengths, neutral angles and actuator lines of one leg (config/leg.yaml, section `leg`).

    Symbols as in the paper's Table 1: l1 = |OA1|, l2 = |A1P|, l3 = |A2P|, l4 = |OA2|, l5 = |PD|,
    lm = |OF| = |OH|, ln = |EF| = |GH|. O-A1-P-A2 is a parallelogram, so l2 = l4 and l3 = l1 are
    derived (properties). The actuators' stroke is the piezo's (`LegKinematics.stroke_limit_m`).
    """

    crank1_length_m: float = param("The crank length l1 = |OA1|.", 0.0, low_open=True)
    crank2_length_m: float = param("The crank length l4 = |OA2|.", 0.0, low_open=True)
    lower_leg_extension_m: float = param(
        "The lower leg's extension l5 = |PD| past P to the foot.", 0.0
    )
    crank_arm_length_m: float = param(
        "The crank arm length lm = |OF| = |OH| (the transmission 1 / lm).", 0.0, low_open=True
    )
    connecting_link_length_m: float = param(
        "The connecting link length ln = |EF| = |GH|.", 0.0, low_open=True
    )
    crank1_neutral_angle_rad: float = param("The angle theta1_0 of crank OA1 in the neutral pose.")
    crank2_neutral_angle_rad: float = param("The angle theta2_0 of crank OA2 in the neutral pose.")
    crank_arm1_offset_rad: float = param("The rigid angle from crank OA1 to its arm OF.")
    crank_arm2_offset_rad: float = param("The rigid angle from crank OA2 to its arm OH.")
    actuator1_direction_xy: tuple[float, ...] = param(
        "The unit vector u1 along which actuator P1's tip E moves for P1 > 0."
    )
    actuator1_neutral_point_m: tuple[float, ...] = param(
        "The neutral position E0 of actuator P1's tip, ln from the arm end F0."
    )
    actuator2_direction_xy: tuple[float, ...] = param(
        "The unit vector u2 along which actuator P2's tip G moves for P2 > 0."
    )
    actuator2_neutral_point_m: tuple[float, ...] = param(
        "The neutral position G0 of actuator P2's tip, ln from the arm end H0."
    )
    neutral_foot_x_m: float = param("The foot's x at P1 = P2 = 0, checked against the kinematics.")
    stance_foot_y_m: float = param(
        "The foot's y at P1 = P2 = 0 (minus the stance height), checked against the kinematics."
    )

    def __post_init__(self):
        tol = 1e-9 * self.crank1_length_m
        for name in (
            "actuator1_direction_xy",
            "actuator2_direction_xy",
            "actuator1_neutral_point_m",
            "actuator2_neutral_point_m",
        ):
            if len(getattr(self, name)) != 2:
                raise ParameterError(
                    f"parameter '{name}' = {getattr(self, name)!r} must have 2 entries"
                )
        for name in ("actuator1_direction_xy", "actuator2_direction_xy"):
            norm = math.hypot(*getattr(self, name))
            if abs(norm - 1.0) > 1e-9:
                raise ParameterError(
                    f"parameter '{name}' = {getattr(self, name)!r} must be a unit vector"
                )
        ln = self.connecting_link_length_m
        for i, ((_, _, point), arm) in enumerate(
            zip(self._actuator_data(), self._arm_ends(self.crank_arm_length_m)), start=1
        ):
            gap = math.hypot(point[0] - arm[0], point[1] - arm[1])
            if abs(gap - ln) > tol:
                raise ParameterError(
                    f"parameter 'actuator{i}_neutral_point_m' = {point!r} is {gap:.9g} m "
                    "from the neutral "
                    f"crank arm end {arm!r}; it must be connecting_link_length_m = {ln!r} away"
                )
        x0, y0 = self.foot_at_crank_angles(
            self.crank1_neutral_angle_rad, self.crank2_neutral_angle_rad
        )
        if abs(x0 - self.neutral_foot_x_m) > tol or abs(y0 - self.stance_foot_y_m) > tol:
            raise ParameterError(
                f"parameters 'neutral_foot_x_m', 'stance_foot_y_m' = ({self.neutral_foot_x_m!r}, "
                f"{self.stance_foot_y_m!r}) disagree with the foot at the neutral crank angles "
                f"({x0!r}, {y0!r})"
            )

    @property
    def coupler1_length_m(self) -> float:
        """l2 = |A1P| = l4 (the parallelogram O-A1-P-A2)."""
        return self.crank2_length_m

    @property
    def coupler2_length_m(self) -> float:
        """l3 = |A2P| = l1 (the parallelogram O-A1-P-A2)."""
        return self.crank1_length_m

    def _actuator_data(self):
        return (
            (
                self.crank1_neutral_angle_rad,
                self.crank_arm1_offset_rad,
                self.actuator1_neutral_point_m,
            ),
            (
                self.crank2_neutral_angle_rad,
                self.crank_arm2_offset_rad,
                self.actuator2_neutral_point_m,
            ),
        )

    def _arm_ends(self, lm_m: float):
        """The neutral crank arm ends F0, H0 for an arm of length lm_m."""
        return [
            (lm_m * math.cos(theta0 + beta), lm_m * math.sin(theta0 + beta))
            for theta0, beta, _ in self._actuator_data()
        ]

    def with_crank_arm(self, lm_m: float) -> LegGeometry:
        """This leg with another crank arm lm (the transmission 1/lm): each actuator's neutral
        point moves with its arm end, keeping the connecting link's neutral direction."""
        points = [
            tuple(p + (new - old) for p, new, old in zip(point, arm_new, arm_old))
            for (_, _, point), arm_new, arm_old in zip(
                self._actuator_data(), self._arm_ends(lm_m), self._arm_ends(self.crank_arm_length_m)
            )
        ]
        return replace(
            self,
            crank_arm_length_m=lm_m,
            actuator1_neutral_point_m=points[0],
            actuator2_neutral_point_m=points[1],
        )

    @property
    def lower_leg_length_m(self) -> float:
        """|A1D| = l2 + l5."""
        return self.coupler1_length_m + self.lower_leg_extension_m

    def foot_at_crank_angles(self, theta1: float, theta2: float) -> tuple[float, float]:
        """The foot D for crank angles theta1, theta2 (rad), as LegKinematics.foot_from_crank_angles
        computes it (the kernel reads only the lengths and arm offsets set here)."""
        k = np.zeros(kn.LEG_SIZE)
        k[kn.L1], k[kn.L_LEG], k[kn.LM], k[kn.L4] = (
            self.crank1_length_m,
            self.lower_leg_length_m,
            self.crank_arm_length_m,
            self.crank2_length_m,
        )
        k[kn.BETA1], k[kn.BETA2] = self.crank_arm1_offset_rad, self.crank_arm2_offset_rad
        pose = np.empty(kn.POSE_SIZE)
        kn.poses_at_crank_angles(
            np.array([theta1], dtype=float), np.array([theta2], dtype=float), k, pose
        )
        return float(pose[_D]), float(pose[_D + 1])

    @classmethod
    def from_params(cls, params) -> LegGeometry:
        return from_params(cls, params, prefix="leg")


SCALAR_IK_CONSTANTS = kn.LEG_CONSTANTS[: kn.IK_SIZE]
"""The names of `LegKinematics.ik_constants()`'s values, in order
(pliobot_sim/model/_leg_kernels.py)."""

LEG_CONSTANTS = kn.LEG_CONSTANTS
"""The names of `LegKinematics.leg_constants()`'s values, in order: SCALAR_IK_CONSTANTS' first."""

_IK_REASONS = {
    kn.OUTSIDE_ANNULUS: (
        "out of the leg's reach (outside the annulus |l1 - l_leg| <= |OD| <= l1 + l_leg)"
    ),
    kn.ACTUATOR1_OUT_OF_REACH: "out of reach of actuator 1",
    kn.ACTUATOR2_OUT_OF_REACH: "out of reach of actuator 2",
}
_D = kn.POSE_POINTS + 2 * kn.POINT_NAMES.index("D")


def stroke_limit_of(piezo_params: piezo.PiezoParams) -> float:
    """|P1|, |P2| the actuators reach: the free stroke of `piezo_params` at its maximum field."""
    return float(piezo.free_stroke_m(piezo_params))


class LegKinematics:
    """Forward/inverse kinematics and Jacobian between actuator displacements and the foot D.

    The maps run in the compiled kernels of pliobot_sim/model/_leg_kernels.py over this leg's
    constants (`leg_constants()`): scalars through the kernel itself, arrays through its loop."""

    def __init__(self, geometry: LegGeometry, stroke_limit_m: float):
        """`stroke_limit_m`: |P1|, |P2| the actuators reach, the run's piezo's free stroke at its
        maximum field (`stroke_limit_of(piezo_params)`, Eq. 6), where the simulator clamps them."""
        self.geometry = g = geometry
        self._l1 = g.crank1_length_m
        self._l4 = g.crank2_length_m
        self._l2 = g.coupler1_length_m
        self._lleg = g.lower_leg_length_m
        self._lm = g.crank_arm_length_m
        self._ln = g.connecting_link_length_m
        self._theta0 = np.array([g.crank1_neutral_angle_rad, g.crank2_neutral_angle_rad])
        self._beta = np.array([g.crank_arm1_offset_rad, g.crank_arm2_offset_rad])
        self._u = np.array([g.actuator1_direction_xy, g.actuator2_direction_xy], dtype=float)
        self._e0 = np.array([g.actuator1_neutral_point_m, g.actuator2_neutral_point_m], dtype=float)
        self.stroke_limit_m = require_positive("stroke_limit_m", stroke_limit_m)
        # Branch signs of the neutral pose.
        delta0 = wrap_rad(g.crank1_neutral_angle_rad - g.crank2_neutral_angle_rad)
        self._elbow = 1.0 if delta0 >= 0.0 else -1.0
        if abs(math.sin(delta0)) < 1e-3:
            raise ParameterError(
                "neutral crank angles put the five-bar at a singularity (theta1 = theta2 mod pi)"
            )
        self._side = np.empty(2)
        self._root = np.empty(2)
        for i in range(2):
            alpha0 = self._theta0[i] + self._beta[i]
            gamma0 = math.atan2(self._e0[i, 1], self._e0[i, 0])
            self._side[i] = 1.0 if wrap_rad(alpha0 - gamma0) >= 0.0 else -1.0
            w0 = self._e0[i] - self._lm * np.array([math.cos(alpha0), math.sin(alpha0)])
            self._root[i] = 1.0 if float(self._u[i] @ w0) >= 0.0 else -1.0
        # Plain floats: the constants' sources.
        self._s = (
            self._elbow,
            float(self._side[0]),
            float(self._side[1]),
            float(self._root[0]),
            float(self._root[1]),
        )
        self._ab = (
            g.crank1_neutral_angle_rad,
            g.crank2_neutral_angle_rad,
            g.crank_arm1_offset_rad,
            g.crank_arm2_offset_rad,
        )
        self._uf = tuple(map(float, self._u.ravel()))
        self._ef = tuple(map(float, self._e0.ravel()))
        self.neutral_foot_m = np.array([g.neutral_foot_x_m, g.stance_foot_y_m])
        self._k = np.array(self.leg_constants())
        # The scalar kernels' compiled entries (pliobot_msgs_py.compiled).
        self._ik = entry_point(kn.foot_to_actuators, 0.0, 0.0, self._k, 0, np.empty(2), 0)

    @property
    def connecting_link_sides(self) -> tuple[float, float]:
        """The assembly branch (+1 or -1) of each connecting link, the neutral pose's: the crank
        arm's angle is the actuator tip's direction plus side x acos(...) (the EF, GH triangles)."""
        return float(self._side[0]), float(self._side[1])

    @classmethod
    def from_config(cls, params=None) -> LegKinematics:
        """The legs of config/leg.yaml and config/piezo.yaml as they are now, with the flat
        parameters `params` (`leg.*`, `piezo.*`) over them."""
        flat = {**load_params(config_files("leg", "piezo")), **(params or {})}
        return cls(
            LegGeometry.from_params(flat),
            stroke_limit_of(from_params(piezo.PiezoParams, flat, "piezo")),
        )

    def ik_constants(self) -> tuple[float, ...]:
        """The constants the inverse kinematics reads, as plain floats, for a kernel that carries
        them in its own constants array (pliobot_control/_tick_kernel.py), in this order
        (SCALAR_IK_CONSTANTS names them): l1, l_leg, lm, l1^2, l_leg^2, 2 l1 l_leg, ln^2, -l_leg
        (products taken once), the elbow and the two actuator roots' branch signs, the crank
        arms' offsets beta1, beta2, the actuator directions u1 (x, y), u2 (x, y) and neutral
        points e1 (x, y), e2 (x, y)."""
        l1, ll = self._l1, self._lleg
        return (
            (
                l1,
                ll,
                self._lm,
                l1 * l1,
                ll * ll,
                2.0 * l1 * ll,
                self._ln * self._ln,
                -ll,
                self._s[0],
                self._s[3],
                self._s[4],
                self._ab[2],
                self._ab[3],
            )
            + self._uf
            + self._ef
        )

    def leg_constants(self) -> tuple[float, ...]:
        """All the kernels' constants, as plain floats (LEG_CONSTANTS names them): `ik_constants()`,
        then lm ** 2, ln ** 2, the connecting links' branch signs, the cranks' neutral angles and
        l4 = |OA2| = |A1P|."""
        return self.ik_constants() + (
            self._lm**2,
            self._ln**2,
            self._s[1],
            self._s[2],
            self._ab[0],
            self._ab[1],
            self._l4,
        )

    # -- inverse kinematics ----------------------------------------------------------------

    def scalar_ik(self, x: float, y: float) -> tuple[float, float]:
        """(P1, P2) as plain floats for a foot point (x, y) given as plain floats, for callers
        that evaluate it many times a tick (pliobot_control.controller); ValueError naming the
        point if it is out of reach."""
        out = np.empty(2)
        status = self._ik(x, y, self._k, 0, out, 0)
        if status != kn.OK:
            raise _unreachable_foot(x, y, status)
        p1, p2 = out.tolist()
        return p1, p2

    def actuators_from_foot(self, x_m, y_m) -> np.ndarray:
        """(..., 2) P1, P2 placing the foot at (x, y) in the leg frame; ValueError naming the
        (first) point out of reach and why. Closed form (`_leg_kernels.foot_to_actuators`)."""
        if (x_m.__class__ is float or np.ndim(x_m) == 0) and (
            y_m.__class__ is float or np.ndim(y_m) == 0
        ):
            x, y = float(x_m), float(y_m)
            out = np.empty(2)
            status = self._ik(x, y, self._k, 0, out, 0)
            if status != kn.OK:
                raise _unreachable_foot(x, y, status)
            return out
        x, y = np.broadcast_arrays(np.asarray(x_m, float), np.asarray(y_m, float))
        out = np.empty(x.shape + (2,))
        xf, yf = (np.ascontiguousarray(v).reshape(-1) for v in (x, y))
        j, status = kn.foot_to_actuators_many(xf, yf, self._k, out.reshape(-1))
        if status != kn.OK:
            raise _unreachable_foot(float(xf[j]), float(yf[j]), status)
        return out

    # -- forward kinematics ----------------------------------------------------------------

    def _poses(self, p1_m, p2_m) -> np.ndarray:
        """(..., POSE_SIZE) the kernel's poses (`_leg_kernels.leg_pose`) for P1, P2."""
        p1, p2 = np.broadcast_arrays(np.asarray(p1_m, float), np.asarray(p2_m, float))
        out = np.empty(p1.shape + (kn.POSE_SIZE,))
        a, b = (np.ascontiguousarray(v).reshape(-1) for v in (p1, p2))
        j, status = kn.leg_poses(a, b, self._k, out.reshape(-1))
        if status != kn.OK:
            raise ValueError(
                f"actuator displacements (P1, P2) = ({float(a[j])!r}, {float(b[j])!r}) m "
                f"cannot be assembled: connecting link {status - kn.LINK1_OPEN + 1} "
                f"cannot reach its crank arm"
            )
        return out

    def foot_from_crank_angles(self, theta1, theta2) -> np.ndarray:
        """(..., 2) the foot D for crank angles theta1, theta2 (rad):
        l1 e(theta1) + l_leg e(theta2)."""
        t1, t2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        out = np.empty(t1.shape + (kn.POSE_SIZE,))
        kn.poses_at_crank_angles(
            np.ascontiguousarray(t1).reshape(-1),
            np.ascontiguousarray(t2).reshape(-1),
            self._k,
            out.reshape(-1),
        )
        return out[..., _D : _D + 2].copy()

    def crank_angles_from_actuators(self, p1_m, p2_m) -> np.ndarray:
        """(..., 2) theta1, theta2 for actuator displacements P1, P2
        (circle-circle intersection)."""
        return self._poses(p1_m, p2_m)[..., kn.POSE_THETA : kn.POSE_THETA + 2].copy()

    def foot_from_actuators(self, p1_m, p2_m) -> np.ndarray:
        """(..., 2) foot D (x, y) in the leg frame for actuator displacements P1, P2."""
        return self._poses(p1_m, p2_m)[..., _D : _D + 2].copy()

    def crank_angle_derivatives(self, p1_m, p2_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """theta_i(P_i), d theta_i / d P_i and d^2 theta_i / d P_i^2, each (..., 2).

        Implicit differentiation of the loop closure Phi(theta, P) = |F(theta) - E(P)|^2 - ln^2 = 0.
        """
        th = self.crank_angles_from_actuators(p1_m, p2_m)
        p = np.stack(np.broadcast_arrays(np.asarray(p1_m, float), np.asarray(p2_m, float)), axis=-1)
        alpha = th + self._beta
        ca, sa = np.cos(alpha), np.sin(alpha)
        lm = self._lm
        ux, uy = self._u[:, 0], self._u[:, 1]
        rx = lm * ca - (self._e0[:, 0] + p * ux)  # r = F - E
        ry = lm * sa - (self._e0[:, 1] + p * uy)
        ftx, fty = -lm * sa, lm * ca  # dF/dtheta
        fttx, ftty = -lm * ca, -lm * sa  # d2F/dtheta2
        phi_t = 2.0 * (rx * ftx + ry * fty)
        phi_p = -2.0 * (rx * ux + ry * uy)
        phi_tt = 2.0 * (ftx * ftx + fty * fty + rx * fttx + ry * ftty)
        phi_tp = -2.0 * (ux * ftx + uy * fty)
        phi_pp = 2.0 * (ux * ux + uy * uy)
        d1 = -phi_p / phi_t
        d2 = -(phi_pp + 2.0 * phi_tp * d1 + phi_tt * d1 * d1) / phi_t
        return th, d1, d2

    def jacobian(self, p1_m, p2_m) -> np.ndarray:
        """(2, 2) d(foot x, y)/d(P1, P2), analytic (also broadcasts to (..., 2, 2))."""
        th, d1, _ = self.crank_angle_derivatives(p1_m, p2_m)
        t1, t2 = th[..., 0], th[..., 1]
        col1 = np.stack([-self._l1 * np.sin(t1), self._l1 * np.cos(t1)], axis=-1) * d1[..., 0, None]
        col2 = (
            np.stack([-self._lleg * np.sin(t2), self._lleg * np.cos(t2)], axis=-1)
            * d1[..., 1, None]
        )
        return np.stack([col1, col2], axis=-1)

    def joint_positions(self, p1_m, p2_m) -> dict[str, np.ndarray]:
        """Hinge and foot positions 'O', 'A1', 'A2', 'P', 'D', 'E', 'F', 'G', 'H', each (..., 2)."""
        poses = self._poses(p1_m, p2_m)
        return {
            name: poses[..., kn.POSE_POINTS + 2 * j : kn.POSE_POINTS + 2 * j + 2].copy()
            for j, name in enumerate(kn.POINT_NAMES)
        }


def _unreachable_foot(x: float, y: float, status: int) -> ValueError:
    """The error for foot point (x, y) that the inverse kinematics refused with `status`."""
    return ValueError(f"foot point (x, y) = ({x!r}, {y!r}) m is {_IK_REASONS[status]}")
