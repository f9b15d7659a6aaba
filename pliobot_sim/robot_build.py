"""PLioBot as one pybullet rigid body, built from config/ (paper Section 3.1).

`build_robot(client, body, layout, hinge_stiffness, position, orientation)` creates the body the
simulator integrates: the frame, the fixed part of the eight bimorphs and every leg link lumped at
its neutral pose (pliobot_sim.model.body.base_mass_properties). Its frame origin is that body's
centre of mass, so pybullet's base pose (the base's inertial frame) is the body frame. The legs'
motion is not Bullet's: a leg model (pliobot_sim.legs) prescribes it and applies its reaction and
the ground's wrench. The body has no collision shape, so Bullet computes no contact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pliobot_sim.bullet import pb
from pliobot_sim.model.body import (
    BodyParams,
    LegLayout,
    base_mass_properties,
    frame_corners_m,
    leg_mounts_m,
)


@dataclass
class RobotHandles:
    """What the simulator and the leg models need after building: ids, geometry, mass properties."""

    body_id: int
    layout: LegLayout
    mounts_m: np.ndarray  # (4, 3) O of each leg in the body frame (origin: base centre of mass)
    total_mass_kg: float
    base_inertia_kg_m2: np.ndarray  # (3,) principal moments about the centre of mass (body axes)
    base_product_xz_kg_m2: float  # the product of inertia the diagonal drops (docs/model.md)
    frame_centre_m: np.ndarray  # (3,) the frame's geometric centre in the body frame
    frame_corners_m: np.ndarray  # (8, 3) the frame plate's corners in the body frame
    hinge_stiffness: np.ndarray  # (9,) N m/rad, model.body.HINGES order


def build_robot(
    client,
    body: BodyParams,
    layout: LegLayout,
    hinge_stiffness: np.ndarray,
    base_position,
    base_orientation_xyzw,
    visual: bool = False,
) -> RobotHandles:
    """Create the robot's body on `client` (a BulletClient) at the given pose (world, xyzw).

    The inertia is given by its diagonal in body axes; the product I_xz that the asymmetric
    front/rear leg mounts create is returned, not applied (pybullet takes a diagonal inertia in
    the base's inertial frame). `visual` adds a box for the GUI.
    """
    mounts_frame = leg_mounts_m(body)
    base_mass, base_com, base_inertia = base_mass_properties(body, layout, mounts_frame)
    vis_base = -1
    if visual:
        L, W, H = body.frame_length_m, body.frame_width_m, body.frame_thickness_m
        vis_base = client.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=[L / 2, W / 2, H / 2],
            rgbaColor=[0.2, 0.2, 0.2, 1],
            visualFramePosition=(-base_com).tolist(),
        )
    body_id = client.createMultiBody(
        baseMass=base_mass,
        baseCollisionShapeIndex=-1,
        baseVisualShapeIndex=vis_base,
        basePosition=list(base_position),
        baseOrientation=list(base_orientation_xyzw),
        useMaximalCoordinates=0,
    )
    # Without a collision shape Bullet sets zero inertia: give the computed one, in a call of its
    # own
    # (pybullet 3.2.7 ignores localInertiaDiagonal passed together with damping arguments).
    client.changeDynamics(body_id, -1, localInertiaDiagonal=np.diag(base_inertia).tolist())
    client.changeDynamics(body_id, -1, linearDamping=0.0, angularDamping=0.0)
    frame_centre = -base_com
    return RobotHandles(
        body_id,
        layout,
        mounts_frame - base_com,
        base_mass,
        np.diag(base_inertia).copy(),
        float(base_inertia[0, 2]),
        frame_centre,
        frame_corners_m(body, frame_centre),
        hinge_stiffness,
    )
