# The control period Ts, shared by the whole loop: the simulator's tick, the controller's command
# hold time and the recorder's tick are this one value (pliobot_msgs_py.timing), which the runner
# gives each node as timing.control_period_s (a scenario may set it: sim: {timing: {...}}). SI.
/**:
  ros__parameters:
    timing:
      control_period_s: 0.001        # Ts, paper Section 2.3.2: fixed time step 0.001 s
