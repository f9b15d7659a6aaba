description: 'Beyond the paper: the run of straight-trot in the trot gait and gains that `pliobot-study
  design` found (trial 67 of design-trot, worst search margin +0.072; docs/studies/design-trot.md)'
duration_s: 10.0
gains: straight
controller: {gait: trot, trajectory: quintic, frequency_hz: 32.37074219936992, base_step_m: 0.0007925491776917343,
  kp_m_per_deg: 0.00034360430393184086, ki_m_per_deg_s: 8.413502772899647e-06, kd_m_s_per_deg: 1.7709848942530176e-11,
  lift_m: 0.0008429564574094739, swing_fraction: 0.23652958188187972, retraction_ratio: 0.2953518278059989,
  landing_fraction: 0.4257603149536489, landing_height_ratio: 0.3550908924283384, start_phase: 0.410535853769792,
  turn_efficiency: 0.866683488606004}
mission:
  mode: yaw_schedule
  yaw_schedule_deg:
  - [0.0, 0.0]
