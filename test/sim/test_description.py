"""The robot description (pliobot_sim.description) against the robot the simulator builds.

The URDF is loaded with yourdfpy, a URDF parser independent of this project, whose forward
kinematics places every link; its masses, centre of mass and inertia are then compared with what
pybullet holds for the simulated body, and its legs with the closed-form kinematics.
Tolerances: the quantities are computed along different paths in double precision, so they agree
to rounding (1e-12 relative, or 1e-12 m on millimetre lengths), far below any modelling figure.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yourdfpy

from pliobot_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME
from pliobot_sim.config import SimConfig
from pliobot_sim.description import robot_description, robot_frames
from pliobot_sim.model.body import leg_to_body
from pliobot_sim.model.frames import foot_frame
from pliobot_sim.simulator import Simulator

LENGTH_TOL_M = 1e-12


@pytest.fixture(scope="module")
def text() -> str:
    return robot_description(SimConfig.from_config())


@pytest.fixture(scope="module")
def urdf(text, tmp_path_factory) -> yourdfpy.URDF:
    path = tmp_path_factory.mktemp("urdf") / "pliobot.urdf"
    path.write_text(text)
    model = yourdfpy.URDF.load(str(path), load_meshes=False, build_collision_scene_graph=False)
    assert model.validate()
    return model


@pytest.fixture(scope="module")
def sim():
    simulator = Simulator(SimConfig.from_config())
    simulator.reset()
    yield simulator
    simulator.close()


@pytest.fixture(scope="module")
def frames():
    return robot_frames(SimConfig.from_config())


def _mass_properties(urdf: yourdfpy.URDF):
    """Total mass, centre of mass and inertia about it, in base_link, at the URDF's current
    joints."""
    parts = []
    for name, link in urdf.link_map.items():
        if link.inertial is None:
            continue
        pose = urdf.get_transform(name, BASE_FRAME) @ link.inertial.origin
        rot = pose[:3, :3]
        parts.append((link.inertial.mass, pose[:3, 3], rot @ link.inertial.inertia @ rot.T))
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(
        i + m * (float((c - com) @ (c - com)) * np.eye(3) - np.outer(c - com, c - com))
        for m, c, i in parts
    )
    return mass, com, inertia


def test_masses_sum_to_the_simulated_body(urdf, sim):
    mass, _, _ = _mass_properties(urdf)
    bullet_mass = sim.client.getDynamicsInfo(sim.robot.body_id, -1)[0]
    print(
        f"URDF {mass * 1e3:.6f} g, simulator {sim.total_mass_kg * 1e3:.6f} g, "
        f"pybullet {bullet_mass * 1e3:.6f} g"
    )
    assert mass == pytest.approx(sim.total_mass_kg, rel=1e-12)
    assert mass == pytest.approx(bullet_mass, rel=1e-12)


def test_centre_of_mass_and_inertia_are_the_simulators(urdf, sim):
    urdf.update_cfg(
        np.zeros(len(urdf.actuated_joint_names))
    )  # the neutral pose: the simulator's lumping
    _, com_body, inertia = _mass_properties(urdf)
    pos, orn = sim.client.getBasePositionAndOrientation(sim.robot.body_id)
    rot = np.array(sim.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
    com_world = rot @ com_body + np.array(pos)
    print(f"URDF centre of mass in base_link {com_body} m; world {com_world}, pybullet base {pos}")
    assert np.allclose(com_world, pos, rtol=0.0, atol=LENGTH_TOL_M)
    diagonal = np.array(sim.client.getDynamicsInfo(sim.robot.body_id, -1)[2])
    scale = float(np.max(diagonal))
    assert np.allclose(np.diag(inertia), diagonal, rtol=1e-9, atol=0.0)
    assert inertia[0, 2] == pytest.approx(sim.robot.base_product_xz_kg_m2, abs=1e-12 * scale)
    assert abs(inertia[0, 1]) < 1e-12 * scale and abs(inertia[1, 2]) < 1e-12 * scale


def test_moving_joints_are_the_frames_and_the_actuators(urdf, frames):
    assert set(urdf.actuated_joint_names) == set(frames.joint_positions(np.zeros(8)))
    assert set(ACTUATOR_NAMES) <= set(urdf.actuated_joint_names)
    moving = {t.child for t in frames.transforms(np.zeros(3), (0, 0, 0, 1), np.zeros(8))}
    fixed = {t.child for t in frames.static_transforms()}
    assert set(urdf.link_map) == moving | fixed  # base_link is the child of world


def test_slider_limits_are_the_simulators_stroke(urdf, sim):
    for name in ACTUATOR_NAMES:
        limit = urdf.joint_map[name].limit
        assert (limit.lower, limit.upper) == (-sim.stroke_m, sim.stroke_m)


def _random_actuators(rng, stroke):
    return rng.uniform(-stroke, stroke, size=8)


def test_feet_follow_the_closed_form_kinematics(urdf, frames, sim):
    rng = np.random.default_rng(7)
    kin = frames.kinematics
    worst = 0.0
    for _ in range(5):
        p = _random_actuators(rng, sim.stroke_m)
        urdf.update_cfg(frames.joint_positions(p))
        for leg in range(1, 5):
            p1, p2 = p[2 * leg - 2], p[2 * leg - 1]
            expected = frames.mounts_m[leg - 1] + leg_to_body(kin.foot_from_actuators(p1, p2))
            pose = urdf.get_transform(foot_frame(leg), BASE_FRAME)
            worst = max(worst, float(np.max(np.abs(pose[:3, 3] - expected))))
            # the sole turns with the lower leg A1D, about the leg's z = the body's -y
            pts, neutral = kin.joint_positions(p1, p2), frames.layout.points
            turn = np.arctan2(*(pts["D"] - pts["A1"])[::-1]) - np.arctan2(
                *(neutral["D"] - neutral["A1"])[::-1]
            )
            c, s = np.cos(-turn), np.sin(-turn)
            assert np.allclose(pose[:3, :3], [[c, 0, s], [0, 1, 0], [-s, 0, c]], atol=1e-12)
    print(f"largest foot position difference {worst:.3g} m")
    assert worst < LENGTH_TOL_M


def test_loop_closures_noted_in_the_file_hold(text, urdf, frames, sim):
    tree = ET.fromstring(text, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    pattern = re.compile(
        r'loop closure: (\S+) at xyz="([^"]+)" coincides with (\S+) at xyz="([^"]+)" '
        r"\(hinge (\w+)\)"
    )
    closures = [
        pattern.search(el.text).groups()
        for el in tree.iter(ET.Comment)
        if el.text and "loop closure" in el.text
    ]
    assert len(closures) == 12  # F, H, P on each of four legs
    rng = np.random.default_rng(11)
    for _ in range(3):
        p = _random_actuators(rng, sim.stroke_m)
        urdf.update_cfg(frames.joint_positions(p))
        for link_a, xyz_a, link_b, xyz_b, point in closures:
            leg = int(link_a[3])
            a = urdf.get_transform(link_a, BASE_FRAME) @ np.array([*map(float, xyz_a.split()), 1.0])
            b = urdf.get_transform(link_b, BASE_FRAME) @ np.array([*map(float, xyz_b.split()), 1.0])
            pts = frames.kinematics.joint_positions(p[2 * leg - 2], p[2 * leg - 1])
            expected = frames.mounts_m[leg - 1] + leg_to_body(pts[point])
            assert np.allclose(a[:3], expected, atol=LENGTH_TOL_M), (link_a, point)
            assert np.allclose(b[:3], expected, atol=LENGTH_TOL_M), (link_b, point)
