description: 'Beyond the paper: the run of open-pace-quintic in the pace gait and gains that `pliobot-study
  design` found (trial 20 of design-pace-piezo, worst search margin +0.278; docs/studies/design-pace-piezo.md)'
duration_s: 5.0
controller: {gait: pace, trajectory: quintic, frequency_hz: 48.26980226150146, lift_m: 0.0008395581138144745,
  swing_fraction: 0.25967410092949095, retraction_ratio: 0.22219784506552825, landing_fraction: 0.2040435275653923,
  landing_height_ratio: 0.22653184141529603, start_phase: 0.525552556532242, kp_m_per_deg: 0.00022021367407344783,
  ki_m_per_deg_s: 1.1145615149058828e-05, kd_m_s_per_deg: 2.1076138750105727e-10, turn_efficiency: 0.4963441380779365}
mission: {mode: open_loop, left_step_m: 0.002, right_step_m: 0.002}
