"""The legs' prescribed motion and the actuator forces it takes, through the compiled kernels.

Every leg model moves its legs exactly along the closed-chain kinematics of the commanded
actuator displacements (pliobot_sim.model.kinematics, docs/design.md section 4.3), linear in
time inside a tick. `LegMotion.advance(p_end, ts)` does one tick: the legs' poses at its end, the
feet's path over it (sole centre D and sole angle, body frame) and the legs' inertial reaction on
the body (-sum m_k a_k of the nine lumped points per leg, model.body.leg_point_masses).
`actuator_forces(...)` is the force each actuator exerts along that motion by virtual work
(cf. the paper's Eq. 19). Both run in legs/_motion_kernels.py; test/sim/reference_legs.py is their
pure-Python oracle.
"""

from __future__ import annotations

import math

import numpy as np

from pliobot_msgs_py.compiled import entry_point, field, record
from pliobot_msgs_py.names import ACTUATOR_NAMES
from pliobot_sim.legs import _motion_kernels as kn
from pliobot_sim.model import _leg_kernels as lk
from pliobot_sim.model.body import HINGE_MATRIX, LEG_POINTS, LegLayout

_D = LEG_POINTS.index("D")


def points_body_m(layout: LegLayout, mounts_m: np.ndarray) -> np.ndarray:
    """(9, 4, 3) LEG_POINTS of the four legs at the neutral pose, body frame: (x, 0, y) + mount."""
    out = np.empty((len(LEG_POINTS), 4, 3))
    for i, name in enumerate(LEG_POINTS):
        xy = np.broadcast_to(layout.points[name], (4, 2))
        out[i, :, 0] = xy[..., 0]
        out[i, :, 1] = 0.0
        out[i, :, 2] = xy[..., 1]
    return out + mounts_m


def neutral_link_angles(layout: LegLayout) -> tuple[float, ...]:
    """Neutral directions (rad) of OA1, OA2, EF, GH, A1D, A2P:
    the zeros of the chain's coordinates."""
    n = layout.points
    return tuple(
        math.atan2(float(n[b][1] - n[a][1]), float(n[b][0] - n[a][0]))
        for a, b in (("O", "A1"), ("O", "A2"), ("E", "F"), ("G", "H"), ("A1", "D"), ("A2", "P"))
    )


def hinge_spring_rows(hinge_stiffness: np.ndarray) -> tuple:
    """B^T K B (8 x 8, model.body.HINGE_MATRIX B, Table 3 stiffnesses K) as sparse rows
    ((j, value), ...)."""
    smat = HINGE_MATRIX.T @ np.diag(hinge_stiffness) @ HINGE_MATRIX
    return tuple(tuple((j, float(v)) for j, v in enumerate(row) if v != 0.0) for row in smat)


class LegMotion:
    """The four legs' prescribed motion, tick by tick; arrays as in legs/_motion_kernels.py, the
    fields of one record (`self.record`, pliobot_msgs_py.compiled.record) that the kernels take
    whole, the attributes below being views of it."""

    def __init__(
        self,
        kinematics,
        layout: LegLayout,
        point_masses: np.ndarray,
        mounts_m: np.ndarray,
        hinge_stiffness: np.ndarray,
    ):
        self.kinematics = kinematics
        g = kinematics.geometry
        self.theta2_neutral_rad = float(g.crank2_neutral_angle_rad)
        rows = hinge_spring_rows(hinge_stiffness)
        width = max(len(row) for row in rows)
        f8, i8 = np.float64, np.int64
        self.record = rec = record(
            [
                ("kin", f8, (lk.LEG_SIZE,)),
                ("mounts", f8, (4, 3)),
                ("point_mass", f8, (9,)),
                ("xh", f8, (2, 108)),
                ("acc", f8, (108,)),
                ("pts", f8, (4, 9, 2)),
                ("jac", f8, (4, 6, 2)),
                ("d1", f8, (4, 2)),
                ("lower", f8, (2, 4)),
                ("leg_wrench", f8, (6,)),
                ("feet_tick", f8, (4, 8)),
                ("pose", f8, (4 * lk.POSE_SIZE,)),
                ("phi1", f8, (4,)),
                ("neutral_angles", f8, (6,)),
                ("s_idx", i8, (8, width)),
                ("s_val", f8, (8, width)),
                ("s_cnt", i8, (8,)),
                ("force", f8, (8,)),
            ]
        )
        self.kin = field(rec, "kin")  # the leg's constants (model._leg_kernels)
        self.kin[:] = kinematics.leg_constants()
        self.mounts_m = field(rec, "mounts")
        self.mounts_m[:] = mounts_m
        self.point_masses = field(rec, "point_mass")
        self.point_masses[:] = point_masses
        self.neutral_angles = field(rec, "neutral_angles")
        self.neutral_angles[:] = neutral_link_angles(layout)
        self.s_idx, self.s_val, self.s_cnt = (
            field(rec, "s_idx"),
            field(rec, "s_val"),
            field(rec, "s_cnt"),
        )
        self.s_cnt[:] = [len(row) for row in rows]
        for r, row in enumerate(rows):
            for n, (j, v) in enumerate(row):
                self.s_idx[r, n], self.s_val[r, n] = j, v
        flat = points_body_m(layout, mounts_m).ravel()
        self.points = field(rec, "xh")  # (2, 108): LEG_POINTS at the tick's start, end
        self.points[:] = flat
        self.feet_tick = field(rec, "feet_tick")  # per foot: D (3), dD/dt (3), phi, dphi/dt
        self.feet_tick[:, 0:3] = flat.reshape(9, 4, 3)[_D]
        self.leg_wrench = field(rec, "leg_wrench")  # the legs' reaction force, moment (body frame)
        self._acc, self._pts, self._jac = field(rec, "acc"), field(rec, "pts"), field(rec, "jac")
        self._d1, self._lower = field(rec, "d1"), field(rec, "lower")
        self.force = field(rec, "force")  # the actuator forces along the last tick (N)
        # The kernels' compiled entries (pliobot_msgs_py.compiled).
        orn = (0.0, 0.0, 0.0, 1.0)
        self._advance = entry_point(kn.advance_record, np.zeros(8), 1e-3, rec)
        self._forces = entry_point(
            kn.actuator_forces_record, orn, 1.0, np.zeros((4, 6)), np.zeros(8), rec
        )

    def advance(self, p_end: np.ndarray, ts: float) -> None:
        """One tick to the displacements `p_end` (8,): poses, feet's path, legs' reaction."""
        p_end = np.ascontiguousarray(p_end, dtype=float)
        if not self._advance(p_end, float(ts), self.record):
            self.refuse(p_end)

    def refuse(self, p_end: np.ndarray) -> None:
        """Raise ValueError naming the first leg's actuators whose displacements in `p_end` (8,)
        the linkage cannot assemble (the kinematics' reason), as `advance` does for them."""
        for leg in range(4):
            try:
                self.kinematics.crank_angles_from_actuators(p_end[2 * leg], p_end[2 * leg + 1])
            except ValueError as error:
                raise ValueError(
                    f"actuators {ACTUATOR_NAMES[2 * leg]}, {ACTUATOR_NAMES[2 * leg + 1]}: {error}"
                ) from None
        raise RuntimeError(
            f"the legs' motion refused displacements the kinematics accepts: {p_end.tolist()}"
        )

    def actuator_forces(
        self, orn, gravity_m_s2: float, foot_wrench: np.ndarray, p_cmd: np.ndarray
    ) -> np.ndarray:
        """(8,) actuator forces (N) along the last tick's motion; `orn` the body's orientation
        (x, y, z, w), `foot_wrench` (4, 6) the ground's force and moment about D (world; float64,
        C order). The array returned is this motion's own, overwritten by the next call."""
        self._forces(
            orn,
            float(gravity_m_s2),
            foot_wrench,
            np.ascontiguousarray(p_cmd, dtype=float),
            self.record,
        )
        return self.force

    def feet_body_m(self) -> np.ndarray:
        """(4, 3) the sole centres D at the tick's end, body frame (before any leg deflection)."""
        o = 12 * _D
        return np.array(self.points[1][o : o + 12]).reshape(4, 3)
