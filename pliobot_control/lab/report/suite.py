"""Which scenarios the report runs and in which leg models, and the mirror runs (through the
cores); graph_child.run_suite runs the scenarios through the node graph.

    mirror = mirror_run("open-trot-quintic", 0.2)             # the gait started on the other pair

A scenario chooses its leg model by name, `sim: {sim: {leg_compliance: rigid}}` (the config's
default, `piezo`, otherwise); the report runs every scenario in each of LEG_MODELS, through the
graph for GRAPH_LEG_MODELS (graph_child.run_suite: the scenario written with its leg model named,
DIR/NAME.LEG.yaml, and recorded to DIR/NAME.LEG.mcap) and through the cores for the others.

`mirror_run` is the one measurement of the report that no recording holds: a scenario whose
setpoint is its own mirror image, run twice through the cores with the gait started half a
period apart, which for a mirror-symmetric robot must walk mirror images.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pliobot_control.dispatch import Measurement, command
from pliobot_control.lab.core_loop import NS_PER_S, controller_for, simulator
from pliobot_control.lab.design import designed_suite
from pliobot_control.mission import MissionCore
from pliobot_control.scenario import load_scenario
from pliobot_msgs_py.angles import yaw_from_quaternion

PAPER_SUITE = (
    "open-pace-quintic",
    "open-pace-cycloid",
    "open-trot-quintic",
    "open-trot-cycloid",
    "turn-left",
    "turn-right",
    "turn-in-place",
    "straight",
    "steering",
    "square",
    "circle",
)
TROT_SUITE = (
    "straight-trot",
    "steering-trot",
    "square-trot",
    "circle-trot",
    "turn-left-trot",
    "turn-right-trot",
    "turn-in-place-trot",
)
"""The closed-loop runs and the turns again in trot: our assumed robot rocks in the paper's pace
gait (no double support) and is steadier in trot."""
BEYOND_SUITE = (
    "steering-trot-skid",
    "straight-pace-overlap",
    "steering-pace-overlap",
    "steering-pace-overlap-skid",
    "square-pace-overlap",
    "path-straight",
    "path-straight-pace-overlap",
    "path-square",
    "path-circle",
)
"""Beyond the paper: the skid-corrected allocation, pace with overlapping stances
(swing_fraction < 1/2, pliobot_sim.model.pace), and closing the loop on position."""
DESIGNED_SUITE = designed_suite()
"""Beyond the paper: the gaits `pliobot-study design` found (pliobot_control.lab.design), trot's
and pace's, each with at least its clearance floor of swing clearance, run by run."""
SUITE = PAPER_SUITE + TROT_SUITE + BEYOND_SUITE + DESIGNED_SUITE

LEG_MODELS = ("piezo", "rigid")
"""The leg models every report run is made in, by their `sim.leg_compliance` names: `piezo`, the
piezo's series spring seen at each foot with its assumed damping (docs/model.md 4.1), and
`rigid`, the paper's Adams model (Section 3.1: prismatic actuators driven exactly, the contact
law the only compliance; docs/model.md 4.2)."""
LEG_MODEL_TITLES = {"piezo": "compliant legs (piezo)", "rigid": "rigid legs (the paper's)"}
GRAPH_LEG_MODELS = ("piezo",)
"""The leg models whose report runs go through the node graph (recorded, the graph judged from
its recordings). The others' runs are the robustness study's unperturbed core runs (the graph's
ticks bit for bit, test_core_loop; stopped 50 ms after a tip-over): with rigid legs most
scenarios tip over in their first second, and a graph run would spend the rest of its duration
simulating a robot on its back."""

MIRROR_RUNS = (("open-trot-quintic", 0.2), ("straight-pace-overlap", 2.0))
"""(scenario, sim seconds) the report mirrors: open-loop trot over the start, before its chaos
can grow the rounding errors, and the overlapping pace's steady drift."""


@dataclasses.dataclass(frozen=True)
class Mirror:
    """Two runs of a scenario, the second with the gait started on the other pair: how far the
    second is from the first's mirror image (x, z equal; y, yaw opposite), over `duration_s`."""

    scenario: str
    duration_s: float
    position_error_m: float  # max over the ticks of |x_a - x_b|, |y_a + y_b|, |z_a - z_b|
    yaw_error_rad: float  # max over the ticks of |yaw_a + yaw_b|
    sideways_m: float  # max |y_a|: how far there was to mirror
    yaw_excursion_rad: float  # max |yaw_a|


def mirror_run(name: str, duration_s: float, leg_model: str | None = None) -> Mirror:
    """Run `name` through the cores twice for `duration_s` (in `leg_model`, or the scenario's),
    the controller's clock shifted by half a gait period in the second run (its gait starts on
    the other pair), and compare the second with the first's mirror image. The scenario's
    setpoint must be its own mirror image (psi_ref = 0, or equal open-loop steps): ValueError
    otherwise."""
    scenario = dataclasses.replace(load_scenario(name), duration_s=duration_s)
    if leg_model is not None:
        scenario = dataclasses.replace(
            scenario, sim={**scenario.sim, "sim.leg_compliance": leg_model}
        )
    mission = MissionCore(scenario.mission, duration_s)
    spec = scenario.mission
    symmetric = (spec.mode == "open_loop" and spec.left_step_m == spec.right_step_m) or (
        spec.mode == "yaw_schedule" and all(yaw == 0.0 for _, yaw in spec.yaw_schedule_deg)
    )
    if not symmetric:
        raise ValueError(f"scenario {name!r}: its setpoint is not its own mirror image")
    config = scenario.controller_config()
    shift_ns = round(0.5 * NS_PER_S / config.frequency_hz)
    poses = []
    for start_ns in (0, shift_ns):
        with simulator(scenario.sim) as sim:
            state = sim.reset()
            ts_ns = round(sim.config.control_period_s * NS_PER_S)
            controller = controller_for(config, sim.config)
            rows = []
            for _ in range(round(duration_s / sim.config.control_period_s)):
                measurement = Measurement.from_pose(
                    start_ns + state.tick * ts_ns,
                    float(state.position_m[0]),
                    float(state.position_m[1]),
                    state.orientation_xyzw.tolist(),
                    state.actuator_position_m.tolist(),
                )
                setpoint = mission.setpoint(measurement.t_s)
                state = sim.step(command(controller, measurement, setpoint).rates_m_per_s)
                rows.append(
                    [*state.position_m, yaw_from_quaternion(*state.orientation_xyzw.tolist())]
                )
        poses.append(np.array(rows))
    a, b = poses
    mirrored = b * np.array([1.0, -1.0, 1.0, -1.0])
    return Mirror(
        name,
        duration_s,
        float(np.abs(a[:, :3] - mirrored[:, :3]).max()),
        float(np.abs(a[:, 3] - mirrored[:, 3]).max()),
        float(np.abs(a[:, 1]).max()),
        float(np.abs(a[:, 3]).max()),
    )


def mirror_runs(runs=MIRROR_RUNS, leg_models=LEG_MODELS) -> dict[str, dict[str, Mirror]]:
    """`mirror_run` of each (scenario, seconds) in each leg model: {leg model: {scenario: ...}}."""
    return {
        leg: {name: mirror_run(name, seconds, leg) for name, seconds in runs} for leg in leg_models
    }
