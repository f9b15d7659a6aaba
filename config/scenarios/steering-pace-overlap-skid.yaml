description: "Beyond the paper, both changes: multi-angle steering (paper Fig. 33: psi_ref 0 -> 180 deg in 30 deg steps, the paper's steering gains) in pace with overlapping stances (swing_fraction 0.3, as steering-pace-overlap) and Eq. 48 corrected for the feet's sideways slide (turn_efficiency sliding_diagonal, as steering-trot-skid: four feet sliding with equal loads turn at the same eta = L^2 / (L^2 + W^2) as a diagonal pair, test_turning; the pace's two-foot phases turn by dynamics only, so eta is the four-foot phases' rate, not a fit)"
duration_s: 14.0
gains: steering
controller: {gait: pace, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 4.0e-5, ki_m_per_deg_s: 5.0e-7, kd_m_s_per_deg: 1.0e-9,
             swing_fraction: 0.3, turn_efficiency: sliding_diagonal}
mission:
  mode: yaw_schedule
  yaw_schedule_deg: [[0.0, 0.0], [2.0, 30.0], [4.0, 60.0], [6.0, 90.0], [8.0, 120.0],
                     [10.0, 150.0], [12.0, 180.0]]
