"""The simulator's configuration: what `Simulator` and `pliobot-sim` read from config/.

`SimConfig.from_config()` builds the simulator's configuration from the parameter files;
`default_parameters()` is every parameter the sim node declares (flat dotted names, the files'
values), and `sim_config_from_params(flat)` / `split_configs(flat)` turn flat parameters (what a
node has declared, or a scenario's overrides) back into checked configurations. No ROS, no
pybullet: the core loop and the studies build their simulators from here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from pliobot_msgs_py.params import (ParameterError, config_files, from_params, load_params, require_range,
                                    section)
from pliobot_sim.model import contact as contact_law
from pliobot_sim.model import hinge as hinge_model
from pliobot_sim.model import piezo as piezo_model
from pliobot_sim.model.kinematics import LegKinematics
from pliobot_sim.model.body import BodyParams, LinkMassParams, load_body_params, load_link_mass_params

NODE_NAME = "pliobot_sim"

LEG_COMPLIANCE = ("piezo", "rigid")


@dataclass(frozen=True)
class SimParams:
    """config/sim.yaml, section `sim`."""

    control_period_s: float = 0.001
    substeps: int = 4
    solver_iterations: int = 10
    gravity_m_s2: float = 9.81
    initial_x_m: float = 0.0
    initial_y_m: float = 0.0
    initial_yaw_rad: float = 0.0
    initial_clearance_m: float = 0.0
    settle_s: float = 0.0
    leg_compliance: str = "piezo"
    stick_stiffness_n_per_m: float = 200.0
    stick_damping_n_s_per_m: float = 0.05
    leg_damping_ratio: float = 0.0
    leg_damping_stance_feet: int = 2
    diverge_penetration_factor: float = 30.0
    diverge_speed_m_s: float = 1.0
    max_rate_m_per_s: float = 0.5

    def __post_init__(self):
        require_range("sim.control_period_s", self.control_period_s, 1e-5, 0.1)
        require_range("sim.substeps", self.substeps, 1, 10000)
        require_range("sim.solver_iterations", self.solver_iterations, 1, 10000)
        require_range("sim.gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)
        require_range("sim.initial_clearance_m", self.initial_clearance_m, -1e-4, 0.05)
        require_range("sim.settle_s", self.settle_s, 0.0, 100.0)
        if self.leg_compliance not in LEG_COMPLIANCE:
            raise ParameterError(f"parameter 'sim.leg_compliance' = {self.leg_compliance!r} is not one of "
                                 f"{LEG_COMPLIANCE}")
        require_range("sim.stick_stiffness_n_per_m", self.stick_stiffness_n_per_m, 0.0, 1e6, low_open=True)
        require_range("sim.stick_damping_n_s_per_m", self.stick_damping_n_s_per_m, 0.0, 1e3)
        require_range("sim.leg_damping_ratio", self.leg_damping_ratio, 0.0, 10.0)
        require_range("sim.leg_damping_stance_feet", self.leg_damping_stance_feet, 1, 4)
        require_range("sim.diverge_penetration_factor", self.diverge_penetration_factor, 1.0, 1e6)
        require_range("sim.diverge_speed_m_s", self.diverge_speed_m_s, 0.0, 1e3, low_open=True)
        require_range("sim.max_rate_m_per_s", self.max_rate_m_per_s, 0.0, 1e3, low_open=True)

    @property
    def physics_dt_s(self) -> float:
        return self.control_period_s / self.substeps


@dataclass
class SimConfig:
    """Everything the simulator reads from config/ (sim, body, leg, hinges, piezo, contact)."""

    sim: SimParams = field(default_factory=SimParams)
    body: BodyParams = field(default_factory=BodyParams)
    link_masses: LinkMassParams | None = None
    contact: contact_law.ContactParams = field(default_factory=contact_law.ContactParams)
    hinges: hinge_model.HingeParams = field(default_factory=hinge_model.HingeParams)
    piezo: piezo_model.PiezoParams | None = None
    kinematics: LegKinematics | None = None

    def __post_init__(self):
        if self.link_masses is None:
            self.link_masses = load_link_mass_params()
        if self.piezo is None:
            self.piezo = piezo_model.load_piezo_params()
        if self.kinematics is None:
            self.kinematics = LegKinematics.from_config()

    @classmethod
    def from_config(cls, **overrides) -> "SimConfig":
        """From config/*.yaml; `overrides` are sim.yaml fields (e.g. substeps=10)."""
        sim_params = from_params(SimParams, load_params(config_files("sim")), "sim")
        if overrides:
            sim_params = SimParams(**{**sim_params.__dict__, **overrides})
        return cls(sim=sim_params, body=load_body_params(), link_masses=load_link_mass_params(),
                   contact=contact_law.load_contact_params(), hinges=hinge_model.load_hinge_params(),
                   piezo=piezo_model.load_piezo_params(), kinematics=LegKinematics.from_config())


@dataclasses.dataclass(frozen=True)
class SimNodeConfig:
    """Node-level parameters (config/nodes.yaml, `pliobot_sim.node`)."""

    lockstep: bool = True
    command_timeout_s: float = 2.0        # wall time to wait for a tick's command
    real_time_factor: float = 1.0         # free-running pace (sim s per wall s)
    duration_s: float = 0.0               # stop stepping at this sim time; 0 = run forever
    min_state_subscribers: int = 1        # start once this many readers of actuator_states match
    min_clock_subscribers: int = 0        # ... and this many of /clock (the mission)
    gui: bool = False

    def __post_init__(self):
        require_range("node.command_timeout_s", self.command_timeout_s, 0.0, 3600.0, low_open=True)
        require_range("node.real_time_factor", self.real_time_factor, 0.0, 1000.0, low_open=True)
        require_range("node.duration_s", self.duration_s, 0.0, 3600.0)
        require_range("node.min_state_subscribers", self.min_state_subscribers, 0, 100)
        require_range("node.min_clock_subscribers", self.min_clock_subscribers, 0, 100)


SIM_CONFIG_FILES = ("sim", "body", "leg", "hinges", "piezo", "contact")


def default_parameters() -> dict:
    """Every parameter this node declares, with the values of the config files."""
    params = load_params(config_files(*SIM_CONFIG_FILES, "nodes"), NODE_NAME)
    node_defaults = {f"node.{f.name}": f.default for f in dataclasses.fields(SimNodeConfig)}
    return {**node_defaults, **params}


def sim_config_from_params(flat: dict) -> SimConfig:
    """SimConfig from flat parameters (what the node has declared), each section checked."""
    link = {k: v for k, v in section(flat, "leg_dynamics").items()
            if k in {f.name for f in dataclasses.fields(LinkMassParams)}}
    return SimConfig(
        sim=from_params(SimParams, flat, "sim"),
        body=from_params(BodyParams, flat, "body"),
        link_masses=from_params(LinkMassParams, link),
        contact=from_params(contact_law.ContactParams, flat, "contact"),
        hinges=from_params(hinge_model.HingeParams, flat, "hinges"),
        piezo=from_params(piezo_model.PiezoParams, flat, "piezo"),
        kinematics=LegKinematics.from_config({k: v for k, v in flat.items()
                                              if k.startswith("leg.")}),
    )


def split_configs(params: dict) -> tuple[SimNodeConfig, SimConfig]:
    """The node's own settings and the simulator's config, each checked (refuses bad values
    before anything starts)."""
    node = from_params(SimNodeConfig, {k: v for k, v in params.items() if k.startswith("node.")},
                       "node")
    physics = {k: v for k, v in params.items() if not k.startswith("node.")}
    return node, sim_config_from_params(physics)
