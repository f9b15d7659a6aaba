description: "Beyond the paper: multi-angle steering (paper Fig. 33: psi_ref 0 -> 180 deg in 30 deg steps, the paper's steering gains) in pace with overlapping stances (swing_fraction 0.3: each foot swings in 0.3 T, four feet down for 0.2 T at each exchange; the simulated pace does not leave the ground at it, test_pace; pliobot_sim.model.pace gives 0.23 as a sufficient bound), the paper's trajectory shape otherwise"
duration_s: 14.0
gains: steering
controller: {gait: pace, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 4.0e-5, ki_m_per_deg_s: 5.0e-7, kd_m_s_per_deg: 1.0e-9,
             swing_fraction: 0.3}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0], [2.0, 30.0], [4.0, 60.0], [6.0, 90.0], [8.0, 120.0],
                     [10.0, 150.0], [12.0, 180.0]]
