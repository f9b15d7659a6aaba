"""The oracles of the leg's compiled kinematics (pliobot_sim/model/_leg_kernels.py).

`NumpyLegKinematics(kin)` is LegKinematics' numpy implementation as it ran before the kernels:
the crank angles from the foot (the two-link arm's elbow, wrapped near the neutral angles) and
the actuators from the crank angles, the crank angles from the actuators (circle-circle
intersections) and the joint positions, in numpy (whose arccos and arctan2 may differ from
libm's in the last bit, so it agrees with the kernels to rounding). `scalar_ik_closure(kin)` is
the scalar inverse kinematics as the closure over plain floats and the math module that the
kernel compiles, the same operations in the same order, so equal to it to the last bit. Both
read only the leg's geometry and branch signs (LegKinematics' own attributes), no kernel.
Shared by test/model/test_kinematics.py and test/sim/test_sim_kernel.py; not production paths.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_msgs_py.angles import wrap_rad


class NumpyLegKinematics:
    """The numpy forms of LegKinematics' maps, over `kin`'s geometry and branch signs."""

    def __init__(self, kin):
        self._l1, self._l4, self._l2, self._lleg = kin._l1, kin._l4, kin._l2, kin._lleg
        self._lm, self._ln = kin._lm, kin._ln
        self._theta0, self._beta, self._u, self._e0 = kin._theta0, kin._beta, kin._u, kin._e0
        self._elbow, self._side, self._root = kin._elbow, kin._side, kin._root

    def foot_from_crank_angles(self, theta1, theta2) -> np.ndarray:
        theta1, theta2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        x = self._l1 * np.cos(theta1) + self._lleg * np.cos(theta2)
        y = self._l1 * np.sin(theta1) + self._lleg * np.sin(theta2)
        return np.stack([x, y], axis=-1)

    def crank_angles_from_foot(self, x_m, y_m) -> np.ndarray:
        """(..., 2) theta1, theta2 placing the foot at (x, y); ValueError if out of reach."""
        x, y = np.broadcast_arrays(np.asarray(x_m, float), np.asarray(y_m, float))
        l1, ll = self._l1, self._lleg
        c = (x * x + y * y - l1 * l1 - ll * ll) / (2.0 * l1 * ll)
        if np.any(~(np.abs(c) <= 1.0)):
            raise ValueError("foot point out of the leg's reach (outside the annulus)")
        delta = self._elbow * np.arccos(c)
        theta1 = np.arctan2(y, x) - np.arctan2(-ll * np.sin(delta), l1 + ll * np.cos(delta))
        theta2 = theta1 - delta
        theta1 = self._theta0[0] + wrap_rad(np.asarray(theta1 - self._theta0[0]))
        theta2 = self._theta0[1] + wrap_rad(np.asarray(theta2 - self._theta0[1]))
        return np.stack([theta1, theta2], axis=-1)

    def crank_angles_from_actuators(self, p1_m, p2_m) -> np.ndarray:
        """(..., 2) theta1, theta2 for actuator displacements P1, P2 (circle-circle
        intersection)."""
        p = np.stack(np.broadcast_arrays(np.asarray(p1_m, float), np.asarray(p2_m, float)), axis=-1)
        ex = self._e0[:, 0] + p * self._u[:, 0]
        ey = self._e0[:, 1] + p * self._u[:, 1]
        d2 = ex * ex + ey * ey
        d = np.sqrt(d2)
        c = (self._lm**2 + d2 - self._ln**2) / (2.0 * self._lm * d)
        if np.any(~(np.abs(c) <= 1.0)):
            raise ValueError("a connecting link cannot reach its crank arm")
        alpha = np.arctan2(ey, ex) + self._side * np.arccos(c)
        return self._theta0 + wrap_rad(np.asarray(alpha - self._beta - self._theta0))

    def actuators_from_crank_angles(self, theta1, theta2) -> np.ndarray:
        """(..., 2) P1, P2 that put the cranks at theta1, theta2 (root of a quadratic in P)."""
        th = np.stack(
            np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float)), axis=-1
        )
        alpha = th + self._beta
        wx = self._e0[:, 0] - self._lm * np.cos(alpha)
        wy = self._e0[:, 1] - self._lm * np.sin(alpha)
        b = wx * self._u[:, 0] + wy * self._u[:, 1]
        disc = b * b - (wx * wx + wy * wy - self._ln**2)
        if np.any(~(disc >= 0.0)):
            raise ValueError("crank angles out of an actuator's reach")
        return -b + self._root * np.sqrt(disc)

    def foot_from_actuators(self, p1_m, p2_m) -> np.ndarray:
        th = self.crank_angles_from_actuators(p1_m, p2_m)
        return self.foot_from_crank_angles(th[..., 0], th[..., 1])

    def actuators_from_foot(self, x_m, y_m) -> np.ndarray:
        th = self.crank_angles_from_foot(x_m, y_m)
        return self.actuators_from_crank_angles(th[..., 0], th[..., 1])

    def joint_positions(self, p1_m, p2_m) -> dict[str, np.ndarray]:
        """Hinge and foot positions 'O', 'A1', 'A2', 'P', 'D', 'E', 'F', 'G', 'H', each (..., 2)."""
        th = self.crank_angles_from_actuators(p1_m, p2_m)
        p = np.stack(np.broadcast_arrays(np.asarray(p1_m, float), np.asarray(p2_m, float)), axis=-1)
        t1, t2 = th[..., 0], th[..., 1]

        def e(a):
            return np.stack([np.cos(a), np.sin(a)], axis=-1)

        a1 = self._l1 * e(t1)
        return {
            "O": np.zeros_like(a1),
            "A1": a1,
            "A2": self._l4 * e(t2),
            "P": a1 + self._l2 * e(t2),
            "D": a1 + self._lleg * e(t2),
            "E": self._e0[0] + p[..., 0, None] * self._u[0],
            "F": self._lm * e(t1 + self._beta[0]),
            "G": self._e0[1] + p[..., 1, None] * self._u[1],
            "H": self._lm * e(t2 + self._beta[1]),
        }


def scalar_ik_closure(kin):
    """`scalar_ik(x, y) -> (P1, P2)` as the closure over `kin`'s constants (plain floats, the math
    module) that LegKinematics ran before the kernel: the elbow's cosine, theta1 and theta2 (not
    wrapped), then each actuator's root; ValueError naming the point and the reason."""
    (
        l1,
        ll,
        lm,
        l1_sq,
        ll_sq,
        two_l1_ll,
        ln_sq,
        neg_ll,
        elbow,
        root1,
        root2,
        beta1,
        beta2,
        u1x,
        u1y,
        u2x,
        u2y,
        e1x,
        e1y,
        e2x,
        e2y,
    ) = (
        kin._l1,
        kin._lleg,
        kin._lm,
        kin._l1 * kin._l1,
        kin._lleg * kin._lleg,
        2.0 * kin._l1 * kin._lleg,
        kin._ln * kin._ln,
        -kin._lleg,
        kin._s[0],
        kin._s[3],
        kin._s[4],
        kin._ab[2],
        kin._ab[3],
        *kin._uf,
        *kin._ef,
    )
    acos, atan2, cos, sin, sqrt = math.acos, math.atan2, math.cos, math.sin, math.sqrt

    def scalar_ik(x: float, y: float) -> tuple[float, float]:
        c = (x * x + y * y - l1_sq - ll_sq) / two_l1_ll
        if not -1.0 <= c <= 1.0:
            raise ValueError(
                f"foot point (x, y) = ({x!r}, {y!r}) m is out of the leg's reach "
                f"(outside the annulus |l1 - l_leg| <= |OD| <= l1 + l_leg)"
            )
        delta = elbow * acos(c)
        theta1 = atan2(y, x) - atan2(neg_ll * sin(delta), l1 + ll * cos(delta))
        alpha = theta1 + beta1
        wx = e1x - lm * cos(alpha)
        wy = e1y - lm * sin(alpha)
        b = wx * u1x + wy * u1y
        disc = b * b - (wx * wx + wy * wy - ln_sq)
        if disc < 0.0:
            raise ValueError(f"foot point (x, y) = ({x!r}, {y!r}) m is out of reach of actuator 1")
        p1 = -b + root1 * sqrt(disc)
        alpha = theta1 - delta + beta2
        wx = e2x - lm * cos(alpha)
        wy = e2y - lm * sin(alpha)
        b = wx * u2x + wy * u2y
        disc = b * b - (wx * wx + wy * wy - ln_sq)
        if disc < 0.0:
            raise ValueError(f"foot point (x, y) = ({x!r}, {y!r}) m is out of reach of actuator 2")
        return p1, -b + root2 * sqrt(disc)

    return scalar_ik


def crank_angles_math(kin, p1: float, p2: float) -> tuple[float, float]:
    """theta1, theta2 for P1, P2 in plain floats and the math module (libm, as the kernels): the
    circle-circle intersection of `NumpyLegKinematics.crank_angles_from_actuators`, wrapped
    within pi of the neutral angles; ValueError if a link cannot be assembled."""
    out = []
    for i, p in enumerate((p1, p2)):
        ex = kin._ef[2 * i] + p * kin._uf[2 * i]
        ey = kin._ef[2 * i + 1] + p * kin._uf[2 * i + 1]
        d2 = ex * ex + ey * ey
        c = (kin._lm**2 + d2 - kin._ln**2) / (2.0 * kin._lm * math.sqrt(d2))
        if not abs(c) <= 1.0:
            raise ValueError(f"connecting link {i + 1} cannot reach its crank arm")
        alpha = math.atan2(ey, ex) + kin._s[1 + i] * math.acos(c)
        theta0 = kin._ab[i]
        out.append(
            theta0 + ((alpha - kin._ab[2 + i] - theta0 + math.pi) % (2.0 * math.pi) - math.pi)
        )
    return out[0], out[1]
