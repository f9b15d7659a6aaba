"""The simulator's fused tick (pliobot_sim/_tick_kernels.tick_start, tick_end) against the same
leg models run method by method, the records the kernels share, and the lazily viewed TickState.

A compiled leg model's tick runs as two compiled calls around its sub-steps; a subclass that
overrides a per-tick method runs through the LegModel interface instead (legs.base
CompiledContactLegs.fused_records). Both orders of the same operations must give the same
trajectory to the last bit, through clamping, both gaits and both leg models; a refused tick
must be refused alike.
"""

import dataclasses
import pickle

import numpy as np
import pytest
from numba import njit
from reference_legs import NumpyRigidLegs, ReferenceCompliantLegs, ReferenceRigidLegs

from pliobot_control.controller import ControllerConfig
from pliobot_control.lab.core_loop import controller_for
from pliobot_msgs_py.compiled import RecordScalar, entry_point, field, record
from pliobot_sim.config import SimConfig
from pliobot_sim.legs.compliant import CompliantLegs
from pliobot_sim.legs.rigid import RigidLegs
from pliobot_sim.simulator import SimState, Simulator, TickState

TICKS = 500


class CompliantMethodByMethod(CompliantLegs):
    """CompliantLegs with one per-tick method overridden (to itself): run through the interface."""

    def finish_tick(self) -> None:
        super().finish_tick()


class RigidMethodByMethod(RigidLegs):
    def finish_tick(self) -> None:
        super().finish_tick()


FIELDS = [f.name for f in dataclasses.fields(SimState)]


def _run(leg_model, leg_compliance: str, gait: str):
    sim = Simulator(SimConfig.from_config(leg_compliance=leg_compliance), leg_model=leg_model)
    st = sim.reset()
    ctl = controller_for(ControllerConfig.from_config(gait=gait), sim.config)
    ctl.reset(st.time_s, st.actuator_position_m)
    states = []
    for k in range(TICKS):
        rates = ctl.update_open_loop(st.time_s, 1e-3, 1e-3, st.actuator_position_m)
        if k % 97 == 0:  # now and then past the rate saturation: clamped
            rates = np.where(
                np.arange(8) == k % 8, 1.5 * sim.config.sim.rate_saturation_m_per_s, rates
            )
        st = sim.step(rates)
        states.append(st)
    fused = sim.tick_fused
    audit = (
        sim.actuator_work_j,
        getattr(sim.legs, "newton_iterations_max", None),
        sim.legs.max_penetration_m,
    )
    sim.close()
    return fused, states, audit


@pytest.mark.parametrize("gait", ["trot", "pace"])
@pytest.mark.parametrize(
    "leg_compliance,fast,slow",
    [("piezo", CompliantLegs, CompliantMethodByMethod), ("rigid", RigidLegs, RigidMethodByMethod)],
)
def test_the_fused_tick_equals_the_tick_method_by_method(leg_compliance, fast, slow, gait):
    fused, a, audit_a = _run(fast, leg_compliance, gait)
    unfused, b, audit_b = _run(slow, leg_compliance, gait)
    assert fused and not unfused
    for x, y in zip(a, b):
        for name in FIELDS:
            np.testing.assert_array_equal(
                getattr(x, name), getattr(y, name), err_msg=f"{name}, tick {x.tick}"
            )
    assert audit_a == audit_b
    assert (
        a[-1].clamped_rate_count > 0
        and np.linalg.norm(a[-1].position_m[:2] - a[0].position_m[:2]) > 1e-4
    )


def test_a_displacement_out_of_reach_is_refused_alike():
    """With a drive field far past the piezo's, the stroke lets an actuator past the linkage's
    reach: both paths refuse the same tick, naming the leg's actuators and the kinematics'
    reason."""
    config = SimConfig.from_config()
    config = dataclasses.replace(
        config,
        piezo=dataclasses.replace(
            config.piezo, max_field_v_per_m=config.piezo.max_field_v_per_m * 1000.0
        ),
    )
    refusals = []
    for leg_model in (CompliantLegs, CompliantMethodByMethod):
        sim = Simulator(config, leg_model=leg_model)
        sim.reset()
        rates = np.zeros(8)
        rates[5] = 0.04 * sim.config.sim.rate_saturation_m_per_s  # leg 3's P2 by 20 um a tick
        with pytest.raises(
            ValueError,
            match=r"^actuators leg3_p1, leg3_p2: actuator displacements \(P1, P2\) = "
            r"\(0\.0, 0\.000\d+\) m cannot be assembled",
        ) as refused:
            for _ in range(100000):
                sim.step(rates)
        refusals.append((sim.tick_fused, sim.tick, str(refused.value)))
        sim.close()
    (fused, tick, text), (unfused, tick_b, text_b) = refusals
    assert fused and not unfused
    assert tick > 0 and (tick, text) == (tick_b, text_b)


def test_a_tick_state_is_a_sim_state_of_its_own_buffer():
    sim = Simulator(SimConfig.from_config())
    sim.reset()
    first = sim.step(np.full(8, 1e-3))
    second = sim.step(np.full(8, -1e-3))
    assert isinstance(second, TickState) and isinstance(second, SimState)
    eager = SimState(**{name: getattr(second, name) for name in FIELDS})
    for name in FIELDS:
        value = getattr(second, name)
        np.testing.assert_array_equal(value, getattr(eager, name))
        assert value is getattr(second, name)  # a view is made once
        if isinstance(value, np.ndarray):
            assert value.dtype == np.float64
            assert not np.shares_memory(value, first.position_m)  # each tick its own buffer
    assert second.foot_position_m.shape == (4, 3) and second.foot_tangential_force_n.shape == (4, 2)
    assert type(second.yaw_rad) is float and type(second.max_penetration_m) is float
    np.testing.assert_array_equal(
        second.actuator_velocity_m_per_s, np.full(8, -1e-3)
    )  # not the first's rates
    again = pickle.loads(pickle.dumps(second))
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(again, name), getattr(second, name))
    assert repr(second).startswith("TickState(time_s=")
    moved = dataclasses.replace(second, time_s=9.0)
    assert moved.time_s == 9.0 and moved.tick == second.tick
    for name in FIELDS[1:]:
        np.testing.assert_array_equal(getattr(moved, name), getattr(second, name))
    with pytest.raises(AttributeError, match="no attribute 'no_such_field'"):
        _ = second.no_such_field
    sim.close()


@njit(cache=False)
def _bump(rec, by):
    r = rec[0]
    for j in range(r.values.shape[0]):
        r.values[j] += by
    r.count += 1
    r.flags[1, 0] = True
    return r.values[0]


def test_a_records_fields_are_the_kernels_memory():
    rec = record(
        [("values", np.float64, (3,)), ("flags", np.uint8, (2, 2)), ("count", np.int64, ())]
    )
    values, flags, count = field(rec, "values"), field(rec, "flags"), field(rec, "count")
    assert values.shape == (3,) and flags.shape == (2, 2) and count.shape == (1,)
    assert values.flags.c_contiguous and np.all(values == 0.0) and count[0] == 0
    values[:] = (1.0, 2.0, 3.0)
    bump = entry_point(_bump, rec, 0.0)
    assert bump(rec, 0.5) == 1.5
    np.testing.assert_array_equal(values, [1.5, 2.5, 3.5])
    assert count[0] == 1 and flags.tolist() == [[0, 0], [1, 0]]

    class Owner:
        counted = RecordScalar("count", int, "How many bumps.")

        def __init__(self):
            self.record = rec

    owner = Owner()
    assert (
        owner.counted == 1
        and type(owner.counted) is int
        and Owner.counted.__doc__ == "How many bumps."
    )
    owner.counted = 5
    assert count[0] == 5
    bump(rec, 0.0)
    assert owner.counted == 6


def test_the_oracles_run_method_by_method_and_the_models_fused():
    """The oracles' comparisons (test_sim_kernel, test_tick_kernels) mean something only if the
    oracles do not run the compiled tick they check."""
    for leg_model, fused in (
        (CompliantLegs, True),
        (RigidLegs, True),
        (ReferenceCompliantLegs, False),
        (ReferenceRigidLegs, False),
        (NumpyRigidLegs, False),
    ):
        compliance = "piezo" if issubclass(leg_model, CompliantLegs) else "rigid"
        with Simulator(
            SimConfig.from_config(leg_compliance=compliance), leg_model=leg_model
        ) as sim:
            assert not sim.tick_fused  # before reset: nothing to run
            sim.reset()
            assert sim.tick_fused is fused, leg_model.__name__
