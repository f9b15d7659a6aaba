"""The robot's coordinate frames as plain numbers: the TF tree of docs/design.md section 3 (numpy
only).

One tree, shared by the robot description (pliobot_sim.description, its URDF links and joints)
and by whatever publishes or records `/tf`:

    world -> base_link                       the body's pose (the simulator's base pose)
    base_link -> legN_mount                  fixed: the leg frame at the crank hinge O
    legN_mount -> legN_slider1 -> legN_link_ef          actuator P1's tip E, the link EF
    legN_mount -> legN_slider2 -> legN_link_gh          actuator P2's tip G, the link GH
    legN_mount -> legN_crank1 -> legN_lower_leg -> legN_foot   crank OA1 (+ arm OF), A1D, the sole D
    legN_mount -> legN_crank2 -> legN_coupler           crank OA2 (+ arm OH), the coupler A2P

The five-bar leg is a closed chain; the tree is its spanning tree of pliobot_sim.model.body
(LEG_LINKS, each child right after its parent) and the three loops it cuts are closed at F
(link EF with crank 1), H (GH with crank 2) and P (coupler with the lower leg): LOOP_CLOSURES. Each
link frame sits at the link's joint (body.LegLayout.link_origin_leg) with the leg frame's axes at
the neutral pose; a revolute joint turns about the leg's z (the robot's -y), a slider translates
along its actuator's line. The joint coordinates are body.leg_tree_coordinates, the exact
closed-chain kinematics of the actuator displacements (pliobot_sim.model.kinematics, docs/design.md
section 4.3), so the frames follow the actuator states, the legs the simulator prescribes. The
compliant legs' small sole deflection (docs/model.md section 4.1) is not in them.

Use: `RobotFrames(body, kinematics, layout)` once, then `transforms(position, orientation_xyzw,
actuator_positions_m)` each tick (world -> base_link and the 32 moving leg frames) and
`static_transforms()` once (the 8 fixed ones: mounts and feet). Each `Transform` is a parent, a
child, a translation (m) and a unit quaternion (x, y, z, w), as tf2 stores them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, FOOT_NAMES, LEG_COUNT, WORLD_FRAME
from pliobot_sim.model.body import (
    COUPLER,
    CRANK1,
    CRANK2,
    LEG_LINKS,
    LEG_POINTS,
    LINK_EF,
    LINK_GH,
    LINKS_PER_LEG,
    LOWER_LEG,
    SLIDER1,
    SLIDER2,
    BodyParams,
    LegLayout,
    base_mass_properties,
    leg_mounts_m,
    leg_to_body,
    leg_tree_coordinates,
)

LINK_PARENTS = {
    SLIDER1: None,
    LINK_EF: SLIDER1,
    SLIDER2: None,
    LINK_GH: SLIDER2,
    CRANK1: None,
    LOWER_LEG: CRANK1,
    CRANK2: None,
    COUPLER: CRANK2,
}
"""The tree's parent of each leg link (None: the leg's mount frame)."""
SLIDERS = (SLIDER1, SLIDER2)
JOINT_HINGES = {
    LINK_EF: "E",
    LINK_GH: "G",
    CRANK1: "O1",
    LOWER_LEG: "A1",
    CRANK2: "O2",
    COUPLER: "A2",
}
"""The Table 3 hinge (model.body.HINGES) each revolute tree joint stands for;
F, H and P close the loops."""
LOOP_CLOSURES = ((LINK_EF, "F", CRANK1), (LINK_GH, "H", CRANK2), (COUPLER, "P", LOWER_LEG))
"""(link, point, other link): the point both links carry, where the tree cuts the closed chain."""

LINK_SEGMENTS = {
    LINK_EF: (("E", "F"),),
    LINK_GH: (("G", "H"),),
    CRANK1: (("O", "A1"), ("O", "F")),
    CRANK2: (("O", "A2"), ("O", "H")),
    LOWER_LEG: (("A1", "D"),),
    COUPLER: (("A2", "P"),),
}
"""The bars each leg link is drawn as: the rods whose masses model.body.leg_layout sums."""
SEGMENTS = tuple(
    (LEG_POINTS.index(a), LEG_POINTS.index(b))
    for k in sorted(LINK_SEGMENTS)
    for a, b in LINK_SEGMENTS[k]
)
"""The eight bars of a leg as index pairs into LEG_POINTS."""

LEG_TO_BODY_XYZW = (math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
"""The leg frame's orientation in base_link: +90 deg about x (leg x = body x, leg y = body z,
leg z = body -y; docs/design.md section 3)."""
BODY_TO_LEG_XYZW = (-math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4))
"""Its inverse: a foot frame on the lower leg with base_link's axes at the neutral pose."""


@dataclass(frozen=True)
class Transform:
    """The pose of frame `child` in frame `parent` (tf2's convention): metres and x, y, z, w."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation_xyzw: tuple[float, float, float, float]


def mount_frame(leg: int) -> str:
    return f"leg{leg}_mount"


def link_frame(leg: int, link: int) -> str:
    """The frame (and URDF link) name of leg `leg`'s link `link` (a model.body link index)."""
    return f"leg{leg}_{LEG_LINKS[link]}"


def foot_frame(leg: int) -> str:
    return FOOT_NAMES[leg - 1]


def joint_name(leg: int, link: int) -> str:
    """The URDF joint into `link`: the actuator's name for a slider (names.ACTUATOR_NAMES), else
    `legN_hinge_<Table 3 hinge>`."""
    if link in SLIDERS:
        return ACTUATOR_NAMES[2 * (leg - 1) + SLIDERS.index(link)]
    return f"leg{leg}_hinge_{JOINT_HINGES[link]}"


def _z_turn(angle: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions x, y, z, w of turns by `angle` about z."""
    half = 0.5 * np.asarray(angle, dtype=float)
    zero = np.zeros_like(half)
    return np.stack([zero, zero, np.sin(half), np.cos(half)], axis=-1)


class RobotFrames:
    """The frames of one robot: fixed offsets from the model, moving frames from the actuators."""

    def __init__(self, body: BodyParams, kinematics, layout: LegLayout):
        self.kinematics = kinematics
        self.layout = layout
        mounts_frame = leg_mounts_m(body)
        self.total_mass_kg, self.base_com_frame_m, self.base_inertia_kg_m2 = base_mass_properties(
            body, layout, mounts_frame
        )
        self.mounts_m = mounts_frame - self.base_com_frame_m
        """(4, 3) each leg's hinge O in base_link
        (whose origin is the simulated body's centre of mass)."""
        self.frame_centre_m = -self.base_com_frame_m
        """(3,) the frame plate's centre in base_link."""
        origins = layout.link_origin_leg
        self.joint_origin_m = np.array(
            [
                origins[k] - (0.0 if LINK_PARENTS[k] is None else origins[LINK_PARENTS[k]])
                for k in range(LINKS_PER_LEG)
            ]
        )
        """(8, 2) each link's joint in its parent's frame
        (leg plane; the mount's for a root link)."""
        self.slider_axes = np.asarray(layout.actuator_axes, dtype=float)
        self.foot_offset_m = np.asarray(layout.points["D"] - origins[LOWER_LEG], dtype=float)
        """(2,) the sole centre D in the lower leg's frame."""
        self._moving_names = tuple(
            (
                leg - 1,
                k,
                mount_frame(leg) if LINK_PARENTS[k] is None else link_frame(leg, LINK_PARENTS[k]),
                link_frame(leg, k),
            )
            for leg in range(1, LEG_COUNT + 1)
            for k in range(LINKS_PER_LEG)
        )

    # -- joints ------------------------------------------------------------------------------

    def _actuators(self, actuator_positions_m) -> np.ndarray:
        p = np.asarray(actuator_positions_m, dtype=float)
        if p.shape != (len(ACTUATOR_NAMES),):
            raise ValueError(
                f"actuator_positions_m must have shape ({len(ACTUATOR_NAMES)},) in order "
                f"{', '.join(ACTUATOR_NAMES)}; got shape {p.shape}"
            )
        return p.reshape(LEG_COUNT, 2)

    def tree_coordinates(self, actuator_positions_m) -> np.ndarray:
        """(4, 8) every leg's joint coordinates (LEG_LINKS order: m for sliders, rad for hinges)."""
        p = self._actuators(actuator_positions_m)
        return leg_tree_coordinates(self.kinematics, p[:, 0], p[:, 1], self.layout)

    def joint_positions(self, actuator_positions_m) -> dict[str, float]:
        """{URDF joint name: position} of every moving joint,
        as a sensor_msgs/JointState carries them."""
        q = self.tree_coordinates(actuator_positions_m)
        return {
            joint_name(leg, k): float(q[leg - 1, k])
            for leg in range(1, LEG_COUNT + 1)
            for k in range(LINKS_PER_LEG)
        }

    # -- transforms --------------------------------------------------------------------------

    @staticmethod
    def base_transform(position_m, orientation_xyzw) -> Transform:
        """world -> base_link: the body's pose, as /pliobot/odom carries it."""
        x, y, z = (float(v) for v in position_m)
        qx, qy, qz, qw = (float(v) for v in orientation_xyzw)
        return Transform(WORLD_FRAME, BASE_FRAME, (x, y, z), (qx, qy, qz, qw))

    def leg_transforms(self, actuator_positions_m) -> tuple[Transform, ...]:
        """The 32 moving transforms (parent link -> link, each leg in LEG_LINKS order)."""
        q = self.tree_coordinates(actuator_positions_m)  # (4, 8)
        xy = np.broadcast_to(self.joint_origin_m, (LEG_COUNT, LINKS_PER_LEG, 2)).copy()
        rotations = _z_turn(q)  # (4, 8, 4)
        for i, k in enumerate(SLIDERS):
            xy[:, k] += q[:, k, None] * self.slider_axes[i]
            rotations[:, k] = (0.0, 0.0, 0.0, 1.0)
        xy, rotations = xy.tolist(), rotations.tolist()
        return tuple(
            Transform(parent, child, (xy[leg][k][0], xy[leg][k][1], 0.0), tuple(rotations[leg][k]))
            for leg, k, parent, child in self._moving_names
        )

    @property
    def moving_frame_names(self) -> tuple[tuple[str, str], ...]:
        """(parent, child) of the 32 moving leg transforms, in leg_transforms' order."""
        return tuple((parent, child) for _, _, parent, child in self._moving_names)

    def leg_transform_values(self, actuator_positions_m) -> np.ndarray:
        """(N, 32, 7) the moving leg transforms of many ticks at once, actuators (N, 8) -> per
        tick and transform (moving_frame_names' order) x y z qx qy qz qw: one vectorised
        kinematics call for N ticks (a recording's /tf, pliobot_control.lab.visual_channels)."""
        p = np.asarray(actuator_positions_m, dtype=float)
        if p.ndim != 2 or p.shape[1] != len(ACTUATOR_NAMES):
            raise ValueError(
                f"actuator_positions_m must have shape (N, {len(ACTUATOR_NAMES)}); got {p.shape}"
            )
        p = p.reshape(len(p), LEG_COUNT, 2)
        q = leg_tree_coordinates(self.kinematics, p[..., 0], p[..., 1], self.layout)  # (N, 4, 8)
        out = np.zeros(q.shape + (7,))
        out[..., :2] = self.joint_origin_m
        out[..., 3:] = _z_turn(q)
        for i, k in enumerate(SLIDERS):
            out[..., k, :2] += q[..., k, None] * self.slider_axes[i]
            out[..., k, 3:] = (0.0, 0.0, 0.0, 1.0)
        return out.reshape(len(p), LEG_COUNT * LINKS_PER_LEG, 7)  # leg-major, as named

    def transforms(
        self, position_m, orientation_xyzw, actuator_positions_m
    ) -> tuple[Transform, ...]:
        """world -> base_link, then the legs' moving frames: one tick of /tf."""
        return (self.base_transform(position_m, orientation_xyzw),) + self.leg_transforms(
            actuator_positions_m
        )

    def static_transforms(self) -> tuple[Transform, ...]:
        """The 8 fixed transforms (/tf_static): base_link -> each leg's mount, lower leg -> foot."""
        out = []
        for leg in range(1, LEG_COUNT + 1):
            out.append(
                Transform(
                    BASE_FRAME,
                    mount_frame(leg),
                    tuple(float(v) for v in self.mounts_m[leg - 1]),
                    LEG_TO_BODY_XYZW,
                )
            )
        for leg in range(1, LEG_COUNT + 1):
            out.append(
                Transform(
                    link_frame(leg, LOWER_LEG),
                    foot_frame(leg),
                    (float(self.foot_offset_m[0]), float(self.foot_offset_m[1]), 0.0),
                    BODY_TO_LEG_XYZW,
                )
            )
        return tuple(out)

    # -- points (for drawing) ----------------------------------------------------------------

    def leg_points_m(self, actuator_positions_m) -> np.ndarray:
        """(4, 9, 3) every leg's points (model.body.LEG_POINTS order) in base_link."""
        p = self._actuators(actuator_positions_m)
        pts = self.kinematics.joint_positions(p[:, 0], p[:, 1])
        return np.stack(
            [self.mounts_m + leg_to_body_rows(pts[name]) for name in LEG_POINTS], axis=1
        )

    def world_points_m(self, position_m, orientation_xyzw, actuator_positions_m) -> np.ndarray:
        """(4, 9, 3) every leg's points (LEG_POINTS order) in world, the body at the given pose."""
        rot = rotation_matrix(orientation_xyzw)
        return self.leg_points_m(actuator_positions_m) @ rot.T + np.asarray(position_m, dtype=float)

    def foot_orientations_xyzw(self, orientation_xyzw, actuator_positions_m) -> np.ndarray:
        """(4, 4) each sole's orientation in world: the body's, turned with its lower leg A1D about
        the leg's z (the body's -y)."""
        q = self.tree_coordinates(actuator_positions_m)
        half = -0.5 * (q[:, CRANK1] + q[:, LOWER_LEG])  # the lower leg's absolute turn
        turn = np.stack(
            [np.zeros(LEG_COUNT), np.sin(half), np.zeros(LEG_COUNT), np.cos(half)], axis=-1
        )
        return np.array([quaternion_product(orientation_xyzw, t) for t in turn])


def rotation_matrix(q) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion x, y, z, w."""
    x, y, z, w = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_product(a, b) -> tuple[float, float, float, float]:
    """a * b (x, y, z, w): rotation b, then a."""
    x1, y1, z1, w1 = (float(v) for v in a)
    x2, y2, z2, w2 = (float(v) for v in b)
    return (
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    )


def leg_to_body_rows(xy: np.ndarray) -> np.ndarray:
    """(n, 3) body-frame vectors of (n, 2) leg-plane vectors (model.body.leg_to_body, row-wise)."""
    xy = np.asarray(xy, dtype=float)
    return np.stack([leg_to_body(row) for row in xy.reshape(-1, 2)]).reshape(*xy.shape[:-1], 3)
