description: "Ours, trot gait (the paper runs it in pace; both are reported): Square by yaw steps 0, 90, 180, 270 deg held 3 s each, paper gains (paper Fig. 34)"
duration_s: 12.0
gains: straight
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 1.5e-4, ki_m_per_deg_s: 8.0e-6, kd_m_s_per_deg: 1.0e-10}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0], [3.0, 90.0], [6.0, 180.0], [9.0, 270.0]]
