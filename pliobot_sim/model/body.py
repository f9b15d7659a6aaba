"""The robot's body as data: frame, leg mounts, link masses and the legs' lumped points (numpy
only).

Leg frame: x forward, y up, origin at the crank hinge O (pliobot_sim.model.kinematics); each leg is
placed on the body by config/body.yaml with leg x -> body x, leg y -> body z, every hinge axis
along body -y. Masses follow the paper's Table 4 densities: links are thin rods of config/leg.yaml
`leg_dynamics` (density x width x thickness) along their segments, as in leg_dynamics' Lagrangian;
the piezo's moving mass (its effective-mass ratio) rides on the actuator tip, the rest of each
actuator is part of the body (docs/design.md section 4, items 3 and 5).

Use: `leg_layout(kinematics, leg_dynamics_params, piezo.mass_kg(piezo_params))` once, then
`base_mass_properties` (the simulated rigid body, every leg link lumped at its neutral pose; its
centre of mass lies over `feet_centre_m`, the paper's G), `leg_point_masses` (the nine
points whose motion gives the legs' reaction on the body) and `leg_tree_coordinates` (the
closed chain's joint angles, for the lifted-leg validation model and the hinge springs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pliobot_msgs_py.params import (
    config_files,
    declared_in,
    from_params,
    load_params,
    param,
    require_range,
)
from pliobot_sim.model.contact import CORNER_SIGNS
from pliobot_sim.model.leg_dynamics import LegDynamicsParams

LEG_LINKS = ("slider1", "link_ef", "slider2", "link_gh", "crank1", "lower_leg", "crank2", "coupler")
"""The eight links of one leg, depth-first (each child right after its parent): slider1 -> EF,
slider2 -> GH, crank1 (OA1 + arm OF) -> lower leg A1PD, crank2 (OA2 + arm OH) -> coupler A2P."""
LINKS_PER_LEG = len(LEG_LINKS)
SLIDER1, LINK_EF, SLIDER2, LINK_GH, CRANK1, LOWER_LEG, CRANK2, COUPLER = range(LINKS_PER_LEG)

HINGES = ("E", "F", "O1", "O2", "A1", "A2", "P", "H", "G")
"""Springs of one leg: the paper's Table 3 hinges, O once per crank (as leg_dynamics)."""
# Relative hinge angle = HINGE_MATRIX @ q, q = joint angles of the 8 leg links in LEG_LINKS order
# (sliders contribute nothing: they translate). Absolute angles: EF = q_EF, crank1 = q_c1,
# lower leg = q_c1 + q_A1, coupler = q_c2 + q_A2, GH = q_GH.
HINGE_MATRIX = np.array(
    [
        #  s1  EF  s2  GH  c1  A1  c2  A2
        [0, 1, 0, 0, 0, 0, 0, 0],  # E: EF vs slider1
        [0, -1, 0, 0, 1, 0, 0, 0],  # F: crank1 vs EF
        [0, 0, 0, 0, 1, 0, 0, 0],  # O1: crank1 vs body
        [0, 0, 0, 0, 0, 0, 1, 0],  # O2: crank2 vs body
        [0, 0, 0, 0, 0, 1, 0, 0],  # A1: lower leg vs crank1
        [0, 0, 0, 0, 0, 0, 0, 1],  # A2: coupler vs crank2
        [0, 0, 0, 0, 1, 1, -1, -1],  # P: lower leg vs coupler
        [0, 0, 0, -1, 0, 0, 1, 0],  # H: crank2 vs GH
        [0, 0, 0, 1, 0, 0, 0, 0],  # G: GH vs slider2
    ],
    dtype=float,
)

LEG_POINTS = ("O", "A1", "A2", "P", "D", "E", "F", "G", "H")
"""The points of a leg that carry its lumped mass (`leg_point_masses`), in this order."""


@dataclass(frozen=True)
@declared_in("body", "body")
class BodyParams:
    """Body frame and leg mounts (config/body.yaml, section `body`), in the frame-centre frame
    (x forward, y left, z up). The mounts sit ahead of the frame's centre so that the centre of
    the four feet lies under the centre of mass, where the paper puts it (G, Section 2.2.5;
    `feet_centre_m` against `base_mass_properties`, docs/decisions.md#com-over-feet)."""

    frame_length_m: float = param("The frame plate's length along body x.", 1e-4, 0.1)
    frame_width_m: float = param("The frame plate's width along body y.", 1e-4, 0.1)
    frame_thickness_m: float = param("The frame plate's thickness along body z.", 1e-4, 0.1)
    frame_density_kg_per_m3: float = param("The frame plate's density.", 10.0, 20000.0)
    leg_mount_front_x_m: float = param(
        "The x of the front legs' (1, 3) crank hinge O.", -0.05, 0.05
    )
    leg_mount_rear_x_m: float = param(
        "The x of the rear legs' (2, 4) crank hinge O, at most the front legs'.", -0.05, 0.05
    )
    leg_mount_y_m: float = param(
        "The distance of every hinge O from the sagittal plane (half the track).", 1e-4, 0.05
    )
    leg_mount_z_m: float = param("The z of every hinge O (0: the frame's mid-plane).", -0.02, 0.02)

    def __post_init__(self):
        require_range(
            "body.leg_mount_rear_x_m", self.leg_mount_rear_x_m, None, self.leg_mount_front_x_m
        )

    @property
    def frame_mass_kg(self) -> float:
        return (
            self.frame_length_m
            * self.frame_width_m
            * self.frame_thickness_m
            * self.frame_density_kg_per_m3
        )

    def mount_m(self, leg: int) -> np.ndarray:
        """O of leg 1..4 in the frame-centre frame
        (1 front-right, 2 rear-right, 3 front-left, 4 rear-left)."""
        x = self.leg_mount_front_x_m if leg in (1, 3) else self.leg_mount_rear_x_m
        y = -self.leg_mount_y_m if leg in (1, 2) else self.leg_mount_y_m
        return np.array([x, y, self.leg_mount_z_m])


def load_body_params(paths=None) -> BodyParams:
    """BodyParams from config/body.yaml (or the given parameter files)."""
    return from_params(BodyParams, load_params(paths or config_files("body")), "body")


def _rods(kg_per_m: float, segments) -> tuple[float, np.ndarray, float]:
    """Mass, centre of mass (2,) and planar inertia about that centre of thin rods (a, b) pairs."""
    masses, centres, inertias = [], [], []
    for a, b in segments:
        length = float(np.linalg.norm(b - a))
        m = kg_per_m * length
        masses.append(m)
        centres.append((a + b) / 2.0)
        inertias.append(m * length * length / 12.0)
    total = sum(masses)
    com = sum(m * c for m, c in zip(masses, centres)) / total
    inertia = sum(
        i + m * float(np.sum((c - com) ** 2)) for m, c, i in zip(masses, centres, inertias)
    )
    return total, com, inertia


def leg_to_body(xy: np.ndarray) -> np.ndarray:
    """A leg-plane vector (x forward, y up) as a body-frame vector (x forward, z up)."""
    return np.array([xy[0], 0.0, xy[1]])


@dataclass
class LegLayout:
    """One leg at its neutral pose (leg frame, metres):
    what the body and the validation model share."""

    points: dict  # joint_positions(0, 0)
    actuator_axes: np.ndarray  # (2, 2) unit directions of P1, P2 in the leg plane
    link_mass_kg: np.ndarray  # (8,)
    link_com_leg: np.ndarray  # (8, 2) centre of mass in the leg frame
    link_inertia: np.ndarray  # (8,) about the hinge axis through the centre of mass
    link_origin_leg: np.ndarray  # (8, 2) joint (link frame) origin in the leg frame
    piezo_mass_kg: float  # one bimorph's whole mass (pliobot_sim.model.piezo.mass_kg)


def leg_layout(kinematics, masses: LegDynamicsParams, piezo_mass_kg: float) -> LegLayout:
    """Neutral geometry and mass properties of one leg from the kinematics and Table 4."""
    pts = {k: np.asarray(v, dtype=float) for k, v in kinematics.joint_positions(0.0, 0.0).items()}
    h = 1e-6
    axes = []
    for name, args in (("E", (h, 0.0)), ("G", (0.0, h))):
        moved = np.asarray(kinematics.joint_positions(*args)[name], dtype=float)
        axis = (moved - pts[name]) / h
        axes.append(axis / np.linalg.norm(axis))
    rho = masses.kg_per_m
    o = pts["O"]
    specs = {
        SLIDER1: None,
        SLIDER2: None,
        LINK_EF: [(pts["E"], pts["F"])],
        LINK_GH: [(pts["G"], pts["H"])],
        CRANK1: [(o, pts["A1"]), (o, pts["F"])],
        CRANK2: [(o, pts["A2"]), (o, pts["H"])],
        LOWER_LEG: [(pts["A1"], pts["D"])],
        COUPLER: [(pts["A2"], pts["P"])],
    }
    origins = {
        SLIDER1: pts["E"],
        LINK_EF: pts["E"],
        SLIDER2: pts["G"],
        LINK_GH: pts["G"],
        CRANK1: o,
        CRANK2: o,
        LOWER_LEG: pts["A1"],
        COUPLER: pts["A2"],
    }
    mass = np.zeros(LINKS_PER_LEG)
    com = np.zeros((LINKS_PER_LEG, 2))
    inertia = np.zeros(LINKS_PER_LEG)
    piezo_moving = masses.piezo_effective_mass_ratio * piezo_mass_kg
    for k in range(LINKS_PER_LEG):
        if specs[k] is None:  # slider: the piezo's effective tip mass, a point at E or G
            mass[k], com[k], inertia[k] = piezo_moving, origins[k], 0.0
        else:
            mass[k], com[k], inertia[k] = _rods(rho, specs[k])
    if masses.foot_mass_kg > 0.0:
        m0, c0 = mass[LOWER_LEG], com[LOWER_LEG]
        mass[LOWER_LEG] = m0 + masses.foot_mass_kg
        com[LOWER_LEG] = (m0 * c0 + masses.foot_mass_kg * pts["D"]) / mass[LOWER_LEG]
        inertia[LOWER_LEG] += m0 * np.sum(
            (c0 - com[LOWER_LEG]) ** 2
        ) + masses.foot_mass_kg * np.sum((pts["D"] - com[LOWER_LEG]) ** 2)
    return LegLayout(
        pts,
        np.array(axes),
        mass,
        com,
        inertia,
        np.array([origins[k] for k in range(LINKS_PER_LEG)]),
        float(piezo_mass_kg),
    )


def hinge_stiffness_vector(hinge_stiffness: dict) -> np.ndarray:
    """Table 3 springs in HINGES order from a {'E': k, ..., 'O': k, ...} mapping."""
    return np.array([hinge_stiffness["O" if h in ("O1", "O2") else h] for h in HINGES], dtype=float)


def leg_mounts_m(body: BodyParams) -> np.ndarray:
    """(4, 3) the legs' hinges O relative to the frame's centre."""
    return np.array([body.mount_m(leg) for leg in range(1, 5)])


def feet_centre_m(body: BodyParams, layout: LegLayout) -> np.ndarray:
    """(3,) the centre of the four neutral feet D relative to the frame's centre: the paper's G
    in x and y (Section 2.2.5), where `base_mass_properties` puts the centre of mass."""
    return leg_mounts_m(body).mean(axis=0) + leg_to_body(layout.points["D"])


def base_mass_properties(body: BodyParams, layout: LegLayout, mounts_frame: np.ndarray):
    """Mass, centre of mass (3,, frame-centre coordinates) and inertia tensor (3, 3) about it of the
    simulated body: the frame plate (Table 4 composite) and the fixed part of the eight bimorphs
    (mass x (1 - effective tip ratio)) as one uniform L x W x H box (the bimorphs lie in two rows of
    four in the frame's plane, config/body.yaml), plus every link of every leg as a rigid body at
    its neutral pose (point mass at the link's centre of mass plus its own planar inertia about the
    hinge axis)."""
    L, W, H = body.frame_length_m, body.frame_width_m, body.frame_thickness_m
    slider_mass = float(layout.link_mass_kg[SLIDER1])
    box_mass = body.frame_mass_kg + 8 * (layout.piezo_mass_kg - slider_mass)
    parts = [
        (
            box_mass,
            np.zeros(3),
            np.diag(
                [
                    box_mass * (W * W + H * H) / 12,
                    box_mass * (L * L + H * H) / 12,
                    box_mass * (L * L + W * W) / 12,
                ]
            ),
        )
    ]
    for leg in range(4):
        for k in range(LINKS_PER_LEG):
            c = mounts_frame[leg] + leg_to_body(layout.link_com_leg[k])
            i_own = float(layout.link_inertia[k])
            parts.append((float(layout.link_mass_kg[k]), c, np.diag([0.0, i_own, 0.0])))
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i_own in parts:
        r = c - com
        inertia += i_own + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return mass, com, inertia


def frame_corners_m(body: BodyParams, frame_centre_m: np.ndarray) -> np.ndarray:
    """(8, 3) corners of the frame plate, body frame, from its centre:
    where a tipped robot lands."""
    L, W, H = body.frame_length_m, body.frame_width_m, body.frame_thickness_m
    return frame_centre_m + np.array(
        [[sx * L / 2, sy * W / 2, sz * H / 2] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    )


def sole_corners_m(foot_length_m: float, foot_width_m: float) -> np.ndarray:
    """(4, 3) the sole's corners relative to its centre D (body axes, z = 0),
    contact.CORNER_SIGNS order."""
    signs = CORNER_SIGNS
    return np.column_stack(
        [signs[:, 0] * foot_length_m / 2, signs[:, 1] * foot_width_m / 2, np.zeros(4)]
    )


def _angle(v: np.ndarray) -> np.ndarray:
    return np.arctan2(v[..., 1], v[..., 0])


def leg_tree_coordinates(kinematics, p1, p2, layout: LegLayout) -> np.ndarray:
    """Tree joint coordinates (..., 8), LEG_LINKS order, of the closed chain at actuators (p1, p2).

    Exact closed-chain kinematics (pliobot_sim.model.kinematics): sliders = p, every revolute the
    change of its link's absolute angle minus its parent's, from the neutral (unstressed) pose.
    """
    p1, p2 = np.broadcast_arrays(np.asarray(p1, float), np.asarray(p2, float))
    pts = kinematics.joint_positions(p1, p2)
    n = layout.points

    def turn(a, b):  # absolute angle change of the segment a->b since the neutral pose
        d = _angle(pts[b] - pts[a]) - _angle(n[b] - n[a])
        return (d + np.pi) % (2 * np.pi) - np.pi

    c1, c2 = turn("O", "A1"), turn("O", "A2")
    ef, gh = turn("E", "F"), turn("G", "H")
    lower, coupler = turn("A1", "D"), turn("A2", "P")
    return np.stack([p1, ef, p2, gh, c1, lower - c1, c2, coupler - c2], axis=-1)


def leg_point_masses(layout: LegLayout, masses: LegDynamicsParams) -> np.ndarray:
    """(9,) masses at LEG_POINTS equivalent to the leg's moving parts for translation and gravity.

    Each uniform rod of a link puts half its mass at each end (same centre of mass), the actuator
    tips carry the piezo effective mass at E and G, the optional foot mass sits at D.
    """
    rho = masses.kg_per_m
    w = dict.fromkeys(LEG_POINTS, 0.0)
    rods = (
        ("O", "A1"),
        ("O", "F"),
        ("O", "A2"),
        ("O", "H"),
        ("A1", "D"),
        ("A2", "P"),
        ("E", "F"),
        ("G", "H"),
    )
    for a, b in rods:
        m = rho * float(np.linalg.norm(layout.points[b] - layout.points[a]))
        w[a] += m / 2
        w[b] += m / 2
    w["E"] += float(layout.link_mass_kg[SLIDER1])
    w["G"] += float(layout.link_mass_kg[SLIDER2])
    w["D"] += masses.foot_mass_kg
    return np.array([w[k] for k in LEG_POINTS])
