"""The body's mass properties (pliobot_sim.model.body): the centre of mass over the feet's centre,
where the paper puts it (G, Section 2.2.5), and the bimorphs' mass from the piezo's own model."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pliobot_sim.config import SimConfig
from pliobot_sim.model import piezo
from pliobot_sim.model.body import (
    SLIDER1,
    SLIDER2,
    base_mass_properties,
    feet_centre_m,
    leg_layout,
    leg_mounts_m,
    leg_to_body,
)

TOLERANCE_M = 0.05e-3
"""The paper's G: the centre of mass over the feet's centre within 0.05 mm, fore-aft and
sideways."""


@pytest.fixture(scope="module")
def robot():
    c = SimConfig.from_config()
    layout = leg_layout(c.kinematics, c.leg_dynamics, piezo.mass_kg(c.piezo))
    return c, layout


def _properties(body, layout):
    return base_mass_properties(body, layout, leg_mounts_m(body))


def test_the_centre_of_mass_is_over_the_feet_centre(robot):
    c, layout = robot
    _, com, _ = _properties(c.body, layout)
    offset = com[:2] - feet_centre_m(c.body, layout)[:2]
    assert np.all(np.abs(offset) <= TOLERANCE_M), offset
    # and the feet stand symmetric about it: W/2 = 8 mm fore and aft, L/2 = 7 mm aside
    feet = leg_mounts_m(c.body) + leg_to_body(layout.points["D"])
    np.testing.assert_allclose(np.abs(feet[:, :2] - com[:2]), [[8e-3, 7e-3]] * 4, atol=TOLERANCE_M)


def test_the_mounts_are_where_the_mass_balance_puts_them(robot):
    """Independently of base_mass_properties: the legs (mass m_leg each, centre of mass at x_l
    from its hinge O, foot at x_D from O) and the frame with the bimorphs' fixed part (the rest
    of the mass M, centred on the frame) balance over the feet when the feet's centre sits at
    c = 4 m_leg (x_l - x_D) / (M - 4 m_leg) ahead of the frame's centre."""
    c, layout = robot
    m_leg = float(layout.link_mass_kg.sum())
    x_l = float(layout.link_mass_kg @ layout.link_com_leg[:, 0]) / m_leg
    x_d = float(layout.points["D"][0])
    total, _, _ = _properties(c.body, layout)
    centre = 4 * m_leg * (x_l - x_d) / (total - 4 * m_leg)
    assert feet_centre_m(c.body, layout)[0] == pytest.approx(centre, abs=TOLERANCE_M)
    assert centre > 1e-3  # the legs' mass at their hinges, 6 mm ahead of their feet


def test_the_legs_mounted_symmetric_about_the_frame_would_miss_g(robot):
    """The body this replaces: feet symmetric about the frame's centre put the centre of mass
    (1.29 mm) ahead of the feet's centre, far outside the paper's G."""
    c, layout = robot
    shift = feet_centre_m(c.body, layout)[0]
    body = dataclasses.replace(
        c.body,
        leg_mount_front_x_m=c.body.leg_mount_front_x_m - shift,
        leg_mount_rear_x_m=c.body.leg_mount_rear_x_m - shift,
    )
    _, com, _ = _properties(body, layout)
    assert feet_centre_m(body, layout)[0] == pytest.approx(0.0, abs=1e-15)
    assert com[0] > 20 * TOLERANCE_M


def test_the_mass_is_the_parts_with_the_bimorphs_from_the_piezo_model(robot):
    """Total = frame plate + eight bimorphs (piezo.mass_kg of config/piezo.yaml, Table 4's 108 mg)
    + the four legs' links; the sliders carry the piezo's moving share, counted once."""
    c, layout = robot
    total, _, _ = _properties(c.body, layout)
    bimorph = piezo.mass_kg(c.piezo)
    assert bimorph == layout.piezo_mass_kg
    links = float(
        layout.link_mass_kg.sum() - layout.link_mass_kg[SLIDER1] - layout.link_mass_kg[SLIDER2]
    )
    b = c.body
    frame = b.frame_length_m * b.frame_width_m * b.frame_thickness_m * b.frame_density_kg_per_m3
    assert total == pytest.approx(frame + 8 * bimorph + 4 * links, rel=1e-12)
    assert bimorph == pytest.approx(108e-6, rel=1e-12)
