"""One control tick by mission mode: the measured state and the mission's setpoint -> 8 rates.

The controller node and the lab's core loop both answer a tick with

    measurement = Measurement.from_pose(stamp_ns, x_m, y_m, orientation_xyzw, actuator_position_m)
    rates = command(controller, measurement, setpoint).rates_m_per_s

with the setpoint of the tick's mode: `Setpoint.yaw(psi_ref)` (the PID on Eq. 49's error,
Eqs. 47-48), `Setpoint.open_loop(left_step_m, right_step_m)` (fixed steps), or
`Setpoint.path(guidance)` (pliobot_control.guidance.PathGuidance turns the measured pose into
psi_ref and a scale on S0; None, no valid path, holds the neutral stance). Time is the stamp of
the measured state (integer nanoseconds of sim time); nothing here reads a clock.

The yaw the controller uses is computed from the pose's quaternion here and nowhere else in the
data path. A yaw setpoint carries the stamp of the tick it is for (`Setpoint.yaw(psi_ref,
stamp_ns)`, as `/pliobot/yaw_setpoint` carries it, docs/design.md section 6), and `command`
refuses to pair it with the measurement of another tick; None (the default) is a setpoint for
whatever tick it is given, as a free-running controller uses the latest.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from pliobot_control.controller import LocomotionController
from pliobot_control.guidance import GuidanceOutput
from pliobot_control.mission import Setpoint as Setpoint  # what the mission asks of a tick
from pliobot_msgs_py.angles import yaw_from_quaternion


@dataclasses.dataclass(frozen=True, slots=True)
class Measurement:
    """The state of one tick as the controller reads it: the stamp, the planar pose (world
    frame, REP 103) and the eight actuator displacements (ACTUATOR_NAMES order, m)."""

    stamp_ns: int
    x_m: float
    y_m: float
    yaw_rad: float
    actuator_position_m: Sequence[float]

    @property
    def t_s(self) -> float:
        """The stamp in seconds, as the controller's gait and trajectory take it."""
        return self.stamp_ns * 1e-9

    @classmethod
    def from_pose(
        cls,
        stamp_ns: int,
        x_m: float,
        y_m: float,
        orientation_xyzw: Sequence[float],
        actuator_position_m: Sequence[float],
    ) -> Measurement:
        """The measurement of a pose whose orientation is a quaternion (x, y, z, w)."""
        return cls(
            int(stamp_ns), x_m, y_m, yaw_from_quaternion(*orientation_xyzw), actuator_position_m
        )


@dataclasses.dataclass(frozen=True, slots=True)
class Command:
    """A tick's answer: the rates held until the next tick, and the guidance's output in path
    mode (None otherwise, or while there is no path)."""

    rates_m_per_s: np.ndarray
    guidance: GuidanceOutput | None = None


def command(
    controller: LocomotionController, measurement: Measurement, setpoint: Setpoint
) -> Command:
    """Answer `measurement` with the rates `setpoint`'s mode asks of `controller`.

    Path mode: once the guidance is done (the final waypoint reached), and while there is no
    path, the controller holds the neutral stance. ValueError where a core refuses the tick
    (a non-finite pose, a foot target out of reach), or where the setpoint is stamped for
    another tick than the measurement."""
    if setpoint.stamp_ns is not None and setpoint.stamp_ns != measurement.stamp_ns:
        raise ValueError(
            f"setpoint stamped {setpoint.stamp_ns} ns answers another tick than the "
            f"measurement stamped {measurement.stamp_ns} ns"
        )
    t_s = measurement.t_s
    positions = measurement.actuator_position_m
    if setpoint.mode == "yaw":
        return Command(controller.update(t_s, measurement.yaw_rad, setpoint.yaw_rad, positions))
    if setpoint.mode == "open_loop":
        return Command(
            controller.update_open_loop(t_s, setpoint.left_step_m, setpoint.right_step_m, positions)
        )
    if setpoint.guidance is None:
        return Command(controller.hold_neutral(t_s, positions))
    out = setpoint.guidance.update(measurement.x_m, measurement.y_m, measurement.yaw_rad)
    if out.done:
        return Command(controller.hold_neutral(t_s, positions), out)
    base_step_m = controller.config.base_step_m * out.step_scale
    return Command(
        controller.update(
            t_s, measurement.yaw_rad, out.yaw_setpoint_rad, positions, base_step_m=base_step_m
        ),
        out,
    )
