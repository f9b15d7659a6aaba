# Path guidance (beyond the paper): pliobot_control/guidance.py. SI units, unit in each name.
# Scale: at S0 = 1 mm and 40 Hz the robot walks 8 cm/s (paper Section 3.3); its yaw loop answers
# a 30 deg step within 0.2 s (Fig. 33), a time constant tau of about 0.1 s. Scenarios override.
/**:
  ros__parameters:
    guidance:
      lookahead_m: 0.016             # L, assumed: 2 v tau (damping 0.71); see docs/decisions.md#lookahead
      arrival_tolerance_m: 0.001     # assumed: S0, half a cycle's travel; see docs/decisions.md#arrival-tolerance
      slowdown_distance_m: 0.02      # assumed: about L, so the final homing runs slowed (0.25 s)
      min_step_scale: 0.25           # assumed: S = 0.25 mm, 2 cm/s; 0 would stall short
      max_heading_error_rad: 0.1047  # assumed: 6 deg < S0 / Kp = 6.7 deg; see docs/decisions.md#heading-bound
