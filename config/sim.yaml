# pybullet simulation of PLioBot (pliobot_sim/simulator.py): the engine's numerics, the start pose
# and the plant's own limits. The control period is config/timing.yaml's, gravity leg.yaml's
# (`leg_dynamics`); the robot's physics lives in body, leg, hinges, piezo and contact.yaml.
/**:
  ros__parameters:
    sim:
      substeps: 4                      # assumed: physics dt 0.25 ms; see docs/decisions.md#substeps
      solver_iterations: 10            # assumed: the body has no constraints; see docs/decisions.md#substeps
      initial_x_m: 0.0                 # assumed: start at the world origin
      initial_y_m: 0.0                 # assumed: start at the world origin
      initial_yaw_rad: 0.0             # assumed: facing world x
      initial_clearance_m: 0.0         # assumed: feet start just touching the ground (sole at z = 0)
      settle_s: 0.0                    # assumed: reset() settles nothing unless asked
      leg_compliance: piezo            # feet on the legs' piezo compliance; see docs/decisions.md#leg-compliance
      stick_stiffness_n_per_m: 200.0   # assumed: stable at the sub-step; see docs/decisions.md#stick-friction
      stick_damping_n_s_per_m: 0.05    # assumed: ~1/4 of critical; see docs/decisions.md#stick-friction
      leg_damping_ratio: 0.2           # assumed: the least that walks; see docs/decisions.md#leg-damping-ratio
      leg_damping_stance_feet: 2       # the gaits stand on 2 feet; see docs/decisions.md#leg-damping-ratio
      diverge_penetration_factor: 30.0 # assumed: 30 d = 0.9 mm; see docs/decisions.md#diverge-limits
      diverge_speed_m_per_s: 1.0           # assumed: ~6x the fastest gait; see docs/decisions.md#diverge-limits
      rate_saturation_m_per_s: 0.5     # assumed: 3x the controller's limit; see docs/decisions.md#plant-rate-clamp
