# Foot-ground contact (paper Section 2.2.4, Eqs. 23-36; Table 5). Table 5's values are kept in the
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
      # Foot a x b: assumed, the paper gives no size. A 1 mm square pad is the scale of the leg, cut
      # from the same laminate as the 1-1.5 mm wide hinges (config/hinges.yaml); with it the static
      # penetration under a quarter of a ~1 g robot is about 21 um, inside the damping depth d.
      foot_length_m: 1.0e-3              # a, along x (forward)
      foot_width_m: 1.0e-3               # b, along y (left)
      # Share of k and cmax carried by each of the four corners. assumed: tributary area a b / 4,
      # so a flat foot (four corners at delta0) gives Eq. 36, F = k delta0^e, exactly.
      corner_fraction: 0.25
