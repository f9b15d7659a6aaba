# Locomotion controller core (paper Section 2.3; DESIGN.md 5), pliobot_control/controller.py.
# SI units, unit in each name. Section `controller` is the default profile: the paper's gains for
# straight line, square and circle. `controller_gains_steering` holds the paper's multi-angle
# steering gains (ControllerConfig.from_config(gains="steering")); scenario files override either.
/**:
  ros__parameters:
    controller:
      control_period_s: 0.001        # Ts. Paper Section 2.3.2: fixed time step 0.001 s
      frequency_hz: 40.0             # gait frequency f. Paper Section 3.2: pace gait at 40 Hz
      gait: pace                     # 'pace' | 'trot'. Paper Section 3.2: pace chosen for closed loop
      trajectory: quintic            # 'quintic' | 'cycloid'. Paper Section 3.2: quintic bionic chosen (smaller open-loop yaw drift)
      base_step_m: 1.0e-3            # S0, Eq. 48. Paper Section 3.3: base step length 0.1 cm
      max_step_m: 2.0e-3             # Smax, Eq. 48. Paper Section 2.3.2: 0.2 cm
      lift_m: 1.0e-3                 # h. Paper Section 2.3.1: leg lift height 1 mm
      retraction_ratio: 0.275        # S1 / S. Paper Section 2.3.1: S1 = 0.55 mm at S = 2 mm
      swing_fraction: 0.5            # tf / T. Paper Section 2.3.1: tf = T/2 (t1 = T/8, t2 = 3T/8, tw = T/4). Beyond the paper: sigma < 1/2 scales the swing to sigma T and stretches the stance to (1 - sigma) T, so a gait's two pairs share four feet down for (1/2 - sigma) T at each exchange (pliobot_control/trajectory.py)
      kp_m_per_deg: 1.5e-4           # Kp. Paper Section 3.3: straight line, square, circle
      ki_m_per_deg_s: 8.0e-6         # Ki. Paper Section 3.3 (same scenarios)
      kd_m_s_per_deg: 1.0e-10        # Kd. Paper Section 3.3 (same scenarios)
      max_control_m: 3.0e-3          # PID output saturation u_max (anti-windup level). assumed: Smax + S0, beyond which neither side's clamped step changes (Eq. 48)
      max_rate_m_per_s: 0.15         # actuator rate limit. assumed: 4x the fastest rate a nominal trajectory needs at 40 Hz (0.037 m/s, |S| = Smax, actuator P2, with config/leg.yaml; 2x at the earlier lm = 0.8 mm); nominal gaits are never rate-limited, step jumps are spread over ticks
      turn_efficiency: 1.0           # eta, beyond the paper: Eq. 48 allocates u / eta (S = S0 +- u / eta), so that a robot turning at eta of Eq. 39's yaw rate keeps the paper's loop gain Kp eta. 1 = the paper's Eq. 48. A trot whose stance feet slide turns at eta = L^2 / (L^2 + W^2) (pliobot_sim.turning.skid_efficiency; 0.434 for config/body.yaml): a scenario may write `turn_efficiency: sliding_diagonal` to get it from its own body geometry (steering-trot-skid)
      stroke_limit_m: 1.6e-4         # amplitude limit |P| per actuator. assumed: 80% of the piezo free stroke (197 um, pliobot_sim/piezo.py free_stroke_m) for the stroke lost to series compliance under load; = config/leg.yaml actuator_stroke_limit_m; nominal trajectories need <= 67 um
    controller_gains_steering:
      kp_m_per_deg: 4.0e-5           # Kp. Paper Section 3.3: multi-angle steering
      ki_m_per_deg_s: 5.0e-7         # Ki. Paper Section 3.3: multi-angle steering
      kd_m_s_per_deg: 1.0e-9         # Kd. Paper Section 3.3: multi-angle steering
