# Parallel five-bar leg (paper Section 2.2.3, Fig. 9, Table 1), pliobot_sim/model/kinematics.py.
# All four legs are identical in their leg frame (x forward, y up, origin at the common crank hinge
# O, z = x cross y = robot's right); the left legs mirror the right ones across the sagittal plane,
# which maps the leg's x-y plane onto itself. config/body.yaml places each leg frame.
# The link lengths are in the paper's reference [19], which we do not have: every length below is
# assumed. O-A1-P-A2 is a parallelogram, so l3 = l1 and l2 = l4 are derived, not set here.
# Neutral pose (P1 = P2 = 0, all hinges unstressed) = stance at the neutral foot point.
/**:
  ros__parameters:
    leg:
      crank1_length_m: 6.0e-3             # l1 = |OA1|, assumed: 0.6 (l2 + l5); see docs/decisions.md#leg-geometry
      crank2_length_m: 3.0e-3             # l4 = |OA2|, assumed: short, the lower leg swings
      lower_leg_extension_m: 7.0e-3       # l5 = |PD|, assumed: foot 10 mm below O, insect scale
      crank_arm_length_m: 0.4e-3          # lm = |OF| = |OH|, assumed: see docs/decisions.md#crank-arm-lm
      connecting_link_length_m: 2.0e-3    # ln = |EF| = |GH|, assumed: long against lm
      crank1_neutral_angle_rad: 3.141592653589793   # theta1_0, assumed: OA1 horizontal, backward
      crank2_neutral_angle_rad: -1.5707963267948966 # theta2_0, assumed: OA2 vertical, down
      crank_arm1_offset_rad: 0.0          # angle(OF) - angle(OA1), assumed: OF along OA1
      crank_arm2_offset_rad: 1.5707963267948966     # angle(OH) - angle(OA2), assumed: OH forward
      actuator1_direction_xy: [0.0, 1.0]  # u1, assumed: bimorphs lie flat, tip E moves up
      actuator1_neutral_point_m: [-0.4e-3, 2.0e-3]  # E0 = F0 + ln u1, assumed: EF along P1's line
      actuator2_direction_xy: [0.0, 1.0]  # u2, assumed: tip G moves up for P2 > 0
      actuator2_neutral_point_m: [0.4e-3, 2.0e-3]   # G0 = H0 + ln u2, assumed: GH along P2's line
      neutral_foot_x_m: -6.0e-3           # D at P = 0: l1 cos theta1_0 + (l2 + l5) cos theta2_0
      stance_foot_y_m: -10.0e-3           # D at P = 0: stance height H; both checked against FK
    leg_dynamics:
      link_density_kg_per_m3: 500.0       # Table 4: composite material linkages 0.5 g/cm^3
      link_width_m: 1.07e-3               # assumed: Table 4's 9.6 mm^3 of links; see docs/decisions.md#link-mass
      link_thickness_m: 3.0e-4            # assumed: laminate thickness; see docs/decisions.md#link-mass
      foot_mass_kg: 0.0                   # assumed: the pad is part of the lower leg; see docs/decisions.md#link-mass
      piezo_effective_mass_ratio: 0.2357  # assumed: 33/140, tip-lumped first mode; see docs/decisions.md#link-mass
      gravity_m_per_s2: 9.81              # standard gravity, on the legs and the simulated world
