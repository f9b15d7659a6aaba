# One leg lifted, as an independent pybullet closed-chain model (pliobot_sim/validation/lifted_leg.py): the
# body held fixed, the foot off the ground, gravity on. Only the numerical settings of that model
# live here; its physics (geometry, masses, hinges, piezo) comes from leg.yaml, hinges.yaml and
# piezo.yaml, the same files leg_dynamics (the Lagrangian it is checked against) reads.
# Two actuator cases: `piezo` (each slider on the piezo's series spring, 6536 N/m) and `free`
# (no actuator force: the Table 3 hinges and gravity alone hold the leg).
/**:
  ros__parameters:
    lifted_leg:
      solver:
        solver_iterations: 100           # Bullet's sequential-impulse iterations for the 3 loop closures. Measured (python -m pliobot_sim.lifted_leg --sweep, piezo): 50, 100 and 300 give the same results (loops closed to < 3e-12 m); 30 leaves 1e-5 on K_xx, 10 leaves 0.54% (loops open 8e-9 m), 3 leaves 7%
        constraint_erp: 0.2              # assumed: Baumgarte error reduction per step of the loop closures (Bullet's default 0.2); 0.8 gives the same results (sweep)
        constraint_max_force_n: 10.0     # assumed: cap of each loop-closure force, far above the leg's loads (< 1 mN)
        min_inertia_kg_m2: 1.0e-16       # assumed: inertia floor for the sliders (point masses that only translate; a zero would make their spatial inertia singular). 1e-16 is 1e-5 of the smallest link's 1.6e-14
      piezo:
        physics_dt_s: 1.0e-5             # the stiffest mode is the leg on its piezo springs, 625 Hz: omega dt = 0.039; Bullet's semi-implicit Euler raises a frequency by about (omega dt)^2 / 24 = 6e-5 (measured +0.005-0.008%) (at the earlier lm = 0.8 mm, 1180 Hz, the sweep measured: 2.5e-6 s +0.001%, 1e-5 s +0.02%, 2.5e-5 s +0.12-0.14%, 1e-4 s +2.0-2.4%, 2.5e-4 s diverges)
        probe_force_n: 1.0e-4            # assumed: +-0.1 mN at the foot, 9.5 um fore-aft / 3.4 um vertical on 10.5 / 29 N/m (1e-3 of the 10 mm leg: the central difference's cubic error ~ 1e-6; the leg's own weight is 0.05 mN)
        settle_damping_n_s_per_m: 1.8    # assumed: viscous damper on each slider while settling only; about half the critical 2 sqrt(k_piezo m) = 3.6 N s/m for the leg's modal mass at the slider, k_piezo / omega^2 = 5.3e-4 kg (558 Hz)
        settle_time_s: 12.0e-3           # >= 20 time constants 1 / (zeta omega) = 0.55 ms of the damped settle: residual < 1e-8 of the probe deflection
        record_time_s: 60.0e-3           # undamped free vibration: 35 periods of the first mode; spectrum bin 17 Hz against the modes' 67 Hz split, peak interpolated to < 1 Hz
      free:
        physics_dt_s: 1.0e-4             # no piezo spring: the fastest mode is 40 Hz (omega dt = 0.025, frequency shift 3e-5); measured, the loops stay closed to < 3e-12 m at this step
        probe_force_n: 4.0e-7            # assumed: +-0.4 uN at the foot, 23 um fore-aft / 8 um vertical on the hinges' 0.03-0.09 N/m (the leg's own weight, 50 uN, sags it 96 um at the actuator; cubic error ~ (23 um / 10 mm)^2 = 5e-6, measured 4e-6)
        settle_damping_n_s_per_m: 0.06   # assumed: slider damper while settling; about half of critical for the 19 Hz mode (modal stiffness ~7 N/m at the actuator, mass ~4.5e-4 kg)
        settle_time_s: 0.4               # >= 20 time constants (~16 ms) of the slower-damped mode
        record_time_s: 1.0               # 19 periods of the 19 Hz mode; spectrum bin 1 Hz separates it from the 42 Hz mode
