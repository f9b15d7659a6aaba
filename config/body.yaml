# PLioBot body frame and leg mounts (paper Section 3.1, Fig. 24; Table 4 densities).
# World/body frame REP 103: x forward, y left, z up; origin at the body frame's centre.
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
      piezo_volume_m3: 21.6e-9         # Table 4: 21.6 mm^3 per actuator (12 x 3 x 0.6 mm)
      piezo_density_kg_per_m3: 5000.0  # Table 4: piezoelectric actuators 5 g/cm^3 (108 mg each)
      leg_mount_front_x_m: 14.0e-3     # assumed: front feet at +8 mm; see docs/decisions.md#body-frame
      leg_mount_rear_x_m: -2.0e-3      # assumed: rear feet at -8 mm; see docs/decisions.md#body-frame
      leg_mount_y_m: 7.0e-3            # assumed: track L = 14 mm (Eq. 39); see docs/decisions.md#body-frame
      leg_mount_z_m: 0.0               # assumed: O in the frame's mid-plane; see docs/decisions.md#body-frame
