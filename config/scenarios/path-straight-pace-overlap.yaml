description: "Beyond the paper, both: the 0.8 m straight line of path-straight followed with position feedback, in pace with overlapping stances (swing_fraction 0.3, as straight-pace-overlap, whose yaw-only run drifts sideways); pace walks at S / (0.7 T) = 5.7 cm/s, so the run is longer than path-straight's"
duration_s: 16.0
gains: straight
controller: {gait: pace, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 1.5e-4, ki_m_per_deg_s: 8.0e-6, kd_m_s_per_deg: 1.0e-10,
             swing_fraction: 0.3}
mission:
  mode: path
  waypoints_m: [[0.0, 0.0], [0.8, 0.0]]
