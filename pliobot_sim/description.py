"""The robot description: a URDF of PLioBot generated from the one model the simulator runs.

    urdf = robot_description(SimConfig.from_config())   # the text, for /robot_description or a file
    python -m pliobot_sim.description > pliobot.urdf

Everything comes from config/ through the model (pliobot_sim.model.body, kinematics, frames), so
the URDF cannot disagree with the simulated robot: its links' masses sum to the simulated body's
(Simulator.total_mass_kg) and, at the neutral pose, their centre of mass is base_link's origin,
the simulated body's centre of mass (docs/design.md section 3; test/sim/test_description.py).

- `base_link`: the frame plate and the fixed part of the eight bimorphs, i.e. what the simulated
  body holds beyond the legs' links (model.body.base_mass_properties minus the links, so the two
  cannot drift apart); visuals: the frame plate and the eight bimorphs (12 x 3 x 0.6 mm,
  config/piezo.yaml), each ending at its actuator tip E or G. The model is planar: a leg's two
  bimorphs are drawn side by side inboard of the leg's plane, four abreast across the frame
  (config/body.yaml), a placement the physics does not use.
- each leg (frames and names: pliobot_sim.model.frames): a fixed `legN_mount` at the crank hinge O,
  then the eight links of model.body.LEG_LINKS as a tree, with their masses, centres of mass and
  inertias from model.body.leg_layout (thin planar links: only the moment about the hinge axis,
  as the simulator has them; the sliders carry the piezo's effective tip mass as a point mass).
  The sliders are prismatic joints named as the actuators (`leg1_p1` ...), limited to the free
  stroke, the piezo's blocked force and the simulator's rate saturation; the hinges are revolute
  joints about the leg's z (`legN_hinge_O1` ...), limited to the range the stroke reaches. The
  loops closed at F, H and P are noted in comments naming each point in both links' frames: a
  URDF is a tree, so a tool that moves the joints must solve them (frames.RobotFrames does).
- `legN_foot`: fixed on the lower leg at the sole centre D, base_link's axes at the neutral pose;
  visual: the sole (config/contact.yaml's foot pad).

The inertias are the simulator's (zero moments about in-plane axes): a physics engine loading this
file needs a floor of its own. Visual only, no collision geometry: contact is the paper's law on
the sole corners, not a mesh (docs/model.md section 5). No ROS and no pybullet here.
"""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET

import numpy as np

from pliobot_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, LEG_COUNT
from pliobot_sim.config import SimConfig
from pliobot_sim.model import piezo as piezo_model
from pliobot_sim.model.body import (
    LINKS_PER_LEG,
    LOWER_LEG,
    leg_layout,
    leg_to_body,
    leg_tree_coordinates,
)
from pliobot_sim.model.frames import (
    BODY_TO_LEG_XYZW,
    LINK_PARENTS,
    LINK_SEGMENTS,
    LOOP_CLOSURES,
    SLIDERS,
    RobotFrames,
    foot_frame,
    joint_name,
    link_frame,
    mount_frame,
)

ROBOT_NAME = "pliobot"

MATERIALS = {
    "frame": (0.25, 0.25, 0.28, 1.0),
    "piezo": (0.85, 0.55, 0.2, 1.0),
    "link": (0.75, 0.78, 0.82, 1.0),
    "tip": (0.85, 0.55, 0.2, 1.0),
    "foot": (0.1, 0.1, 0.1, 1.0),
}

JOINT_RANGE_SAMPLES = 21
"""Samples of each actuator's stroke over which a hinge's range is taken (a grid of both)."""


def robot_frames(config: SimConfig | None = None) -> RobotFrames:
    """The TF frames of the robot `config` describes (default: config/'s),
    as the simulator builds it."""
    c = config if config is not None else SimConfig.from_config()
    return RobotFrames(
        c.body, c.kinematics, leg_layout(c.kinematics, c.leg_dynamics, piezo_model.mass_kg(c.piezo))
    )


def _f(value) -> str:
    return repr(float(value))


def _vec(values) -> str:
    return " ".join(_f(v) for v in values)


def _rpy_of_xyzw(q) -> tuple[float, float, float]:
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _origin(parent: ET.Element, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(xyz), rpy=_vec(rpy))


def _inertial(link: ET.Element, mass: float, com, inertia: np.ndarray) -> None:
    el = ET.SubElement(link, "inertial")
    _origin(el, com)
    ET.SubElement(el, "mass", value=_f(mass))
    ET.SubElement(
        el,
        "inertia",
        ixx=_f(inertia[0, 0]),
        ixy=_f(inertia[0, 1]),
        ixz=_f(inertia[0, 2]),
        iyy=_f(inertia[1, 1]),
        iyz=_f(inertia[1, 2]),
        izz=_f(inertia[2, 2]),
    )


def _box(
    link: ET.Element, name: str, size, xyz, rpy=(0.0, 0.0, 0.0), material: str = "link"
) -> None:
    visual = ET.SubElement(link, "visual", name=name)
    _origin(visual, xyz, rpy)
    ET.SubElement(ET.SubElement(visual, "geometry"), "box", size=_vec(size))
    ET.SubElement(visual, "material", name=material)


def _parallel_axis(mass: float, r: np.ndarray) -> np.ndarray:
    return mass * (float(r @ r) * np.eye(3) - np.outer(r, r))


def _joint_ranges(frames: RobotFrames, stroke_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(8,) lowest and highest tree coordinate over the actuators' strokes
    (the same for every leg)."""
    s = np.linspace(-stroke_m, stroke_m, JOINT_RANGE_SAMPLES)
    p1, p2 = np.meshgrid(s, s)
    q = leg_tree_coordinates(frames.kinematics, p1.ravel(), p2.ravel(), frames.layout)
    return q.min(axis=0), q.max(axis=0)


def _base_part(frames: RobotFrames) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass (base_link) and inertia about it of the simulated body minus the legs'
    links."""
    layout = frames.layout
    mass = frames.total_mass_kg
    moment = np.zeros(3)  # first moment about base_link's origin (the whole body's: zero)
    inertia = frames.base_inertia_kg_m2.copy()  # the whole body's, about its centre of mass
    for leg in range(LEG_COUNT):
        for k in range(LINKS_PER_LEG):
            m = float(layout.link_mass_kg[k])
            c = frames.mounts_m[leg] + leg_to_body(layout.link_com_leg[k])
            mass -= m
            moment -= m * c
            inertia -= np.diag([0.0, float(layout.link_inertia[k]), 0.0]) + _parallel_axis(m, c)
    com = moment / mass
    return mass, com, inertia - _parallel_axis(mass, com)


def robot_description(config: SimConfig | None = None) -> str:
    """The URDF text of the robot `config` describes (default: the configuration in config/)."""
    c = config if config is not None else SimConfig.from_config()
    frames = robot_frames(c)
    layout = frames.layout
    pts = layout.points
    stroke = piezo_model.free_stroke_m(c.piezo)
    low, high = _joint_ranges(frames, stroke)

    robot = ET.Element("robot", name=ROBOT_NAME)
    robot.append(
        ET.Comment(
            " Generated by pliobot_sim.description from config/ "
            "(python -m pliobot_sim.description). SI units; "
            "base_link's origin is the simulated body's centre of mass, REP 103 axes "
            "(docs/design.md section 3). "
        )
    )
    for name, rgba in MATERIALS.items():
        ET.SubElement(ET.SubElement(robot, "material", name=name), "color", rgba=_vec(rgba))

    base = ET.SubElement(robot, "link", name=BASE_FRAME)
    mass, com, inertia = _base_part(frames)
    _inertial(base, mass, com, inertia)
    b = c.body
    _box(
        base,
        "frame",
        (b.frame_length_m, b.frame_width_m, b.frame_thickness_m),
        frames.frame_centre_m,
        material="frame",
    )
    pz = c.piezo
    width = 0.5 * (pz.root_width_m + pz.tip_width_m)
    for leg in range(1, LEG_COUNT + 1):
        mount = frames.mounts_m[leg - 1]
        side = math.copysign(1.0, mount[1])
        for j, tip_point in enumerate(("E", "G")):
            tip = mount + leg_to_body(pts[tip_point])
            centre = (tip[0] - pz.length_m / 2, mount[1] - side * (j + 0.5) * width, tip[2])
            _box(
                base,
                ACTUATOR_NAMES[2 * (leg - 1) + j],
                (pz.length_m, width, pz.thickness_m),
                centre,
                material="piezo",
            )

    ld = c.leg_dynamics
    zero = np.zeros((3, 3))
    for leg in range(1, LEG_COUNT + 1):
        ET.SubElement(robot, "link", name=mount_frame(leg))
        joint = ET.SubElement(robot, "joint", name=f"leg{leg}_mount", type="fixed")
        _origin(joint, frames.mounts_m[leg - 1], (math.pi / 2, 0.0, 0.0))
        ET.SubElement(joint, "parent", link=BASE_FRAME)
        ET.SubElement(joint, "child", link=mount_frame(leg))
        for k in range(LINKS_PER_LEG):
            origin = layout.link_origin_leg[k]
            link = ET.SubElement(robot, "link", name=link_frame(leg, k))
            own = zero.copy()
            own[2, 2] = float(layout.link_inertia[k])  # about the hinge axis, leg z
            _inertial(
                link, float(layout.link_mass_kg[k]), (*(layout.link_com_leg[k] - origin), 0.0), own
            )
            if k in SLIDERS:
                size = (ld.link_width_m,) * 3
                _box(link, "tip", size, (0.0, 0.0, 0.0), material="tip")
            for a, e in LINK_SEGMENTS.get(k, ()):
                d = pts[e] - pts[a]
                mid = 0.5 * (pts[a] + pts[e]) - origin
                _box(
                    link,
                    f"{a}{e}",
                    (float(np.hypot(*d)), ld.link_width_m, ld.link_thickness_m),
                    (mid[0], mid[1], 0.0),
                    (0.0, 0.0, math.atan2(d[1], d[0])),
                )
            parent = LINK_PARENTS[k]
            kind = "prismatic" if k in SLIDERS else "revolute"
            joint = ET.SubElement(robot, "joint", name=joint_name(leg, k), type=kind)
            _origin(joint, (*frames.joint_origin_m[k], 0.0))
            ET.SubElement(
                joint,
                "parent",
                link=mount_frame(leg) if parent is None else link_frame(leg, parent),
            )
            ET.SubElement(joint, "child", link=link_frame(leg, k))
            if k in SLIDERS:
                ET.SubElement(joint, "axis", xyz=_vec((*frames.slider_axes[SLIDERS.index(k)], 0.0)))
                ET.SubElement(
                    joint,
                    "limit",
                    lower=_f(-stroke),
                    upper=_f(stroke),
                    effort=_f(piezo_model.blocked_force_n(pz)),
                    velocity=_f(c.sim.rate_saturation_m_per_s),
                )
            else:
                ET.SubElement(joint, "axis", xyz="0 0 1")
                # A passive flexure hinge: no effort or speed of its own (URDF requires the
                # attributes).
                ET.SubElement(
                    joint, "limit", lower=_f(low[k]), upper=_f(high[k]), effort="0", velocity="0"
                )
        for a, point, other in LOOP_CLOSURES:
            on_a = pts[point] - layout.link_origin_leg[a]
            on_other = pts[point] - layout.link_origin_leg[other]
            robot.append(
                ET.Comment(
                    f" loop closure: {link_frame(leg, a)} at "
                    f'xyz="{_vec((*on_a, 0.0))}" coincides with '
                    f'{link_frame(leg, other)} at xyz="{_vec((*on_other, 0.0))}" (hinge {point}) '
                )
            )
        foot = ET.SubElement(robot, "link", name=foot_frame(leg))
        _box(
            foot,
            "sole",
            (c.contact.foot_length_m, c.contact.foot_width_m, ld.link_thickness_m),
            (0.0, 0.0, 0.0),
            material="foot",
        )
        joint = ET.SubElement(robot, "joint", name=f"{foot_frame(leg)}_joint", type="fixed")
        _origin(joint, (*frames.foot_offset_m, 0.0), _rpy_of_xyzw(BODY_TO_LEG_XYZW))
        ET.SubElement(joint, "parent", link=link_frame(leg, LOWER_LEG))
        ET.SubElement(joint, "child", link=foot_frame(leg))
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def scene_dimensions(config: SimConfig | None = None) -> dict:
    """The plain numbers a 3D scene of the robot needs (pliobot_msgs_py.ros.scene.SceneGeometry's
    fields): the frame plate's size and centre in base_link, the sole's size, the links' width, and
    the force arrows' scale, chosen so that the robot's whole weight draws as long as the frame."""
    c = config if config is not None else SimConfig.from_config()
    frames = robot_frames(c)
    b, ld = c.body, c.leg_dynamics
    weight_n = frames.total_mass_kg * ld.gravity_m_per_s2
    return {
        "frame_size_m": (b.frame_length_m, b.frame_width_m, b.frame_thickness_m),
        "frame_centre_m": tuple(float(v) for v in frames.frame_centre_m),
        "foot_size_m": (c.contact.foot_length_m, c.contact.foot_width_m, ld.link_thickness_m),
        "link_width_m": ld.link_width_m,
        "force_scale_m_per_n": b.frame_length_m / weight_n,
    }


def main() -> int:
    sys.stdout.write(robot_description())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
