"""Gait phase offsets (paper Fig. 14; docs/design.md 3): pace pairs sides, trot pairs diagonals."""

from __future__ import annotations

import numpy as np
import pytest

from pliobot_control.gait import GAIT_OFFSETS, Gait


def test_pace_pairs_same_side():
    gait = Gait("pace", 40.0)
    for t in np.linspace(0.0, 0.1, 37):
        p1, p2, p3, p4 = gait.phases(t)
        assert p1 == p2 and p3 == p4  # {1,2} right, {3,4} left move in synchrony
        assert (p3 - p1) % 1.0 == pytest.approx(0.5, abs=1e-12)


def test_trot_pairs_diagonals():
    gait = Gait("trot", 40.0)
    for t in np.linspace(0.0, 0.1, 37):
        p1, p2, p3, p4 = gait.phases(t)
        assert p1 == p4 and p2 == p3  # {1,4} and {2,3} diagonals
        assert (p2 - p1) % 1.0 == pytest.approx(0.5, abs=1e-12)


def test_phase_is_frac_of_f_t_plus_offset():
    # t = 0.0125 s is half a 40 Hz cycle; t = 0.00625 s a quarter (f t exact in binary to ~1e-16).
    gait = Gait("pace", 40.0)
    assert gait.phases(0.0) == (0.0, 0.0, 0.5, 0.5)
    assert np.allclose(gait.phases(0.00625), (0.25, 0.25, 0.75, 0.75), atol=1e-12)
    assert np.allclose(gait.phases(0.0125), (0.5, 0.5, 0.0, 0.0), atol=1e-12)
    assert np.allclose(gait.phases(1.0 + 0.00625), gait.phases(0.00625), atol=1e-12)  # 40 cycles
    assert gait.period_s == pytest.approx(0.025)
    assert gait.cycle_phase(0.00625) == pytest.approx(0.25)
    t = np.array([0.0, 0.003, 0.0125, 0.7771])
    assert np.allclose(gait.phases_array(t), [gait.phases(x) for x in t], atol=1e-12)
    assert all(0.0 <= p < 1.0 for x in np.linspace(0, 5, 1001) for p in gait.phases(x))


def test_offsets_table_and_refusals():
    assert GAIT_OFFSETS == {"pace": (0.0, 0.0, 0.5, 0.5), "trot": (0.0, 0.5, 0.5, 0.0)}
    with pytest.raises(ValueError, match="gait"):
        Gait("gallop")
    with pytest.raises(ValueError, match="frequency_hz"):
        Gait("pace", 0.0)


@pytest.mark.parametrize("name", sorted(GAIT_OFFSETS))
def test_start_phase_shifts_every_leg_and_zero_is_the_papers(name):
    paper, shifted = Gait(name, 40.0), Gait(name, 40.0, 0.3)
    assert paper.offsets == GAIT_OFFSETS[name]  # phi0 = 0: the offsets themselves, bit for bit
    for t in np.linspace(0.0, 0.2, 41):
        want = [(40.0 * t + 0.3 + o) % 1.0 for o in GAIT_OFFSETS[name]]
        assert shifted.phases(t) == pytest.approx(want, abs=1e-12)
        # the same cycle, started 0.3 of a period earlier
        gap = np.subtract(shifted.phases(t), paper.phases(t + 0.3 / 40.0))
        assert np.allclose((gap + 0.5) % 1.0 - 0.5, 0.0, atol=1e-12)  # on the circle of phases
    assert shifted.cycle_phase(0.0) == pytest.approx(0.3)
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ValueError, match="start_phase"):
            Gait(name, 40.0, bad)


def test_half_a_cycle_starts_the_other_trot_pair():
    """Trot's mirror start: phi0 = 1/2 swings the diagonal {2, 3} first."""
    phases = Gait("trot", 40.0, 0.5).phases(0.0)
    assert phases == (0.5, 0.0, 0.0, 0.5)
