"""Flexure hinge PRBM (Eqs. 7-10) against Table 3 and closed forms."""

import math

import pytest

from pliobot_msgs_py.params import ParameterError, from_params, load
from pliobot_sim.model import hinge
from pliobot_sim.model.hinge import HINGE_NAMES, HingeParams, load_hinge_params

# The paper's reference values (Table 3, x 1e-7 N m/rad); the code never reads them.
TABLE_3 = {"E": 4.23, "F": 4.23, "O": 6.77, "A1": 6.77, "A2": 6.77, "P": 5.64, "H": 4.23, "G": 4.23}


def test_config_reproduces_table_3_within_one_percent():
    stiffness = hinge.hinge_stiffnesses_nm_per_rad(hinge.load_hinge_params())
    assert set(stiffness) == set(HINGE_NAMES)
    for name, reference in TABLE_3.items():
        error = stiffness[name] / (reference * 1e-7) - 1.0
        print(
            f"hinge {name}: k = {stiffness[name]:.4e} N m/rad, Table 3 {reference}e-7, "
            f"error {100 * error:+.3f} %"
        )
        assert abs(error) < 0.01


def test_stiffness_is_e_w_t3_over_12_l():
    # Hand arithmetic: 2.5e9 * 1e-3 * (7.5e-6)^3 / 12 / 200e-6 = 4.39453125e-7 N m/rad.
    k = hinge.torsional_stiffness_nm_per_rad(2.5e9, 1e-3, 7.5e-6, 200e-6)
    assert k == pytest.approx(4.39453125e-7, rel=1e-12)
    assert hinge.second_moment_m4(2e-3, 1e-5) == pytest.approx(2e-3 * 1e-15 / 12, rel=1e-12)


def test_prbm_angle_and_offsets():
    k = hinge.torsional_stiffness_nm_per_rad(2.5e9, 1e-3, 7.5e-6, 200e-6)
    assert hinge.prbm_angle_rad(2e-7, 2.5e9, 1e-3, 7.5e-6, 200e-6) == pytest.approx(
        2e-7 / k, rel=1e-12
    )
    assert hinge.prbm_tip_offset_m(200e-6, 0.0) == pytest.approx((200e-6, 0.0))
    lx, ly = hinge.prbm_tip_offset_m(200e-6, math.pi / 2)
    assert (lx, ly) == pytest.approx((100e-6, 100e-6))


@pytest.mark.parametrize(
    "argument, args",
    [
        ("width_m", (2.5e9, -1e-3, 7.5e-6, 200e-6)),
        ("thickness_m", (2.5e9, 1e-3, float("nan"), 200e-6)),
        ("length_m", (2.5e9, 1e-3, 7.5e-6, 0.0)),
        ("modulus_pa", (float("inf"), 1e-3, 7.5e-6, 200e-6)),
    ],
)
def test_bad_dimensions_name_the_argument(argument, args):
    with pytest.raises(ValueError, match=argument):
        hinge.torsional_stiffness_nm_per_rad(*args)


def test_params_refuse_bad_fields_and_unknown_hinges():
    with pytest.raises(ParameterError, match="hinges.width_p_m"):
        load(HingeParams, {"width_p_m": -1e-3})
    with pytest.raises(ParameterError, match="hinges.bogus_m"):
        from_params(HingeParams, {"hinges.bogus_m": 1.0}, "hinges")
    with pytest.raises(ValueError, match="hinge"):
        load_hinge_params().width_m("Z")
