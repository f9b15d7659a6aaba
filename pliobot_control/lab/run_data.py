"""A run as arrays, in SI units and sim seconds: what the metrics and the judge read.

    run = pliobot_control.lab.recording.load_run("out/straight.mcap")   # from a recording
    run = core_run.to_run_data()                                        # from a core run

Numpy only: the core loop builds it without ROS.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pliobot_msgs_py.names import ACTUATOR_NAMES, FOOT_NAMES

DIAGNOSTIC_LEVELS = ("OK", "WARN", "ERROR", "STALE")
"""diagnostic_msgs/DiagnosticStatus levels 0..3, the keys of `RunData.diagnostics_by_level`."""


@dataclasses.dataclass(frozen=True)
class RunData:
    """A run as arrays (recorded, or from a core run), each time axis in sim seconds.

    Odometry: `t_s` (header.stamp), `x_m`, `y_m`, `z_m`, `yaw_rad` (wrapped, as published),
    `tilt_rad` (angle between the body's z axis and the world's, from the orientation).
    Setpoints: `setpoint_t_s` (log time, which the recorder sets to sim time), `yaw_setpoint_rad`.
    Commands: `rates_t_s` (header.stamp), `actuator_rates_m_per_s` (N x 8, ACTUATOR_NAMES order).
    Actuators: `states_t_s` (header.stamp), `actuator_position_m` (M x 8, ACTUATOR_NAMES order),
    what the sim reports the actuators did (empty if /pliobot/actuator_states was not recorded).
    Feet: `contacts_t_s` (header.stamp), `foot_normal_force_n` (M x 4, FOOT_NAMES order: the
    ground's normal force, 0 when the foot does not touch) and `foot_height_m` (M x 4, sole
    centre above the ground), empty if /pliobot/foot_contacts was not recorded.
    `path_xy_m` (K x 2): the last recorded /pliobot/path, empty if none was recorded.
    `diagnostics_by_level`: how many DiagnosticStatus entries of each level were recorded.
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    yaw_rad: np.ndarray
    tilt_rad: np.ndarray = None
    setpoint_t_s: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    yaw_setpoint_rad: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    rates_t_s: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    actuator_rates_m_per_s: np.ndarray = dataclasses.field(
        default_factory=lambda: np.empty((0, len(ACTUATOR_NAMES)))
    )
    path_xy_m: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 2)))
    states_t_s: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    actuator_position_m: np.ndarray = dataclasses.field(
        default_factory=lambda: np.empty((0, len(ACTUATOR_NAMES)))
    )
    contacts_t_s: np.ndarray = dataclasses.field(default_factory=lambda: np.empty(0))
    foot_normal_force_n: np.ndarray = dataclasses.field(
        default_factory=lambda: np.empty((0, len(FOOT_NAMES)))
    )
    foot_height_m: np.ndarray = dataclasses.field(
        default_factory=lambda: np.empty((0, len(FOOT_NAMES)))
    )
    diagnostics_by_level: dict = dataclasses.field(
        default_factory=lambda: {level: 0 for level in DIAGNOSTIC_LEVELS}
    )
    source: str = ""

    def __post_init__(self):
        n = len(self.t_s)
        if self.tilt_rad is None:  # frozen: set the default through object.__setattr__
            object.__setattr__(self, "tilt_rad", np.zeros(n))
        for name in ("x_m", "y_m", "z_m", "yaw_rad"):
            if len(getattr(self, name)) != n:
                raise ValueError(
                    f"RunData: '{name}' has {len(getattr(self, name))} samples, 't_s' has {n}"
                )
        if len(self.setpoint_t_s) != len(self.yaw_setpoint_rad):
            raise ValueError("RunData: 'setpoint_t_s' and 'yaw_setpoint_rad' differ in length")
        if len(self.states_t_s) != len(self.actuator_position_m):
            raise ValueError("RunData: 'states_t_s' and 'actuator_position_m' differ in length")
        for name in ("foot_normal_force_n", "foot_height_m"):
            if len(getattr(self, name)) != len(self.contacts_t_s):
                raise ValueError(f"RunData: 'contacts_t_s' and '{name}' differ in length")

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self.t_s) else 0.0
