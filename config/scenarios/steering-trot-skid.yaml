description: "Beyond the paper, trot: multi-angle steering (paper Fig. 33: psi_ref 0 -> 180 deg in 30 deg steps, the paper's steering gains) with Eq. 48 corrected for the feet's sideways slide: S = S0 +- u / eta, eta = L^2 / (L^2 + W^2) (pliobot_sim.model.turning.skid_efficiency of this scenario's body: 0.434 for config/body.yaml, track L 14 mm, wheelbase W 16 mm; computed from the geometry, not tuned), so our robot keeps the paper's loop gain Kp eta"
duration_s: 14.0
gains: steering
controller: {gait: trot, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 4.0e-5, ki_m_per_deg_s: 5.0e-7, kd_m_s_per_deg: 1.0e-9,
             turn_efficiency: sliding_diagonal}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0], [2.0, 30.0], [4.0, 60.0], [6.0, 90.0], [8.0, 120.0],
                     [10.0, 150.0], [12.0, 180.0]]
