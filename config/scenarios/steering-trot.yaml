description: "Ours, trot gait (the paper runs it in pace; both are reported): Multi-angle steering: psi_ref 0 -> 180 deg in 30 deg steps, steering gains (paper Fig. 33)"
duration_s: 14.0
gains: steering
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 4.0e-5, ki_m_per_deg_s: 5.0e-7, kd_m_s_per_deg: 1.0e-9}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0], [2.0, 30.0], [4.0, 60.0], [6.0, 90.0], [8.0, 120.0],
                     [10.0, 150.0], [12.0, 180.0]]
