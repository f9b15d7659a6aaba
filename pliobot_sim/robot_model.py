"""PLioBot as one pybullet multibody, generated from config/ (paper Section 3.1, Fig. 24).

The model (per leg, all in the leg plane; leg frame x forward, y up, origin at O, placed on the
body by config/body.yaml with leg x -> body x, leg y -> body z, every hinge axis along body -y so
that a positive joint angle turns the leg frame's x toward its y):

    tree joints (Featherstone, reduced coordinates)           loop closures (JOINT_POINT2POINT)
    body -P1 prismatic-> slider1 -E revolute-> link EF          EF end F  == crank1 point F
    body -P2 prismatic-> slider2 -G revolute-> link GH          GH end H  == crank2 point H
    body -O revolute-> crank1 (OA1 + arm OF) -A1-> lower leg A1PD (carries the foot)
    body -O revolute-> crank2 (OA2 + arm OH) -A2-> coupler A2P  coupler end P == lower leg point P

That is 8 links and 3 closed loops per leg, 32 links and 12 loops in all. The hinges F, H and P are
cut joints of the loops: the planar relative angle of every hinge is a constant linear combination
of the tree coordinates (`HINGE_MATRIX`), so all eight Table 3 springs (E, F, O for each crank,
A1, A2, P, H, G; stiffness from pliobot_sim.model.hinge's dimensions) are applied exactly as joint
torques `tau = -B^T K B q` with B constant. The neutral pose (P1 = P2 = 0) is built unstressed.

Masses (Table 4 densities): links are composite beams of config/leg.yaml `leg_dynamics`
(density 0.5 g/cm^3, width x thickness section) along their segments, the same numbers as
leg_dynamics' Lagrangian; the piezo moving mass (effective-mass ratio of leg_dynamics) rides on
the slider, the rest of each 108 mg actuator (5 g/cm^3 x 21.6 mm^3) is lumped into the body with
the composite frame. No link has a collision shape: Bullet computes no contact at all, the foot
law is applied by the simulator (so nothing is counted twice and Bullet's 1 mm margin is moot).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pliobot_msgs_py.params import (ParameterError, config_files, from_params, load_params,
                                    require_range, section)

LEG_LINKS = ("slider1", "link_ef", "slider2", "link_gh", "crank1", "lower_leg", "crank2", "coupler")
"""Links of one leg in creation order; link (and joint) index = 8 * (leg - 1) + position here.
The order is depth-first (each child right after its parent), the order pybullet numbers links in."""
LINKS_PER_LEG = len(LEG_LINKS)
SLIDER1, LINK_EF, SLIDER2, LINK_GH, CRANK1, LOWER_LEG, CRANK2, COUPLER = range(LINKS_PER_LEG)
REVOLUTE_LINKS = (LINK_EF, LINK_GH, CRANK1, LOWER_LEG, CRANK2, COUPLER)

HINGES = ("E", "F", "O1", "O2", "A1", "A2", "P", "H", "G")
"""Springs of one leg: Table 3's hinges, O once per crank (as leg_dynamics)."""
# Relative hinge angle = HINGE_MATRIX @ q, q = joint angles of the 8 leg links in LEG_LINKS order
# (sliders contribute nothing: they translate). Absolute angles: EF = q_EF, crank1 = q_c1,
# lower leg = q_c1 + q_A1, coupler = q_c2 + q_A2, GH = q_GH.
HINGE_MATRIX = np.array([
    #  s1  EF  s2  GH  c1  A1  c2  A2
    [0, 1, 0, 0, 0, 0, 0, 0],     # E: EF vs slider1
    [0, -1, 0, 0, 1, 0, 0, 0],    # F: crank1 vs EF
    [0, 0, 0, 0, 1, 0, 0, 0],     # O1: crank1 vs body
    [0, 0, 0, 0, 0, 0, 1, 0],     # O2: crank2 vs body
    [0, 0, 0, 0, 0, 1, 0, 0],     # A1: lower leg vs crank1
    [0, 0, 0, 0, 0, 0, 0, 1],     # A2: coupler vs crank2
    [0, 0, 0, 0, 1, 1, -1, -1],   # P: lower leg vs coupler
    [0, 0, 0, -1, 0, 0, 1, 0],    # H: crank2 vs GH
    [0, 0, 0, 1, 0, 0, 0, 0],     # G: GH vs slider2
], dtype=float)


@dataclass(frozen=True)
class BodyParams:
    """Body frame and leg mounts (config/body.yaml)."""

    frame_length_m: float = 30.0e-3
    frame_width_m: float = 12.0e-3
    frame_thickness_m: float = 0.6e-3
    frame_density_kg_per_m3: float = 500.0
    piezo_volume_m3: float = 21.6e-9
    piezo_density_kg_per_m3: float = 5000.0
    leg_mount_front_x_m: float = 14.0e-3
    leg_mount_rear_x_m: float = -2.0e-3
    leg_mount_y_m: float = 7.0e-3
    leg_mount_z_m: float = 0.0

    def __post_init__(self):
        for name in ("frame_length_m", "frame_width_m", "frame_thickness_m"):
            require_range(f"body.{name}", getattr(self, name), 1e-4, 0.1)
        for name in ("frame_density_kg_per_m3", "piezo_density_kg_per_m3"):
            require_range(f"body.{name}", getattr(self, name), 10.0, 20000.0)
        require_range("body.piezo_volume_m3", self.piezo_volume_m3, 1e-12, 1e-6)
        require_range("body.leg_mount_front_x_m", self.leg_mount_front_x_m, -0.05, 0.05)
        require_range("body.leg_mount_rear_x_m", self.leg_mount_rear_x_m, -0.05, self.leg_mount_front_x_m,
                      low_open=False)
        require_range("body.leg_mount_y_m", self.leg_mount_y_m, 1e-4, 0.05)
        require_range("body.leg_mount_z_m", self.leg_mount_z_m, -0.02, 0.02)

    @property
    def piezo_mass_kg(self) -> float:
        return self.piezo_volume_m3 * self.piezo_density_kg_per_m3  # Table 4

    @property
    def frame_mass_kg(self) -> float:
        return (self.frame_length_m * self.frame_width_m * self.frame_thickness_m
                * self.frame_density_kg_per_m3)

    def mount_m(self, leg: int) -> np.ndarray:
        """O of leg 1..4 in the body frame (1 front-right, 2 rear-right, 3 front-left, 4 rear-left)."""
        x = self.leg_mount_front_x_m if leg in (1, 3) else self.leg_mount_rear_x_m
        y = -self.leg_mount_y_m if leg in (1, 2) else self.leg_mount_y_m
        return np.array([x, y, self.leg_mount_z_m])


def load_body_params(paths=None) -> BodyParams:
    return from_params(BodyParams, load_params(paths or config_files("body")), "body")


@dataclass(frozen=True)
class LinkMassParams:
    """The leg's link section and piezo effective mass, shared with leg_dynamics (config/leg.yaml)."""

    link_density_kg_per_m3: float
    link_width_m: float
    link_thickness_m: float
    foot_mass_kg: float
    piezo_effective_mass_ratio: float

    def __post_init__(self):
        require_range("leg_dynamics.link_density_kg_per_m3", self.link_density_kg_per_m3, 10.0, 20000.0)
        require_range("leg_dynamics.link_width_m", self.link_width_m, 1e-5, 1e-2)
        require_range("leg_dynamics.link_thickness_m", self.link_thickness_m, 1e-6, 1e-2)
        require_range("leg_dynamics.foot_mass_kg", self.foot_mass_kg, 0.0, 1e-3)
        require_range("leg_dynamics.piezo_effective_mass_ratio", self.piezo_effective_mass_ratio, 0.0, 1.0,
                      low_open=True)

    @property
    def kg_per_m(self) -> float:
        return self.link_density_kg_per_m3 * self.link_width_m * self.link_thickness_m


def load_link_mass_params(paths=None) -> LinkMassParams:
    params = section(load_params(paths or config_files("leg")), "leg_dynamics")
    keys = ("link_density_kg_per_m3", "link_width_m", "link_thickness_m", "foot_mass_kg",
            "piezo_effective_mass_ratio")
    missing = [k for k in keys if k not in params]
    if missing:
        raise ParameterError(f"config/leg.yaml leg_dynamics lacks {', '.join(missing)}")
    return LinkMassParams(**{k: float(params[k]) for k in keys})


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
    inertia = sum(i + m * float(np.sum((c - com) ** 2)) for m, c, i in zip(masses, centres, inertias))
    return total, com, inertia


def leg_to_body(xy: np.ndarray) -> np.ndarray:
    """A leg-plane vector (x forward, y up) as a body-frame vector (x forward, z up)."""
    return np.array([xy[0], 0.0, xy[1]])


@dataclass
class LegLayout:
    """Per-leg numbers the builder and simulator share (leg frame, metres)."""

    points: dict                 # joint_positions(0, 0)
    actuator_axes: np.ndarray    # (2, 2) unit directions of P1, P2 in the leg plane
    link_mass_kg: np.ndarray     # (8,)
    link_com_leg: np.ndarray     # (8, 2) centre of mass in the leg frame
    link_inertia: np.ndarray     # (8,) about the hinge axis through the centre of mass
    link_origin_leg: np.ndarray  # (8, 2) joint (link frame) origin in the leg frame


def leg_layout(kinematics, masses: LinkMassParams, piezo_mass_kg: float) -> LegLayout:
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
        SLIDER1: None, SLIDER2: None,
        LINK_EF: [(pts["E"], pts["F"])], LINK_GH: [(pts["G"], pts["H"])],
        CRANK1: [(o, pts["A1"]), (o, pts["F"])], CRANK2: [(o, pts["A2"]), (o, pts["H"])],
        LOWER_LEG: [(pts["A1"], pts["D"])], COUPLER: [(pts["A2"], pts["P"])],
    }
    origins = {SLIDER1: pts["E"], LINK_EF: pts["E"], SLIDER2: pts["G"], LINK_GH: pts["G"],
               CRANK1: o, CRANK2: o, LOWER_LEG: pts["A1"], COUPLER: pts["A2"]}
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
        inertia[LOWER_LEG] += (m0 * np.sum((c0 - com[LOWER_LEG]) ** 2)
                               + masses.foot_mass_kg * np.sum((pts["D"] - com[LOWER_LEG]) ** 2))
    return LegLayout(pts, np.array(axes), mass, com, inertia,
                     np.array([origins[k] for k in range(LINKS_PER_LEG)]))


LEG_MODELS = ("reduced", "full")
"""'full': the 8 links of every leg as multibody links (32); 'reduced': the base alone, every leg
link's mass lumped into it at the neutral pose, the legs' motion prescribed (simulator.py)."""


@dataclass
class RobotHandles:
    """What the simulator needs after building: ids, indices, geometry, springs, mass properties."""

    body_id: int
    layout: LegLayout
    leg_model: str
    mounts_m: np.ndarray              # (4, 3) O of each leg in the body frame (origin: base centre of mass)
    total_mass_kg: float
    base_mass_kg: float
    base_inertia_kg_m2: np.ndarray    # (3,) principal moments about the base centre of mass (body axes)
    base_product_xz_kg_m2: float      # the product of inertia dropped by the diagonal (reported, see build_robot)
    frame_centre_m: np.ndarray        # (3,) the frame's geometric centre in the body frame
    leg_links: tuple                  # LEG_LINKS positions present per leg
    driven_joints: list[int]          # every joint, servoed along the closed-chain coordinates
    slider_joints: list[int]          # 8 in actuator order (full model), [] (reduced)
    revolute_joints: list[int]
    foot_links: list[int]             # 4 (the lower legs)
    constraint_ids: list[int]
    hinge_stiffness: np.ndarray       # (9,) N m/rad, HINGES order
    spring_matrix: np.ndarray         # tau_rev = -spring_matrix @ q_rev (all four legs, full model)
    foot_corners_link: np.ndarray = field(default=None)  # (4, 4, 3) sole corners in each foot link frame
    foot_d_link: np.ndarray = field(default=None)        # (3,) the sole centre D in the foot link frame


def hinge_stiffness_vector(hinge_stiffness: dict) -> np.ndarray:
    """Table 3 springs in HINGES order from a {'E': k, ..., 'O': k, ...} mapping."""
    return np.array([hinge_stiffness["O" if h in ("O1", "O2") else h] for h in HINGES], dtype=float)


def spring_matrix(stiffness: np.ndarray) -> np.ndarray:
    """-d tau / d q for the revolute joints of one leg (6 x 6): B^T K B restricted to revolutes."""
    full = HINGE_MATRIX.T @ np.diag(stiffness) @ HINGE_MATRIX
    return full[np.ix_(REVOLUTE_LINKS, REVOLUTE_LINKS)]


def base_mass_properties(body: BodyParams, layout: LegLayout, mounts_frame: np.ndarray, lumped_links):
    """Mass, centre of mass (3,, frame-centre coordinates), inertia tensor (3, 3) about it of the base.

    The base is the frame plate (Table 4 composite) plus the fixed part of the eight bimorphs
    (mass x (1 - effective tip ratio)), both as one uniform L x W x H box (the bimorphs lie in two
    rows of four in the frame's plane, config/body.yaml), plus, in the reduced model, the links in
    `lumped_links` of every leg as rigid bodies at their neutral pose (point mass at the link's
    centre of mass plus its own planar inertia about the hinge axis).
    """
    L, W, H = body.frame_length_m, body.frame_width_m, body.frame_thickness_m
    slider_mass = float(layout.link_mass_kg[SLIDER1])
    box_mass = body.frame_mass_kg + 8 * (body.piezo_mass_kg - slider_mass)
    parts = [(box_mass, np.zeros(3), np.diag([box_mass * (W * W + H * H) / 12, box_mass * (L * L + H * H) / 12,
                                                box_mass * (L * L + W * W) / 12]))]
    for leg in range(4):
        for k in lumped_links:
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


def build_robot(client, body: BodyParams, layout: LegLayout, hinge_stiffness: np.ndarray,
                foot_corners_leg: np.ndarray, base_position, base_orientation_xyzw,
                constraint_max_force_n: float, constraint_erp: float, visual: bool = False,
                close_loops: bool = False, leg_model: str = "reduced") -> RobotHandles:
    """Create the multibody (and, with `close_loops`, the full model's 12 loop closures) on `client`.

    `leg_model`: 'full' builds the eight links of every leg (module docstring); 'reduced' the base
    alone, all leg links' masses lumped into it (the simulator prescribes the legs' motion). The body frame's origin is the base's centre of mass (the frame centre plus the offset of
    the lumped masses), so pybullet's base pose (which is the base inertial frame) is the body
    frame. The base inertia is given by its diagonal in body axes; the product I_xz that the
    asymmetric front/rear leg mounts create is returned (it is < 2% of the smallest moment).
    `foot_corners_leg` (4, 3): the sole's corners relative to D in the leg's body-aligned frame
    (x forward, y left, z up); they ride on the lower-leg link.
    """
    import pybullet as pb

    if leg_model not in LEG_MODELS:
        raise ValueError(f"leg_model {leg_model!r} is not one of {LEG_MODELS}")
    if close_loops and leg_model != "full":
        raise ValueError("loop closures need leg_model 'full'")
    n_legs = 4
    links = tuple(range(LINKS_PER_LEG)) if leg_model == "full" else ()
    lumped = tuple(k for k in range(LINKS_PER_LEG) if k not in links)
    mounts_frame = np.array([body.mount_m(leg) for leg in range(1, n_legs + 1)])
    base_mass, base_com, base_inertia = base_mass_properties(body, layout, mounts_frame, lumped)
    mounts = mounts_frame - base_com
    parents = {SLIDER1: -1, LINK_EF: SLIDER1, SLIDER2: -1, LINK_GH: SLIDER2, CRANK1: -1, CRANK2: -1,
               LOWER_LEG: CRANK1, COUPLER: CRANK2}
    hinge_axis = [0.0, -1.0, 0.0]
    masses, positions, inertial_pos, parent_idx, types, axes, inertias = [], [], [], [], [], [], []
    n_per_leg = len(links)
    for leg in range(n_legs):
        base_index = leg * n_per_leg
        for k in links:
            parent = parents[k]
            origin = layout.link_origin_leg[k]
            if parent < 0:
                rel = mounts[leg] + leg_to_body(origin)
                parent_idx.append(0)
            else:
                rel = leg_to_body(origin - layout.link_origin_leg[parent])
                parent_idx.append(base_index + links.index(parent) + 1)  # pybullet: 0 = base, link i -> i + 1
            positions.append(rel.tolist())
            inertial_pos.append(leg_to_body(layout.link_com_leg[k] - origin).tolist())
            masses.append(float(layout.link_mass_kg[k]))
            if k in (SLIDER1, SLIDER2):
                types.append(pb.JOINT_PRISMATIC)
                axes.append(leg_to_body(layout.actuator_axes[0 if k == SLIDER1 else 1]).tolist())
                inertias.append([1e-15] * 3)  # point mass; a floor keeps the articulated inertia regular
            else:
                types.append(pb.JOINT_REVOLUTE)
                axes.append(hinge_axis)
                # planar link: its in-plane moment about the hinge axis; the out-of-plane ones of a
                # thin beam (about its own axis ~0, about the other ~ the same) set alike.
                inertias.append([float(layout.link_inertia[k])] * 3)
    n = len(masses)
    L, W, H = body.frame_length_m, body.frame_width_m, body.frame_thickness_m
    vis_base = vis_link = -1
    if visual:
        vis_base = client.createVisualShape(pb.GEOM_BOX, halfExtents=[L / 2, W / 2, H / 2],
                                            rgbaColor=[0.2, 0.2, 0.2, 1], visualFramePosition=(-base_com).tolist())
        vis_link = client.createVisualShape(pb.GEOM_SPHERE, radius=2.5e-4, rgbaColor=[0.9, 0.6, 0.1, 1])
    body_id = client.createMultiBody(
        baseMass=base_mass, baseCollisionShapeIndex=-1, baseVisualShapeIndex=vis_base,
        basePosition=list(base_position), baseOrientation=list(base_orientation_xyzw),
        linkMasses=masses, linkCollisionShapeIndices=[-1] * n, linkVisualShapeIndices=[vis_link] * n,
        linkPositions=positions, linkOrientations=[[0, 0, 0, 1]] * n,
        linkInertialFramePositions=inertial_pos, linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
        linkParentIndices=parent_idx, linkJointTypes=types, linkJointAxis=axes,
        useMaximalCoordinates=0)
    # Without collision shapes Bullet sets zero inertia: give every link its computed one. In its
    # own changeDynamics call: pybullet 3.2.7 ignores localInertiaDiagonal passed together with
    # linearDamping, angularDamping or maxJointVelocity (found by pliobot_sim/lifted_leg.py).
    client.changeDynamics(body_id, -1, localInertiaDiagonal=np.diag(base_inertia).tolist())
    client.changeDynamics(body_id, -1, linearDamping=0.0, angularDamping=0.0)
    for i in range(n):
        client.changeDynamics(body_id, i, localInertiaDiagonal=inertias[i])
        client.changeDynamics(body_id, i, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              maxJointVelocity=1e4)
    constraints = []
    closures = ((LINK_EF, "F", CRANK1, "F"), (LINK_GH, "H", CRANK2, "H"), (COUPLER, "P", LOWER_LEG, "P"))
    for leg in range(n_legs if close_loops else 0):
        for a, pa, b, pbn in closures:
            ia, ib = leg * LINKS_PER_LEG + a, leg * LINKS_PER_LEG + b
            # createConstraint frames are relative to each link's centre of mass.
            fa = leg_to_body(layout.points[pa] - layout.link_com_leg[a])
            fb = leg_to_body(layout.points[pbn] - layout.link_com_leg[b])
            cid = client.createConstraint(body_id, ia, body_id, ib, pb.JOINT_POINT2POINT, [0, 0, 0],
                                          fa.tolist(), fb.tolist())
            client.changeConstraint(cid, maxForce=constraint_max_force_n, erp=constraint_erp)
            constraints.append(cid)
    index = {k: [leg * n_per_leg + links.index(k) for leg in range(n_legs)] for k in links}
    index.setdefault(LOWER_LEG, [])
    sliders = [j for pair in zip(index[SLIDER1], index[SLIDER2]) for j in pair] if leg_model == "full" else []
    revolutes = sorted(j for k in links if k not in (SLIDER1, SLIDER2) for j in index[k])
    k_all = np.kron(np.eye(n_legs), spring_matrix(hinge_stiffness))
    d_rel = leg_to_body(layout.points["D"] - layout.link_origin_leg[LOWER_LEG])
    corners = np.broadcast_to(d_rel + foot_corners_leg, (n_legs, 4, 3)).copy()
    total = base_mass + float(np.sum(masses))
    return RobotHandles(body_id, layout, leg_model, mounts, total, base_mass, np.diag(base_inertia).copy(),
                        float(base_inertia[0, 2]), -base_com, links, list(range(n)), sliders, revolutes,
                        index[LOWER_LEG], constraints, hinge_stiffness, k_all, corners, d_rel)


def reduced_coordinates(kinematics, p1, p2) -> np.ndarray:
    """(..., 2) joint angles of the reduced leg (crank OA1 at O, lower leg at A1) at actuators (p1, p2).

    Parallelogram: the lower leg A1D is parallel to OA2, so its angle relative to the crank is
    (theta2 - theta2_0) - (theta1 - theta1_0); both from the neutral (unstressed) pose.
    """
    g = kinematics.geometry
    th = kinematics.crank_angles_from_actuators(p1, p2)
    c1 = th[..., 0] - g.crank1_neutral_angle_rad
    return np.stack([c1, th[..., 1] - g.crank2_neutral_angle_rad - c1], axis=-1)


def _angle(v: np.ndarray) -> np.ndarray:
    return np.arctan2(v[..., 1], v[..., 0])


def leg_tree_coordinates(kinematics, p1, p2, layout: LegLayout) -> np.ndarray:
    """Tree joint coordinates (..., 8), LEG_LINKS order, of the closed chain at actuators (p1, p2).

    Exact closed-chain kinematics (pliobot_sim.model.kinematics): sliders = p, every revolute the
    change of its link's absolute angle minus its parent's, from the neutral (unstressed) pose.
    """
    p1, p2 = np.broadcast_arrays(np.asarray(p1, float), np.asarray(p2, float))
    return tree_coordinates_from_points(kinematics.joint_positions(p1, p2), p1, p2, layout)


def tree_coordinates_from_points(pts: dict, p1, p2, layout: LegLayout) -> np.ndarray:
    """leg_tree_coordinates from joint_positions(p1, p2) already computed."""
    n = layout.points

    def turn(a, b):  # absolute angle change of the segment a->b since the neutral pose
        d = _angle(pts[b] - pts[a]) - _angle(n[b] - n[a])
        return (d + np.pi) % (2 * np.pi) - np.pi
    c1, c2 = turn("O", "A1"), turn("O", "A2")
    ef, gh = turn("E", "F"), turn("G", "H")
    lower, coupler = turn("A1", "D"), turn("A2", "P")
    return np.stack([p1, ef, p2, gh, c1, lower - c1, c2, coupler - c2], axis=-1)


LEG_POINTS = ("O", "A1", "A2", "P", "D", "E", "F", "G", "H")


def leg_point_masses(layout: LegLayout, masses: LinkMassParams) -> np.ndarray:
    """(9,) masses at LEG_POINTS equivalent to the leg's moving parts for translation and gravity.

    Each uniform rod of a link puts half its mass at each end (same centre of mass), the actuator
    tips carry the piezo effective mass at E and G, the optional foot mass sits at D. Used by the
    reduced model for the legs' inertial reaction on the body and the actuator forces.
    """
    rho = masses.kg_per_m
    w = dict.fromkeys(LEG_POINTS, 0.0)
    rods = (("O", "A1"), ("O", "F"), ("O", "A2"), ("O", "H"), ("A1", "D"), ("A2", "P"), ("E", "F"), ("G", "H"))
    for a, b in rods:
        m = rho * float(np.linalg.norm(layout.points[b] - layout.points[a]))
        w[a] += m / 2
        w[b] += m / 2
    w["E"] += float(layout.link_mass_kg[SLIDER1])
    w["G"] += float(layout.link_mass_kg[SLIDER2])
    w["D"] += masses.foot_mass_kg
    return np.array([w[k] for k in LEG_POINTS])
