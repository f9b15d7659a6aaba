"""The simulator's configuration: what `Simulator` and `pliobot-sim` read from config/.

Each part is a declared class (pliobot_msgs_py.params: one sentence and range per parameter, the
values in the files), and a run's `SimConfig` is built once, at start-up, from the files as they
are then: `SimConfig.from_config(**sim_overrides)` (sim.yaml fields changed) or
`sim_config_from_params(flat)`. It holds the run's timing and piezo, from which the values that
follow from them are computed (the control period, the legs' stroke limit). `SCHEMAS` lists the
sim node's parameter classes and prefixes, `default_parameters()` / `parameter_specs()` their
values (read from the files when called) and declarations, and `sim_config_from_params(flat)` /
`split_configs(flat)` turn flat parameters (what a node has declared, or a scenario's overrides
over the files) back into checked configurations. No ROS, no pybullet: the core loop and the
studies build their simulators from here.
"""

from __future__ import annotations

from dataclasses import dataclass

from pliobot_msgs_py.params import (
    config_files,
    declared_in,
    defaults,
    from_params,
    load_params,
    param,
    specs,
)
from pliobot_msgs_py.timing import TimingParams
from pliobot_sim.model.body import BodyParams
from pliobot_sim.model.contact import ContactParams
from pliobot_sim.model.hinge import HingeParams
from pliobot_sim.model.kinematics import LegGeometry, LegKinematics, stroke_limit_of
from pliobot_sim.model.leg_dynamics import LegDynamicsParams
from pliobot_sim.model.piezo import PiezoParams

NODE_NAME = "pliobot_sim"

LEG_COMPLIANCE = ("piezo", "rigid")


@dataclass(frozen=True)
@declared_in("sim", "sim")
class SimParams:
    """The engine's numerics, the start pose and the plant's own limits (config/sim.yaml, `sim`).

    The control period is the loop's one Ts (`SimConfig.timing`, pliobot_msgs_py.timing); gravity
    is the leg model's (`leg_dynamics.gravity_m_per_s2`), which the world shares.
    """

    substeps: int = param(
        "The physics steps per control period (physics dt = Ts / substeps).", 1, 10000
    )
    solver_iterations: int = param("Bullet's solver iterations per physics step.", 1, 10000)
    initial_x_m: float = param("The body's initial x in the world frame.")
    initial_y_m: float = param("The body's initial y in the world frame.")
    initial_yaw_rad: float = param("The body's initial yaw about the world z axis.")
    initial_clearance_m: float = param(
        "The neutral soles' initial height above the ground (negative: pressed in).", -1e-4, 0.05
    )
    settle_s: float = param("The time reset() steps with zero rates before it returns.", 0.0, 100.0)
    leg_compliance: str = param(
        "The leg model: each foot on its leg's piezo compliance, or exactly on the kinematics.",
        choices=LEG_COMPLIANCE,
    )
    stick_stiffness_n_per_m: float = param(
        "The tangential stick spring at each touching sole corner.", 0.0, 1e6, low_open=True
    )
    stick_damping_n_s_per_m: float = param(
        "The damper in parallel with each corner's stick spring.", 0.0, 1e3
    )
    leg_damping_ratio: float = param(
        "The damping ratio zeta of the damper in parallel with each compliant leg spring.",
        0.0,
        10.0,
    )
    leg_damping_stance_feet: int = param(
        "The feet n the leg damper assumes the body stands on (its effective mass M / n).", 1, 4
    )
    diverge_penetration_factor: float = param(
        "The penetration, in contact damping depths d, beyond which a run stops as diverged.",
        1.0,
        1e6,
    )
    diverge_speed_m_per_s: float = param(
        "The body speed beyond which a run stops as diverged.", 0.0, 1e3, low_open=True
    )
    rate_saturation_m_per_s: float = param(
        "The plant's saturation: each received actuator rate is clamped to +-this, and counted.",
        0.0,
        1e3,
        low_open=True,
    )


CONFIG_FILES = ("sim", "body", "leg", "hinges", "piezo", "contact", "timing")
"""The files a SimConfig is read from (config/<name>.yaml)."""


@dataclass
class SimConfig:
    """Everything the simulator reads from config/ (sim, body, leg, hinges, piezo, contact,
    timing): one run's configuration, built once (`from_config`, `sim_config_from_params`)."""

    sim: SimParams
    body: BodyParams
    leg_dynamics: LegDynamicsParams
    contact: ContactParams
    hinges: HingeParams
    piezo: PiezoParams
    kinematics: LegKinematics
    timing: TimingParams

    @property
    def control_period_s(self) -> float:
        """Ts, one simulator tick: the run's control period (`timing`)."""
        return self.timing.control_period_s

    @property
    def physics_dt_s(self) -> float:
        """The physics step, Ts / `sim.substeps`."""
        return self.timing.control_period_s / self.sim.substeps

    @classmethod
    def from_config(cls, **overrides) -> SimConfig:
        """From config/*.yaml as they are now; `overrides` are sim.yaml fields
        (e.g. substeps=10)."""
        flat = load_params(config_files(*CONFIG_FILES))
        flat.update({f"sim.{k}": v for k, v in overrides.items()})
        return sim_config_from_params(flat)


@dataclass(frozen=True)
@declared_in("nodes", "node", NODE_NAME)
class SimNodeConfig:
    """Node-level parameters (config/nodes.yaml, `pliobot_sim.node`)."""

    lockstep: bool = param(
        "Step only once the command answering the last state has arrived (deterministic)."
    )
    command_timeout_s: float = param(
        "The wall time a tick may wait for its command before the wait "
        "is reported (free-running: the actuators are held still).",
        0.0,
        3600.0,
        low_open=True,
    )
    real_time_factor: float = param(
        "The free-running pace when lockstep is off, in sim seconds per wall second.",
        0.0,
        1000.0,
        low_open=True,
    )
    duration_s: float = param(
        "The sim time at which the node stops stepping (0: run until stopped).", 0.0, 3600.0
    )
    min_state_subscribers: int = param(
        "Start once the actuator-state publisher has this many readers (controller, recorder).",
        0,
        100,
    )
    min_clock_subscribers: int = param(
        "Start once the /clock publisher also has this many readers (mission, recorder).", 0, 100
    )
    gui: bool = param("Show pybullet's GUI (needs a display).")
    recorder_window_ticks: int = param(
        "With a recorder: step at most this many ticks ahead of "
        "what it has recorded (0: no recorder to wait for).",
        0,
        90,
    )


SCHEMAS = (
    (SimParams, "sim"),
    (BodyParams, "body"),
    (LegGeometry, "leg"),
    (LegDynamicsParams, "leg_dynamics"),
    (HingeParams, "hinges"),
    (PiezoParams, "piezo"),
    (ContactParams, "contact"),
    (TimingParams, "timing"),
    (SimNodeConfig, "node"),
)
"""The sim node's parameters: each declared class and the prefix of its parameters."""


def default_parameters() -> dict:
    """Every parameter this node declares, with the values of the config files (read now)."""
    return {name: value for cls, prefix in SCHEMAS for name, value in defaults(cls, prefix).items()}


def parameter_specs() -> dict:
    """The declaration (sentence, range) of every parameter this node declares."""
    return {name: spec for cls, prefix in SCHEMAS for name, spec in specs(cls, prefix).items()}


def sim_config_from_params(flat: dict) -> SimConfig:
    """SimConfig from flat parameters (what the node has declared: every parameter of SCHEMAS
    but `node.*`), each section checked; a missing one is named."""
    piezo = from_params(PiezoParams, flat, "piezo")
    return SimConfig(
        sim=from_params(SimParams, flat, "sim"),
        body=from_params(BodyParams, flat, "body"),
        leg_dynamics=from_params(LegDynamicsParams, flat, "leg_dynamics"),
        contact=from_params(ContactParams, flat, "contact"),
        hinges=from_params(HingeParams, flat, "hinges"),
        piezo=piezo,
        kinematics=LegKinematics(from_params(LegGeometry, flat, "leg"), stroke_limit_of(piezo)),
        timing=from_params(TimingParams, flat, "timing"),
    )


def split_configs(params: dict) -> tuple[SimNodeConfig, SimConfig]:
    """The node's own settings and the simulator's config, each checked (refuses bad values
    before anything starts)."""
    node = from_params(
        SimNodeConfig, {k: v for k, v in params.items() if k.startswith("node.")}, "node"
    )
    physics = {k: v for k, v in params.items() if not k.startswith("node.")}
    return node, sim_config_from_params(physics)
