description: 'Beyond the paper: the run of steering in the pace gait and gains that `pliobot-study design`
  found (trial 20 of design-pace-piezo, worst search margin +0.278; docs/studies/design-pace-piezo.md)'
duration_s: 14.0
gains: steering
controller: {gait: pace, trajectory: quintic, frequency_hz: 48.26980226150146, base_step_m: 0.0008380072787358325,
  kp_m_per_deg: 5.87236464195861e-05, ki_m_per_deg_s: 6.966009468161768e-07, kd_m_s_per_deg: 2.107613875010573e-09,
  lift_m: 0.0008395581138144745, swing_fraction: 0.25967410092949095, retraction_ratio: 0.22219784506552825,
  landing_fraction: 0.2040435275653923, landing_height_ratio: 0.22653184141529603, start_phase: 0.525552556532242,
  turn_efficiency: 0.4963441380779365}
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
