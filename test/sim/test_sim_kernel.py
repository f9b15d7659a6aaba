"""The compiled kernels (pliobot_sim/legs/_contact_kernel.py: the compliant legs' sub-step contact;
_motion_kernels.py: the legs' prescribed motion and their actuator forces) against their
pure-Python oracle (reference_legs.py).

Tolerance: none. The kernel is the oracle's operations in the oracle's order, compiled IEEE-strict
(no fastmath: no reassociation, no FMA contraction) against the same libm, with CPython's own
math.hypot algorithm (`py_hypot`), so every state agrees to the last bit; a last-bit difference
would not stay at 1e-16 either, since the rocking gait is chaotic (docs/model.md) and amplifies
it over a few hundred ticks, so exact equality is the check that can be made.
"""

import math

import numpy as np
import pytest
from kinematics_oracle import NumpyLegKinematics
from reference_legs import NumpyRigidLegs, ReferenceCompliantLegs, ReferenceRigidLegs

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for
from pliobot_control.lab.open_loop import open_loop
from pliobot_sim.config import SimConfig
from pliobot_sim.legs import _contact_kernel
from pliobot_sim.legs.compliant import CompliantLegs
from pliobot_sim.legs.rigid import RigidLegs
from pliobot_sim.model.body import LEG_POINTS
from pliobot_sim.simulator import Simulator

FIELDS = (
    "position_m",
    "orientation_xyzw",
    "linear_velocity_m_per_s",
    "angular_velocity_rad_s",
    "actuator_force_n",
    "foot_position_m",
    "foot_normal_force_n",
    "foot_tangential_force_n",
    "max_penetration_m",
)


def _states(leg_model, walking, ticks=300, **overrides):
    """Every tick's state, open-loop trot at S = 1 mm (walking) or the neutral stance."""
    sim = Simulator(SimConfig.from_config(**overrides), leg_model=leg_model)
    st = sim.reset()
    assert type(sim.legs) is leg_model
    ctl = controller_for(ControllerConfig.from_config(gait="trot"), sim.config)
    ctl.reset(st.time_s, st.actuator_position_m)
    out = []
    for _ in range(ticks):
        rates = (
            ctl.update_open_loop(st.time_s, 1e-3, 1e-3, st.actuator_position_m)
            if walking
            else np.zeros(8)
        )
        st = sim.step(rates)
        out.append(
            np.concatenate([np.ravel(getattr(st, f)) for f in FIELDS] + [[sim.actuator_work_j]])
        )
    internal = (sim.legs.sole_rise_m.copy(), getattr(sim.legs, "newton_iterations_max", None))
    sim.close()
    return np.array(out), internal


@pytest.mark.parametrize("walking", [False, True], ids=["standing", "trot"])
def test_compliant_kernels_are_bit_identical(walking):
    ref, ref_internal = _states(ReferenceCompliantLegs, walking)
    fast, fast_internal = _states(CompliantLegs, walking)
    assert np.all(np.isfinite(ref))
    np.testing.assert_array_equal(fast, ref)
    np.testing.assert_array_equal(fast_internal[0], ref_internal[0])
    assert fast_internal[1] == ref_internal[1]


def test_rigid_legs_motion_kernels_are_bit_identical():
    """The rigid legs move by the same kernels (advance, actuator_forces); their contact is their
    own kernel in both runs."""
    ref, _ = _states(ReferenceRigidLegs, True, leg_compliance="rigid")
    fast, _ = _states(RigidLegs, True, leg_compliance="rigid")
    assert np.all(np.isfinite(ref))
    np.testing.assert_array_equal(fast, ref)


RIGID_TOLERANCE = {
    "position_m": 1e-12,
    "orientation_xyzw": 1e-10,
    "linear_velocity_m_per_s": 1e-9,
    "angular_velocity_rad_s": 1e-7,
    "actuator_force_n": 1e-9,
    "foot_normal_force_n": 1e-9,
    "foot_tangential_force_n": 1e-9,
    "max_penetration_m": 1e-12,
}
"""How far the rigid legs' kernel may be from their numpy form, over the whole open-loop trot
below (a periodic gait: rounding differences stay at rounding). Measured: the position
within 8e-16 m, the forces within 1e-12 N after 0.3 s."""


def test_rigid_kernel_equals_its_numpy_form_to_rounding():
    """legs/_rigid_kernel.substep_rigid against NumpyRigidLegs (the numpy contact it replaced,
    whose matmuls and 4 x 4 solve the BLAS and LAPACK sum in their own order): open-loop trot at
    S = 1 mm, every tick within RIGID_TOLERANCE; and the two pace's first 60 ticks (to its first
    landings), after which the pace is chaotic and the two part like any two close starts."""
    fields = tuple(RIGID_TOLERANCE)
    for gait, ticks in (("trot", 400), ("pace", 60)):
        runs = []
        for leg_model in (NumpyRigidLegs, RigidLegs):
            sim = Simulator(SimConfig.from_config(leg_compliance="rigid"), leg_model=leg_model)
            st = sim.reset()
            ctl = controller_for(ControllerConfig.from_config(gait=gait), sim.config)
            ctl.reset(st.time_s, st.actuator_position_m)
            states = []
            for _ in range(ticks):
                st = sim.step(ctl.update_open_loop(st.time_s, 1e-3, 1e-3, st.actuator_position_m))
                states.append(st)
            runs.append(states)
            sim.close()
        assert (
            max(float(np.max(s.foot_normal_force_n)) for s in runs[1]) > 1e-3
        )  # it walked on its feet
        for a, b in zip(*runs):
            for name in fields:
                np.testing.assert_allclose(
                    getattr(b, name),
                    getattr(a, name),
                    rtol=0.0,
                    atol=RIGID_TOLERANCE[name],
                    err_msg=f"{gait} {name}, tick {a.tick}",
                )


def test_compliant_kernels_bit_identical_through_a_tip_over():
    """Pace at S = 2 mm on undamped legs (leg_damping_ratio 0) rolls the robot onto its back
    within 0.3 s: landings, lift-offs, sliding feet and the frame plate's corners on the ground
    all go through the kernel."""
    hs = []
    for leg_model in (ReferenceCompliantLegs, CompliantLegs):
        sim = Simulator(SimConfig.from_config(leg_damping_ratio=0.0), leg_model=leg_model)
        h = open_loop(sim, 2e-3, 2e-3, 0.4, gait="pace")
        hs.append(np.column_stack([h["pos"][1:], h["roll"], h["pitch"], h["pen"]]))
        sim.close()
    assert np.degrees(np.abs(hs[0][:, 3]).max()) > 90.0  # it did tip over onto its frame
    np.testing.assert_array_equal(hs[1], hs[0])


def test_py_hypot_is_cpythons_hypot():
    rng = np.random.default_rng(7)
    a = rng.normal(size=20000) * 10.0 ** rng.uniform(-12, 2, 20000)
    b = rng.normal(size=20000) * 10.0 ** rng.uniform(-12, 2, 20000)
    a[:50] *= 1e-300  # subnormal results
    pairs = list(zip(a.tolist(), b.tolist())) + [
        (0.0, 0.0),
        (-3.0, 4.0),
        (math.inf, math.nan),
        (math.nan, 1.0),
    ]
    for x, y in pairs:
        got, want = _contact_kernel.py_hypot(x, y), math.hypot(x, y)
        assert got == want or (math.isnan(got) and math.isnan(want)), (x, y, got, want)


def test_kernel_leg_poses_are_the_kinematics():
    """The kernel's legs at a tick's end are the joint positions of an independent numpy
    implementation of the same closed forms (test/kinematics_oracle.py), to rounding, and the
    model's (pliobot_sim.model._leg_kernels.leg_pose, which both run) to the last bit."""
    sim = Simulator()
    sim.reset()
    p = np.array([40e-6, -30e-6, -20e-6, 50e-6, 10e-6, 0.0, -60e-6, 25e-6])
    sim.ramp_to(p, 0.01)
    kin, motion = sim.config.kinematics, sim.legs.motion
    joints = NumpyLegKinematics(kin).joint_positions(p[0::2], p[1::2])  # each (4, 2), leg frame
    body = motion.points[1].reshape(9, 4, 3) - sim.robot.mounts_m  # LEG_POINTS order
    model = kin.joint_positions(p[0::2], p[1::2])  # the same kernel
    for k, name in enumerate(LEG_POINTS):
        np.testing.assert_allclose(
            body[k][:, [0, 2]], joints[name], rtol=0, atol=1e-15, err_msg=name
        )
        assert motion._pts[:, k].tobytes() == model[name].tobytes(), name
    sim.close()
