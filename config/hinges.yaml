# Flexure hinges of the parallel leg, pseudo-rigid-body model (paper Section 2.2.2, Eqs. 7-10).
# The paper gives only the resulting stiffnesses (Table 3); the material and dimensions below are
# chosen to reproduce them. Stiffness k = E w t^3 / (12 l) (Eqs. 8-9): with E, t, l shared,
# k / w = 4.3945e-4 N m/rad per metre of width, so each width is Table 3's k divided by that.
# The simulator's hinge springs come from these dimensions (pliobot_sim.model.hinge), not Table 3.
/**:
  ros__parameters:
    hinges:
      modulus_pa: 2.5e+9       # assumed: Kapton HN polyimide, DuPont datasheet: 2.5 GPa at 23 C
      thickness_m: 7.5e-6      # assumed: 7.5 um Kapton 30HN, the usual laminate flexure layer
      length_m: 200.0e-6       # assumed: 200 um gap between face sheets, typical of laser-cut flexures
      width_e_m: 0.963e-3      # hinge E, Table 3 4.23e-7 N m/rad -> 0.9626 mm
      width_f_m: 0.963e-3      # hinge F, Table 3 4.23e-7 N m/rad
      width_o_m: 1.541e-3      # hinge O, Table 3 6.77e-7 N m/rad -> 1.5406 mm
      width_a1_m: 1.541e-3     # hinge A1, Table 3 6.77e-7 N m/rad
      width_a2_m: 1.541e-3     # hinge A2, Table 3 6.77e-7 N m/rad
      width_p_m: 1.283e-3      # hinge P, Table 3 5.64e-7 N m/rad -> 1.2834 mm
      width_h_m: 0.963e-3      # hinge H, Table 3 4.23e-7 N m/rad
      width_g_m: 0.963e-3      # hinge G, Table 3 4.23e-7 N m/rad
