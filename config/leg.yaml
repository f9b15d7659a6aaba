# Parallel five-bar leg (paper Section 2.2.3, Fig. 9, Table 1). All four legs are identical in
# their leg frame (x forward, y up, origin at the common crank hinge O, z = x cross y = robot's
# right). The left legs are mirror images of the right legs across the sagittal plane, which maps
# a leg's x-y plane onto itself, so this one planar geometry serves all four legs; the simulator
# places each leg frame with config/body.yaml.
#
# The paper's link lengths are in its reference [19], which we do not have, so every length below
# is assumed. Design (see pliobot_sim/model/kinematics.py): O-A1-P-A2 is a parallelogram
# (l3 = l1, l2 = l4), so the foot D = l1 e(theta1) + (l2 + l5) e(theta2) decouples: the
# near-vertical crank OA2 (and the lower leg A1D parallel to it) swings the foot fore-aft, the
# near-horizontal crank OA1 lifts it. l1 / (l2 + l5) = 0.6 balances the strokes: the lift
# (1 mm, one-sided on P1) and the fore-aft range (+-1.55 mm = S/2 + S1 at S = 2 mm, two-sided on
# P2) both need about lm * 0.16 rad of actuator travel; the Jacobian's condition number stays
# near (l2 + l5) / l1 = 1.67. The crank arm lm sets the transmission 1/lm (rad per m), and with
# it the legs' stiffness: the piezo's series spring seen at the foot scales as lm^2, so lm places
# the robot's body-on-two-legs modes against the gait. Chosen, lm = 0.4 mm: fore-aft 23 Hz and
# vertical 38 Hz (foot stiffness 10.5 / 29 N/m, pliobot_sim.leg_dynamics), below the 40 Hz strides
# and the 80 Hz alternation of support by sqrt(3) and 2.1: the vibration-isolation side, where a
# stride's force reaches the body attenuated (undamped transmissibility 1 / (r^2 - 1) = 0.5 at
# r = sqrt(3)). The actuators then need |P| <= 67 um for the trajectories (plus ~11 um of series
# deflection under the standing load), well inside the stroke limit. History, stated because it
# changed every walking figure: lm was 0.8 mm (the stiffest legs the stroke allows, |P| <= 134 um),
# which put the modes (46 / 77 Hz) on the excitation: trot bounced chaotically and pace tipped
# over within 0.2 s. 0.4 mm was found by sweeping lm (0.4-0.53 mm, then 0.3-0.8 mm in
# test/studies/bench_sensitivity.py, docs/report/sensitivity.md) after the report's bounds
# failed, as the value that walked best; the isolation rule above explains it.
# Neutral pose (P1 = P2 = 0, all hinges unstressed) = stance at the neutral foot point.
/**:
  ros__parameters:
    leg:
      crank1_length_m: 6.0e-3             # l1 = |OA1| (Table 1 symbol). assumed: 0.6 (l2 + l5), see header
      coupler1_length_m: 3.0e-3           # l2 = |A1P|. assumed: = l4 (parallelogram)
      coupler2_length_m: 6.0e-3           # l3 = |A2P|. assumed: = l1 (parallelogram)
      crank2_length_m: 3.0e-3             # l4 = |OA2|. assumed: short vertical crank, the lower leg carries the swing
      lower_leg_extension_m: 7.0e-3       # l5 = |PD|. assumed: foot 10 mm below O (l2 + l5), insect-scale stance height
      crank_arm_length_m: 0.4e-3          # lm = |OF| = |OH|. assumed: body modes below the gait's excitation, see header (was 0.8 mm)
      connecting_link_length_m: 2.0e-3    # ln = |EF| = |GH|. assumed: long against lm so EF stays near its line (small nonlinearity)
      crank1_neutral_angle_rad: 3.141592653589793   # theta1_0: OA1 points backward, horizontal. assumed
      crank2_neutral_angle_rad: -1.5707963267948966 # theta2_0: OA2 points down, vertical. assumed
      crank_arm1_offset_rad: 0.0          # angle(OF) - angle(OA1), rigid. assumed: arm OF along OA1, F0 = (-lm, 0)
      crank_arm2_offset_rad: 1.5707963267948966     # angle(OH) - angle(OA2), rigid. assumed: arm OH horizontal forward, H0 = (lm, 0)
      actuator1_direction_xy: [0.0, 1.0]  # unit vector of P1's line (tip E moves up for P1 > 0). assumed: bimorphs lie horizontal in the body
      actuator1_neutral_point_m: [-0.4e-3, 2.0e-3]  # E0 = F0 + ln * (0, 1): EF along the actuator line, perpendicular to OF. assumed
      actuator2_direction_xy: [0.0, 1.0]  # unit vector of P2's line (tip G moves up for P2 > 0). assumed
      actuator2_neutral_point_m: [0.4e-3, 2.0e-3]   # G0 = H0 + ln * (0, 1). assumed
      neutral_foot_x_m: -6.0e-3           # x of D at P1 = P2 = 0 (= l1 cos theta1_0 + (l2 + l5) cos theta2_0); checked against FK
      stance_foot_y_m: -10.0e-3           # y of D at P1 = P2 = 0 = stance height H; checked against FK
      actuator_stroke_limit_m: 1.6e-4     # design limit on |P1|, |P2|. assumed: about 80% of the free stroke at max field (pliobot_sim.piezo.free_stroke_m = 197 um); the trajectories need <= 67 um
    leg_dynamics:
      link_density_kg_per_m3: 500.0       # Table 4: composite material linkages 0.5 g/cm^3
      link_width_m: 1.07e-3               # assumed: laminate in-plane link width, set so that with the thickness below one leg's links total 9.57 mm^3 (Table 4 lists 9.6 mm^3)
      link_thickness_m: 3.0e-4            # assumed: carbon-fibre/polyimide laminate thickness (out of the leg plane)
      foot_mass_kg: 0.0                   # assumed: the foot pad is part of the lower leg A1D
      piezo_effective_mass_ratio: 0.2357  # assumed: 33/140, Rayleigh tip-lumped mass of a cantilever's first mode, times the piezo mass (108 mg, Table 4, from pliobot_sim.piezo.mass_kg); the actuator's prismatic slider carries it in T and in Ug
      gravity_m_per_s2: 9.81              # standard gravity
      # Hinge stiffnesses come from pliobot_sim.hinge (config/hinges.yaml, Table 3); the piezo's
      # series stiffness and mass from pliobot_sim.piezo (config/piezo.yaml).
