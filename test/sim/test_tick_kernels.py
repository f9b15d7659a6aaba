"""The simulator's compiled tick (pliobot_sim/_tick_kernels.py, the leg models' sub-step loops)
against its Python form (reference_sim.ReferenceSimulator), over whole runs of both leg models.

Every state is equal to the last bit, with one exception: the sole centres in the world. The
Python form turned them by numpy's matmul, which hands (4, 3) @ (3, 3) to the BLAS, whose kernel
(chosen by CPU) sums the three products in its own order, with FMA where the CPU has it; the kernel
sums them left to right, as written, the same on every CPU. The two differ by at most an ulp of
the coordinates (~1e-17 m here), so they are compared to 1e-15 m. Nothing downstream in the
tick reads them (they are reported, not integrated), so the trajectory stays bit-identical,
through the pace's tip-over too.
"""

import numpy as np
import pytest
from reference_sim import ReferenceSimulator

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for
from pliobot_sim._bullet_rotation import rotation
from pliobot_sim.bullet import pb
from pliobot_sim.config import SimConfig
from pliobot_sim.simulator import SimDivergedError, Simulator

EXACT = (
    "position_m",
    "orientation_xyzw",
    "linear_velocity_m_per_s",
    "angular_velocity_rad_s",
    "yaw_rad",
    "actuator_position_m",
    "actuator_velocity_m_per_s",
    "actuator_force_n",
    "foot_normal_force_n",
    "foot_tangential_force_n",
    "max_penetration_m",
    "clamped_rate_count",
)
FOOT_POSITION_TOLERANCE_M = 1e-15
TICKS = 600


def _run(simulator, leg_compliance: str, gait: str, step_m: float):
    sim = simulator(SimConfig.from_config(leg_compliance=leg_compliance))
    st = sim.reset()
    ctl = controller_for(
        ControllerConfig.from_config(gait="trot" if gait == "clamped" else gait), sim.config
    )
    ctl.reset(st.time_s, st.actuator_position_m)
    states = [st]
    saturation = sim.config.sim.rate_saturation_m_per_s
    for k in range(TICKS):
        if gait == "clamped":  # into the stroke's ends and back
            rates = (
                np.where(np.arange(8) % 2 == 0, 0.02, -0.02)
                * saturation
                * (1 if (k // 40) % 2 else -1)
            )
        else:
            rates = ctl.update_open_loop(st.time_s, step_m, step_m, st.actuator_position_m)
        try:
            st = sim.step(rates)
        except SimDivergedError as error:  # both forms must stop at the same tick, alike
            states.append(str(error))
            break
        states.append(st)
    work = sim.actuator_work_j
    sim.close()
    return states, work


@pytest.mark.parametrize("leg_compliance", ["piezo", "rigid"])
@pytest.mark.parametrize("gait,step_m", [("trot", 1e-3), ("pace", 1e-3), ("clamped", 0.0)])
def test_compiled_tick_equals_its_python_form(leg_compliance, gait, step_m):
    fast, fast_work = _run(Simulator, leg_compliance, gait, step_m)
    ref, ref_work = _run(ReferenceSimulator, leg_compliance, gait, step_m)
    assert len(fast) == len(ref)
    if isinstance(fast[-1], str):
        assert fast.pop() == ref.pop()
        ref_work = fast_work = None
    for a, b in zip(fast, ref):
        for name in EXACT:
            np.testing.assert_array_equal(
                getattr(a, name), getattr(b, name), err_msg=f"{name}, tick {a.tick}"
            )
        np.testing.assert_allclose(
            a.foot_position_m,
            b.foot_position_m,
            rtol=0.0,
            atol=FOOT_POSITION_TOLERANCE_M,
            err_msg=f"tick {a.tick}",
        )
    assert fast_work == ref_work
    # the runs did something: the gaits moved the robot; the clamped run clamped
    if gait == "clamped":
        assert len(fast) == TICKS + 1 and fast[-1].clamped_rate_count > 100
    else:
        assert np.linalg.norm(fast[-1].position_m[:2] - fast[0].position_m[:2]) > 1e-4


def test_a_bad_rate_changes_nothing_and_is_named():
    sim = Simulator(SimConfig.from_config())
    sim.reset()
    before = sim.step(np.full(8, 1e-3))
    rates = np.full(8, 1e-3)
    rates[5] = np.nan
    with pytest.raises(ValueError, match=r"rate of actuator .* is nan \(must be finite\)"):
        sim.step(rates)
    with pytest.raises(ValueError, match=r"shape \(8,\).*got shape \(7,\)"):
        sim.step(np.zeros(7))
    after = sim.step(np.full(8, 1e-3))
    assert after.tick == before.tick + 1
    twin = Simulator(SimConfig.from_config())
    twin.reset()
    twin.step(np.full(8, 1e-3))
    np.testing.assert_array_equal(twin.step(np.full(8, 1e-3)).position_m, after.position_m)
    # a strided view of rates is read as its values (the compiled entry reads contiguous arrays)
    strided = np.zeros(16)
    strided[::2] = 1e-3
    np.testing.assert_array_equal(
        sim.step(strided[::2]).actuator_velocity_m_per_s,
        twin.step(np.full(8, 1e-3)).actuator_velocity_m_per_s,
    )


def test_bullets_rotation_is_pybullets_to_the_bit():
    """The kernels' rotation (pliobot_sim._bullet_rotation) against pybullet's
    getMatrixFromQuaternion: unit quaternions, ones off the unit sphere as Bullet's integrator
    leaves them, and the orientations of a walking run."""
    rng = np.random.default_rng(7)
    unit = rng.normal(size=(20000, 4))
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    off = unit * (1.0 + rng.normal(scale=1e-7, size=(20000, 1)))
    with Simulator(SimConfig.from_config()) as sim:
        sim.reset()
        walked = [
            sim.step(np.full(8, 2e-3) * (-1) ** (k // 25)).orientation_xyzw for k in range(200)
        ]
    for q in [*unit.tolist(), *off.tolist(), *(w.tolist() for w in walked)]:
        q = tuple(q)
        assert rotation(q) == pb.getMatrixFromQuaternion(q), q
