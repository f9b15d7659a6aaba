# Node-level parameters of the ROS 2 graph (the physics and controller constants live in the
# other config files). Wall times are timeouts only; no result depends on them in lockstep.
pliobot_sim:
  ros__parameters:
    node:
      lockstep: true               # step on each tick's answer; see docs/decisions.md#lockstep
      command_timeout_s: 2.0       # wall time before the sim holds the actuators still and reports
      real_time_factor: 1.0        # free-running pace when lockstep is false (sim s per wall s)
      duration_s: 0.0              # stop stepping at this sim time; 0 = run until stopped
      min_state_subscribers: 1     # the controller reads the states; see docs/decisions.md#readiness
      min_clock_subscribers: 0     # /clock readers to wait for (mission); see docs/decisions.md#readiness
      gui: false                   # pybullet GUI (needs a display)
      recorder_window_ticks: 0     # pliobot-run --record sets 50: below the writers' depth 100, so nothing can be lost; see docs/design.md section 6
pliobot_controller:
  ros__parameters:
    node:
      mode: yaw                    # yaw | open_loop | path
      left_step_m: 0.0             # open_loop: legs 3, 4 step amplitude
      right_step_m: 0.0            # open_loop: legs 1, 2 step amplitude
      pair_setpoints: true         # take the mission's setpoint of each tick (deterministic)
      setpoint_timeout_s: 2.0      # wall time to wait for it before using the latest
      state_timeout_s: 2.0         # wall time without state before commanding zero rates
      initial_yaw_setpoint_rad: 0.0
      closed_path: false           # path mode: an open path unless the scenario closes it
      min_rates_subscribers: 1     # the sim reads the rates; a recorder adds one
pliobot_mission:
  ros__parameters:
    node:
      scenario: straight           # a name in config/scenarios/ or a path
      min_setpoint_subscribers: 1  # the controller reads the setpoints; a recorder adds one
pliobot_recorder:
  ros__parameters:
    node:
      output_path: out/run.mcap    # relative to the working directory
      await_topics: ""             # empty: subscribe to everything at once
