# Path guidance core (issue 7, beyond the paper), pliobot_control/guidance.py. SI, unit in names.
# Scale: at S0 = 1 mm and 40 Hz the robot advances 2 S0 = 2 mm per gait cycle, 8 cm/s (paper
# Section 3.3); its yaw loop reaches each 30 deg steering step within 0.2 s (Fig. 33), i.e. a
# first-order yaw response with a time constant tau of about 0.1 s. Scenario files override them.
/**:
  ros__parameters:
    guidance:
      lookahead_m: 0.016             # L, pure-pursuit lookahead. assumed: 2 v tau = 2 * 0.08 m/s * 0.1 s (8 gait cycles). Linearised cross-track loop e' = v th, tau th' + th = -e/L has damping 0.5 sqrt(L / (v tau)) = 0.71 at L = 2 v tau: shorter weaves (0.5 at 1 v tau), longer cuts corners more
      arrival_tolerance_m: 0.001     # radius around a waypoint that counts as reached. assumed: S0 (half a gait cycle's travel at full step); below the 2 mm end error the circle is held to (DESIGN.md 7), and wider than one cycle's 0.5 mm travel at min_step_scale so the robot cannot step over it
      slowdown_distance_m: 0.02      # remaining path length over which the base step ramps down linearly. assumed: about L, so the final homing (line of sight to the last point, within L of it) runs slowed; 0.25 s at full speed
      min_step_scale: 0.25           # floor of the base-step scale before arrival (0 would stall short of the point). assumed: S = 0.25 mm, 2 cm/s; the yaw loop keeps its turning authority (u does not scale) so the final approach turns 4x tighter
      max_heading_error_rad: 0.1047  # psi_ref is held within 6 deg of the measured yaw (line-of-sight heading-error saturation). assumed: below S0 / Kp = 1 mm / 1.5e-4 m per deg = 6.7 deg, so the P term alone never drives the inner side backwards; at a square's corner the unbounded 90 deg error saturates the steps into a full-amplitude in-place turn (S = +-2 mm). With the earlier 0.8 mm legs that tipped our trot (core-loop path-square at 6 / 10 / 15 deg: ends 0.10 / 0.10 cm / tips); with the 0.4 mm legs 3-30 deg all hold (ends 0.09-0.10 cm; max cross-track 3.5 / 0.45 / 0.40 / 0.34 cm at 3 / 6 / 10 / 15 deg), so 6 deg is kept for the S0 / Kp reason alone
