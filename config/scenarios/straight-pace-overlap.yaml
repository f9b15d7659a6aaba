description: "Beyond the paper: the closed-loop straight line (paper Fig. 32: psi_ref = 0, S0 = 1 mm, paper gains) in pace with overlapping stances (swing_fraction 0.3: each foot swings in 0.3 T, four feet down for 0.2 T at each exchange; the simulated pace does not leave the ground at it, test_pace; pliobot_sim.model.pace gives 0.23 as a sufficient bound), the paper's trajectory shape otherwise"
duration_s: 10.0
gains: straight
controller: {gait: pace, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 1.5e-4, ki_m_per_deg_s: 8.0e-6, kd_m_s_per_deg: 1.0e-10,
             swing_fraction: 0.3}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0]]
