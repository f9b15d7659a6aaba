description: "Beyond the paper: the straight line of Fig. 32 (0.8 m, as far as straight-trot walks in 10 s at 2S/T = 8 cm/s) as two waypoints, followed with position feedback"
duration_s: 12.0
gains: straight
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 1.5e-4, ki_m_per_deg_s: 8.0e-6, kd_m_s_per_deg: 1.0e-10}
mission:
  mode: path
  waypoints_m: [[0.0, 0.0], [0.8, 0.0]]
