# Foot-ground contact (paper Section 2.2.4, Eqs. 24-36; Table 5). Table 5's values are kept in the
# paper's units (cm, N, s), each unit in the name; pliobot_sim.model.contact converts them to SI once,
# in ContactParams.__post_init__ (1 cm = 0.01 m, so N/cm^e -> N/m^e multiplies by 100^e).
/**:
  ros__parameters:
    contact:
      stiffness_n_per_cm_pow_e: 1000.0   # k, Table 5 (N cm^-e); SI 1000 * 100^2.1 = 1.585e7 N/m^2.1
      force_exponent: 2.1                # e, Table 5
      damping_max_n_s_per_cm: 0.005      # cmax, Table 5; SI 0.5 N s/m
      damping_depth_cm: 0.003            # d, Table 5 "penetration depth" (Adams IMPACT dmax); SI 30 um
      static_friction: 1.0               # mu_s, Table 5
      kinetic_friction: 0.2              # mu_k, Table 5
      stiction_velocity_cm_per_s: 0.01   # vs, Table 5 "static translational velocity"; SI 1e-4 m/s
      friction_velocity_cm_per_s: 0.03   # vt, Table 5 "kinetic translational velocity"; SI 3e-4 m/s
      foot_length_m: 1.0e-3              # a, assumed: 1 mm pad, the leg's scale; see docs/decisions.md#foot-size
      foot_width_m: 1.0e-3               # b, assumed: square pad
      corner_fraction: 0.25              # assumed: tributary area a b / 4, flat foot gives Eq. 36
