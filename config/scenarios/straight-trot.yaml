description: "Ours, trot gait (the paper runs it in pace; both are reported): Closed-loop straight line: psi_ref = 0, S0 = 1 mm, paper gains (paper Fig. 32)"
duration_s: 10.0
gains: straight
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 1.5e-4, ki_m_per_deg_s: 8.0e-6, kd_m_s_per_deg: 1.0e-10}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0]]
