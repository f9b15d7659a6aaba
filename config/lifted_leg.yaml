# One leg lifted, as an independent pybullet closed-chain model (pliobot_sim/validation/lifted_leg.py):
# the body held fixed, the foot off the ground, gravity on. Only the numerical settings of that
# model live here; its physics (geometry, masses, hinges, piezo) comes from leg.yaml, hinges.yaml
# and piezo.yaml, the same files leg_dynamics (the Lagrangian it is checked against) reads.
# Two actuator cases: `piezo` (each slider on the piezo's series spring) and `free` (no actuator
# force: the Table 3 hinges and gravity alone hold the leg).
/**:
  ros__parameters:
    lifted_leg:
      solver:
        solver_iterations: 100           # 2x the least that converged; see docs/decisions.md#lifted-leg-solver
        constraint_erp: 0.2              # assumed: Bullet's default; see docs/decisions.md#lifted-leg-solver
        constraint_max_force_n: 10.0     # assumed: far above the leg's loads; see docs/decisions.md#lifted-leg-solver
        min_inertia_kg_m2: 1.0e-16       # assumed: 1e-5 of the least link's; see docs/decisions.md#lifted-leg-solver
      piezo:
        physics_dt_s: 1.0e-5             # omega dt = 0.039 at 625 Hz; see docs/decisions.md#lifted-leg-piezo
        probe_force_n: 1.0e-4            # assumed: deflects 1e-3 of the leg; see docs/decisions.md#lifted-leg-piezo
        settle_damping_n_s_per_m: 1.8    # assumed: ~1/2 of critical; see docs/decisions.md#lifted-leg-piezo
        settle_time_s: 12.0e-3           # >= 20 damped time constants; see docs/decisions.md#lifted-leg-piezo
        record_time_s: 60.0e-3           # 35 periods of the first mode; see docs/decisions.md#lifted-leg-piezo
      free:
        physics_dt_s: 1.0e-4             # omega dt = 0.025 at 40 Hz; see docs/decisions.md#lifted-leg-free
        probe_force_n: 4.0e-7            # assumed: 23 um fore-aft deflection; see docs/decisions.md#lifted-leg-free
        settle_damping_n_s_per_m: 0.06   # assumed: ~1/2 of critical at 19 Hz; see docs/decisions.md#lifted-leg-free
        settle_time_s: 0.4               # >= 20 damped time constants; see docs/decisions.md#lifted-leg-free
        record_time_s: 1.0               # 19 periods of the 19 Hz mode; see docs/decisions.md#lifted-leg-free
