"""The graph's own per-tick message layouts, each laid out once (pliobot_msgs_py.cdr).

    from pliobot_msgs_py import graph_cdr

    data = graph_cdr.ODOM.encode(stamp_ns, pose, twist)     # what the sim sends
    fixed = graph_cdr.ACTUATOR_RATES.read(data)             # None: another layout

The sim sends CLOCK, ODOM, POSE, YAW, ACTUATOR_STATES and FOOT_CONTACTS, the controller
ACTUATOR_RATES and the mission YAW_SETPOINT in these layouts (frame ids `world` -> `base_link`,
the contract's actuator and foot names in their order); the readers (the controller, the sim,
pliobot_control.lab.recording) read them with one unpack and fall back to cdr's general readers
for any other layout the contract allows. The encoders hold no state, so one instance serves
every node of a process.
"""

from __future__ import annotations

from pliobot_msgs_py.cdr import (
    ClockCdr,
    Float64Cdr,
    JointStateCdr,
    OdometryCdr,
    PoseStampedCdr,
    Vector3StampedCdr,
)
from pliobot_msgs_py.names import ACTUATOR_NAMES, BASE_FRAME, FOOT_NAMES, WORLD_FRAME

CLOCK = ClockCdr()
"""/clock: the tick's sim time."""
ODOM = OdometryCdr(WORLD_FRAME, BASE_FRAME)
"""The body's pose and twist in `world`."""
POSE = PoseStampedCdr(WORLD_FRAME)
"""The body's pose in `world`."""
YAW = Float64Cdr()
"""The body's yaw (rad)."""
ACTUATOR_STATES = JointStateCdr(ACTUATOR_NAMES)
"""The eight actuators' displacements, rates and forces."""
FOOT_CONTACTS = JointStateCdr(FOOT_NAMES, ("position", "effort"))
"""Each foot's height (position) and normal force (effort)."""
ACTUATOR_RATES = JointStateCdr(ACTUATOR_NAMES, ("velocity",))
"""The controller's command: the eight displacement rates alone."""
YAW_SETPOINT = Vector3StampedCdr(WORLD_FRAME)
"""The mission's setpoint: (0, 0, psi_ref) in `world`."""
