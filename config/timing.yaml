# The control period Ts, shared by the whole loop: the simulator's tick and the controller's
# command hold time read this one value (pliobot_msgs_py.timing). SI units.
/**:
  ros__parameters:
    timing:
      control_period_s: 0.001        # Ts, paper Section 2.3.2: fixed time step 0.001 s
