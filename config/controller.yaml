# Locomotion controller (paper Section 2.3; docs/design.md section 5): pliobot_control/controller.py.
# SI units, unit in each name. Section `controller` is the default profile: the paper's gains for
# straight line, square and circle. `controller_gains_steering` holds the paper's multi-angle
# steering gains (ControllerConfig.from_config(gains="steering")); scenario files override either.
# The control period is config/timing.yaml's; the PID's anti-windup level (Smax + |S0|) and the
# amplitude limit (stroke_fraction of the piezo free stroke) are derived, not set here.
/**:
  ros__parameters:
    controller:
      frequency_hz: 40.0             # f, paper Section 3.2: pace gait at 40 Hz
      gait: pace                     # paper Section 3.2: pace chosen for closed loop
      trajectory: quintic            # paper Section 3.2: quintic bionic (smaller open-loop yaw drift)
      base_step_m: 1.0e-3            # S0, Eq. 48; paper Section 3.3: base step length 0.1 cm
      max_step_m: 2.0e-3             # Smax, Eq. 48; paper Section 2.3.2: 0.2 cm
      lift_m: 1.0e-3                 # h, paper Section 2.3.1: leg lift height 1 mm
      retraction_ratio: 0.275        # S1 / S, paper Section 2.3.1: S1 = 0.55 mm at S = 2 mm
      swing_fraction: 0.5            # tf / T, paper Section 2.3.1: tf = T/2; see docs/decisions.md#swing-fraction
      landing_fraction: 0.0          # no landing segment: the paper's descent (Eq. 46); see docs/decisions.md#gait-design
      landing_height_ratio: 0.2      # assumed, used only with a landing segment: it starts at 0.2 h
      start_phase: 0.0               # paper Section 2.3.1, Fig. 14: pair one starts its swing at t = 0
      kp_m_per_deg: 1.5e-4           # Kp, paper Section 3.3: straight line, square, circle
      ki_m_per_deg_s: 8.0e-6         # Ki, paper Section 3.3 (same scenarios)
      kd_m_s_per_deg: 1.0e-10        # Kd, paper Section 3.3 (same scenarios)
      rate_limit_m_per_s: 0.15       # assumed: 4x a nominal gait's need; see docs/decisions.md#controller-rate-limit
      stroke_fraction: 0.8           # assumed: stroke lost to series compliance; see docs/decisions.md#stroke-limit
      turn_efficiency: 1.0           # eta, 1 = the paper's Eq. 48; see docs/decisions.md#turn-efficiency
    controller_gains_steering:
      kp_m_per_deg: 4.0e-5           # Kp, paper Section 3.3: multi-angle steering
      ki_m_per_deg_s: 5.0e-7         # Ki, paper Section 3.3: multi-angle steering
      kd_m_s_per_deg: 1.0e-9         # Kd, paper Section 3.3: multi-angle steering
