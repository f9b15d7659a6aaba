# Node-level parameters of the ROS 2 graph (the physics and controller constants live in the
# other config files). Wall times only time reports; no wall time stands in for an input in lockstep.
pliobot_sim:
  ros__parameters:
    node:
      lockstep: true               # step on each tick's answer; see docs/decisions.md#lockstep
      command_timeout_s: 2.0       # wall time a tick waits for its command before the wait is reported (free-running: held still)
      real_time_factor: 1.0        # free-running pace when lockstep is false (sim s per wall s)
      duration_s: 0.0              # stop stepping at this sim time; 0 = run until stopped
      min_state_subscribers: 1     # the controller reads the states; see docs/decisions.md#readiness
      min_clock_subscribers: 0     # /clock readers to wait for (mission); see docs/decisions.md#readiness
      gui: false                   # pybullet GUI (needs a display)
      recorder_window_ticks: 0     # no recorder; pliobot-run --record sets 50, see docs/decisions.md#recorder-handshake
pliobot_controller:
  ros__parameters:
    node:
      mode: yaw                    # yaw | open_loop | path
      left_step_m: 0.0             # open_loop: legs 3, 4 step amplitude
      right_step_m: 0.0            # open_loop: legs 1, 2 step amplitude
      pair_setpoints: true         # answer each tick with the setpoint stamped for it (deterministic)
      setpoint_timeout_s: 2.0      # wall time a tick waits for its setpoint before the wait is reported
      state_timeout_s: 2.0         # wall time without a state before the silence is reported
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
      scenario_file: ""            # none; pliobot-run sets the scenario it runs (kept in the file's metadata)
      await_topics: ""             # empty: subscribe to everything at once
pliobot_state_publisher:
  ros__parameters:
    node:
      tf_rate_hz: 50.0             # /tf per second of sim time, a viewer's redraw rate (robot_state_publisher: 20)
