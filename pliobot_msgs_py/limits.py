"""The stated bounds of the graph's inputs (docs/design.md section 6, "What a run refuses").

No ROS here, so the control law checks a scenario's path against the same numbers the
controller node checks a `/pliobot/path` message with.
"""

import math

MAX_PATH_POSES = 10_000
"""The most waypoints a path may have (nav_msgs/Path poses, a scenario's `waypoints_m`): at the
robot's ~1 cm/s a 10,000-point path is hours of walking at 1 mm spacing. A longer one is refused
before it is decoded (its length is read from the CDR bytes); guidance set-up is linear in it."""

PATH_EXTENT_M = 100.0
"""|x| and |y| of every waypoint at most this (m, world frame): four orders of magnitude beyond
any path in config/scenarios/, so only a corrupt or hostile path reaches it."""

YAW_SETPOINT_RANGE_RAD = (-math.pi, math.pi)
"""The yaw setpoints a controller takes (closed interval, rad): the mission wraps psi_ref into
[-pi, pi), so anything outside is refused as a malformed setpoint, not wrapped."""
