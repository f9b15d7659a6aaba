description: 'Beyond the paper: the run of steering-trot in the trot gait and gains that `pliobot-study
  design` found (trial 67 of design-trot, worst search margin +0.072; docs/studies/design-trot.md)'
duration_s: 14.0
gains: steering
controller: {gait: trot, trajectory: quintic, frequency_hz: 32.37074219936992, base_step_m: 0.0007925491776917343,
  kp_m_per_deg: 9.162781438182425e-05, ki_m_per_deg_s: 5.258439233062279e-07, kd_m_s_per_deg: 1.7709848942530175e-10,
  lift_m: 0.0008429564574094739, swing_fraction: 0.23652958188187972, retraction_ratio: 0.2953518278059989,
  landing_fraction: 0.4257603149536489, landing_height_ratio: 0.3550908924283384, start_phase: 0.410535853769792,
  turn_efficiency: 0.866683488606004}
mission:
  mode: yaw_schedule
  yaw_schedule_deg:
  - [0.0, 0.0]
  - [2.0, 30.0]
  - [4.0, 60.0]
  - [6.0, 90.0]
  - [8.0, 120.0]
  - [10.0, 150.0]
  - [12.0, 180.0]
