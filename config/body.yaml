# PLioBot body frame and leg mounts (paper Section 3.1, Fig. 24; Table 4 densities).
# World/body frame REP 103: x forward, y left, z up; origin at the body frame's centre.
# The bimorphs' mass is config/piezo.yaml's (pliobot_sim.model.piezo.mass_kg: 108 mg each).
# Legs: 1 front-right, 2 rear-right, 3 front-left, 4 rear-left. Each leg frame (config/leg.yaml:
# x forward, y up, origin at the crank hinge O) is placed with its x along body x and its y along
# body z, at the mount point below; the foot D sits 6 mm behind and 10 mm below O (leg.yaml).
/**:
  ros__parameters:
    body:
      frame_length_m: 30.0e-3          # assumed: carries 8 bimorphs in two rows; see docs/decisions.md#body-frame
      frame_width_m: 12.0e-3           # assumed: four 3 mm bimorphs abreast; see docs/decisions.md#body-frame
      frame_thickness_m: 0.6e-3        # assumed: laminate frame; see docs/decisions.md#body-frame
      frame_density_kg_per_m3: 500.0   # Table 4: composite material 0.5 g/cm^3
      leg_mount_front_x_m: 15.66e-3    # derived: feet 8 mm ahead of the centre of mass (G); see docs/decisions.md#com-over-feet
      leg_mount_rear_x_m: -0.34e-3     # derived: feet 8 mm behind G, wheelbase 16 mm; see docs/decisions.md#com-over-feet
      leg_mount_y_m: 7.0e-3            # assumed: track L = 14 mm (Eq. 39); see docs/decisions.md#body-frame
      leg_mount_z_m: 0.0               # assumed: O in the frame's mid-plane; see docs/decisions.md#body-frame
