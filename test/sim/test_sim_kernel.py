"""The compiled kernels (`sim.kernel: numba`, pliobot_sim/_kernels.py: the sub-step contact, the
per-tick legs' kinematics and actuator forces) against the reference (`sim.kernel: python`,
Simulator._substep_compliant, _prescribe_legs, _actuator_forces_prescribed).

Tolerance: none. The kernel is the reference's operations in the reference's order, compiled
IEEE-strict (no fastmath: no reassociation, no FMA contraction) against the same libm, with
CPython's own math.hypot algorithm (`py_hypot`), so every state agrees to the last bit; a
last-bit difference would not stay at 1e-16 either, since the rocking gait is chaotic (simulator.py)
and amplifies it over a few hundred ticks, so exact equality is the check that can be made.
"""

import math
import sys

import numpy as np
import pytest

from pliobot_control.lab.open_loop import open_loop

import pliobot_sim.simulator as simulator
from pliobot_control.controller import ControllerConfig, LocomotionController
from pliobot_sim import _kernels
from pliobot_sim.simulator import SimConfig, Simulator

FIELDS = ("position_m", "orientation_xyzw", "linear_velocity_m_s", "angular_velocity_rad_s", "actuator_force_n",
          "foot_position_m", "foot_normal_force_n", "foot_tangential_force_n", "max_penetration_m")


def _states(kernel, walking, ticks=300):
    """Every tick's state, open-loop trot at S = 1 mm (walking) or the neutral stance."""
    sim = Simulator(SimConfig.from_config(kernel=kernel))
    st = sim.reset()
    assert (sim._kernels is not None) == (kernel == "numba")
    ctl = LocomotionController(ControllerConfig.from_config(gait="trot"), sim.config.kinematics)
    ctl.reset(st.time_s, st.actuator_position_m)
    out = []
    for _ in range(ticks):
        rates = ctl.update_open_loop(st.time_s, 1e-3, 1e-3, st.actuator_position_m) if walking else np.zeros(8)
        st = sim.step(rates)
        out.append(np.concatenate([np.ravel(getattr(st, f)) for f in FIELDS] + [[sim.actuator_work_j]]))
    internal = (sim._e_foot.copy(), sim._newton_max)
    sim.close()
    return np.array(out), internal


def test_numba_kernels_load():
    """numba is a dependency: without it the simulator falls back to python with a warning, and
    this fails instead of the comparisons below comparing the reference with itself."""
    assert simulator._load_kernels() is not None


@pytest.mark.parametrize("walking", [False, True], ids=["standing", "trot"])
def test_numba_kernel_is_bit_identical(walking):
    ref, ref_internal = _states("python", walking)
    fast, fast_internal = _states("numba", walking)
    assert np.all(np.isfinite(ref))
    np.testing.assert_array_equal(fast, ref)
    np.testing.assert_array_equal(fast_internal[0], ref_internal[0])
    assert fast_internal[1] == ref_internal[1]


def test_numba_kernel_bit_identical_through_a_tip_over():
    """Pace at S = 2 mm on undamped legs (leg_damping_ratio 0) rolls the robot onto its back
    within 0.3 s: landings, lift-offs, sliding feet and the frame plate's corners on the ground
    all go through the kernel."""
    hs = []
    for kernel in ("python", "numba"):
        sim = Simulator(SimConfig.from_config(kernel=kernel, leg_damping_ratio=0.0))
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
    pairs = list(zip(a.tolist(), b.tolist())) + [(0.0, 0.0), (-3.0, 4.0), (math.inf, math.nan), (math.nan, 1.0)]
    for x, y in pairs:
        got, want = _kernels.py_hypot(x, y), math.hypot(x, y)
        assert got == want or (math.isnan(got) and math.isnan(want)), (x, y, got, want)


def test_missing_numba_falls_back_to_python_with_a_warning(monkeypatch):
    import pliobot_sim
    monkeypatch.setattr(simulator, "_KERNELS", None)           # not loaded yet
    monkeypatch.delattr(pliobot_sim, "_kernels")
    monkeypatch.setitem(sys.modules, "pliobot_sim._kernels", None)  # its import raises ImportError
    with pytest.warns(RuntimeWarning, match="numba"):
        sim = Simulator(SimConfig.from_config(kernel="numba"))
        sim.reset()
    assert sim._kernels is None
    sim.step(np.zeros(8))
    sim.close()
