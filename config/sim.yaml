# pybullet simulation of PLioBot (pliobot_sim/simulator.py). Timing and solver settings; the
# physics of the robot lives in body.yaml, leg.yaml, hinges.yaml, piezo.yaml and contact.yaml.
/**:
  ros__parameters:
    sim:
      control_period_s: 0.001          # paper Section 2.3.2: fixed time step Ts = 1 ms
      substeps: 4                      # physics dt = 0.25 ms: contact spring omega dt <= 0.6 at landing loads, stick spring k dt^2 / m <= 0.2 (simulator.py); halving it changes the gait figures by < 2% (test_sim_walking)
      solver_iterations: 10            # assumed: Bullet solver iterations per sub-step; the simulated body has no joints or constraints for them to solve
      gravity_m_s2: 9.81               # standard gravity
      initial_x_m: 0.0                 # initial body position (world)
      initial_y_m: 0.0
      initial_yaw_rad: 0.0
      initial_clearance_m: 0.0         # assumed: feet start just touching the ground (sole at z = 0)
      settle_s: 0.0                    # assumed: reset() settles nothing unless asked
      leg_compliance: piezo            # piezo: each foot massless on the leg's stiffness through the piezo series spring (leg_dynamics.foot_stiffness('piezo'), 10.5 N/m fore-aft, 29 N/m vertical with lm = 0.4 mm); rigid: feet exactly on the kinematics
      stick_stiffness_n_per_m: 200.0   # assumed: per-corner tangential stick spring; stable for the sub-step (see simulator.py)
      stick_damping_n_s_per_m: 0.05    # assumed: per-corner stick damping, about 0.3 of critical for a 1/16 share of the robot's mass
      leg_damping_ratio: 0.2           # Kelvin-Voigt damper in parallel with each piezo-compliant leg spring, c = 2 zeta sqrt(k M / leg_damping_stance_feet) (= loss factor eta = 2 zeta of a hysteretic material at the body-on-legs modes). assumed: no published damping ratio or Q of a bimorph leg transmission was found (searched: Wood/Steltz/Fearing 2005 bimorph actuators, Doshi et al. on HAMR at resonance, HAMR leg models, Jafferis PZT bimorph Q; only titles/abstracts without a damping figure); 0.2 is the smallest zeta of the study (test/studies/bench_sensitivity.py and its lm = 0.4 mm sweep: 0, 0.05, 0.1, 0.2) at which every bounded trot scenario and both open-loop paces stay upright from three start yaws (0.1: pace-cycloid tips at 2.4 s; 0.05: 2 of 12 trot runs tip; 0: all tip): a choice made so that the gaits work, not a measured property
      leg_damping_stance_feet: 2       # the leg damper's m_eff = total mass / this: the walking gaits (trot, pace) stand on 2 feet, so zeta is the damping ratio of the body-on-two-legs modes (23 Hz fore-aft, 38 Hz vertical with lm = 0.4 mm)
      diverge_penetration_factor: 30.0 # a penetration beyond 30 d = 0.9 mm raises SimDivergedError. assumed: a tipped robot landing on a frame corner presses it ~0.3 mm in (its frame has no compliance), so 10 d flagged physics
      diverge_speed_m_s: 1.0           # a body speed beyond this (50x the gait's 0.16 m/s) raises SimDivergedError
      max_rate_m_per_s: 0.5            # rates beyond +-this are clamped and counted. assumed: 3x the controller's own 0.15 m/s rate limit (config/controller.yaml)
