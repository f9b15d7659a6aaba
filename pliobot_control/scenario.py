"""Scenario files (`config/scenarios/<name>.yaml` or any path): what users copy and edit.

```yaml
duration_s: 12.0
controller: {gait: pace, trajectory: quintic, frequency_hz: 40.0, base_step_m: 0.001,
             kp_m_per_deg: 1.5e-4, ki_m_per_deg_s: 8.0e-6, kd_m_s_per_deg: 1.0e-10}
sim: {}                     # overrides of sim parameters (names as in config/*.yaml)
mission:
  mode: yaw_schedule        # yaw_schedule | yaw_rate | open_loop | path
  yaw_schedule_deg: [[0.0, 0.0], [3.0, 90.0]]   # [t_s, yaw_deg], each held until the next
```

Everything is checked before anything starts: unknown keys and out-of-range values are refused
with a `ScenarioError` naming the key. Controller overrides are checked by building the
controller's own config; sim overrides by the caller's validator (the sim's config). The file is
read by pliobot_msgs_py.yaml_files.read_yaml (UTF-8, at most 1 MB, nested at most 32 deep, no
aliases, YAML 1.2 numbers: `duration_s: 1e3` is 1000 s); an unknown name is answered with the
closest known ones. Every error is one line.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from pliobot_control.controller import GAIN_PROFILES, ControllerConfig
from pliobot_control.guidance import GuidanceConfig
from pliobot_control.mission import MODES as MODES  # the mission section, read here
from pliobot_control.mission import MissionSpec as MissionSpec
from pliobot_msgs_py.params import (
    CONFIG_DIR,
    ParameterError,
    config_files,
    from_params,
    load_params,
)
from pliobot_msgs_py.timing import TimingParams
from pliobot_msgs_py.yaml_files import read_yaml
from pliobot_sim.model import turning
from pliobot_sim.model.kinematics import LegKinematics

SCENARIO_DIR = CONFIG_DIR / "scenarios"
MAX_SCENARIO_BYTES = 64_000
"""The largest scenario file read (the project's are below 2 kB; a path of 2,000 waypoints, 46 kB,
fits and parses in 0.2 s here): a scenario is parsed by every node and checked point by point,
and a 0.64 MB one (3.7 s to parse alone) took a run 26-60 s to start."""
TOP_KEYS = ("description", "duration_s", "gains", "controller", "sim", "mission")


class ScenarioError(ValueError):
    """A scenario file is malformed; the message names the file and the key."""


SLIDING_DIAGONAL = "sliding_diagonal"
"""`controller.turn_efficiency: sliding_diagonal` in a scenario: eta from the robot's geometry,
pliobot_sim.model.turning.skid_efficiency(track, wheelbase), so it follows the scenario's body."""


def track_and_wheelbase_m(sim: Mapping[str, Any] | None = None) -> tuple[float, float]:
    """(L, W) of the robot with the sim overrides `sim` (flat names) over config/body.yaml: L
    twice the mounts' half track, W front minus rear mount x (the feet sit at the same offset
    from their mounts, so W is also the distance between front and rear feet)."""
    body = {**load_params(config_files("body")), **(sim or {})}
    return (
        2.0 * float(body["body.leg_mount_y_m"]),
        float(body["body.leg_mount_front_x_m"]) - float(body["body.leg_mount_rear_x_m"]),
    )


def leg_kinematics(sim: Mapping[str, Any] | None = None) -> LegKinematics:
    """The legs' kinematics with the sim overrides `sim` (flat leg.*, piezo.* names) over
    config/leg.yaml and config/piezo.yaml, as the sim and the controller build them."""
    return LegKinematics.from_config(
        {k: v for k, v in (sim or {}).items() if k.startswith(("leg.", "piezo."))}
    )


def timing(sim: Mapping[str, Any] | None = None) -> TimingParams:
    """The run's timing: config/timing.yaml with the sim overrides `sim` (flat timing.* names)."""
    return from_params(
        TimingParams, {**load_params(config_files("timing")), **(sim or {})}, "timing"
    )


def _controller_overrides(controller: Mapping[str, Any], sim: Mapping[str, Any]) -> dict:
    """The controller overrides as ControllerConfig takes them: `sliding_diagonal` resolved."""
    out = dict(controller)
    if out.get("turn_efficiency") == SLIDING_DIAGONAL:
        out["turn_efficiency"] = turning.skid_efficiency(*track_and_wheelbase_m(sim))
    return out


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    duration_s: float
    gains: str
    controller: Mapping[str, Any]  # overrides of ControllerConfig fields
    sim: Mapping[str, Any]  # overrides of sim parameters (flat dotted names)
    mission: MissionSpec
    description: str = ""
    path: Path | None = None

    def controller_config(self) -> ControllerConfig:
        """The controller's config: config/controller.yaml, the gain profile, the overrides
        (`turn_efficiency: sliding_diagonal` from this scenario's body geometry)."""
        return ControllerConfig.from_config(
            gains=self.gains, **_controller_overrides(self.controller, self.sim)
        )


def _short(value, limit: int = 60) -> str:
    """repr(value), cut to `limit` characters (an error stays one readable line)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def scenario_names() -> list[str]:
    """The names of the scenarios in config/scenarios/, sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def resolve(name_or_path: str | Path) -> Path:
    """A scenario name in config/scenarios/ or a path to a YAML file."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") and candidate.is_file():
        return candidate
    if candidate.is_file():
        raise ScenarioError(f"{candidate}: a scenario file ends in .yaml or .yml")
    if candidate.is_dir():
        raise ScenarioError(f"{candidate}: a directory, not a scenario file")
    named = SCENARIO_DIR / f"{name_or_path}.yaml"
    if "/" not in str(name_or_path) and named.is_file():
        return named
    names = scenario_names()
    close = difflib.get_close_matches(candidate.stem, names, n=3, cutoff=0.6)
    hint = f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""
    raise ScenarioError(
        f"no scenario {str(name_or_path)!r}: not a file, and not a name in "
        f"{SCENARIO_DIR}; {hint}known: {', '.join(names)}"
    )


def load_scenario(
    name_or_path: str | Path, validate_sim: Callable[[Mapping[str, Any]], Any] | None = None
) -> Scenario:
    """Read and check a scenario; `validate_sim(overrides)` raises on bad sim overrides."""
    path = resolve(name_or_path)
    try:
        document = read_yaml(path, "scenario", MAX_SCENARIO_BYTES)
    except ParameterError as error:
        raise ScenarioError(str(error).removeprefix("scenario ")) from None
    if not isinstance(document, Mapping):
        raise ScenarioError(f"{path}: the top level must be a mapping")
    return scenario_from_dict(document, name=path.stem, path=path, validate_sim=validate_sim)


def scenario_from_dict(
    document: Mapping[str, Any],
    name: str = "scenario",
    path: Path | None = None,
    validate_sim: Callable[[Mapping[str, Any]], Any] | None = None,
) -> Scenario:
    where = str(path) if path else name
    unknown = sorted(map(str, set(document) - set(TOP_KEYS)))
    if unknown:
        raise ScenarioError(
            f"{where}: unknown key(s) {', '.join(unknown)}; known: {', '.join(TOP_KEYS)}"
        )
    if "duration_s" not in document:
        raise ScenarioError(f"{where}: key 'duration_s' is required")
    duration = document["duration_s"]
    if (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not math.isfinite(duration)
        or not 0.0 < duration <= 3600.0
    ):
        raise ScenarioError(
            f"{where}: key 'duration_s' = {_short(duration)} must be a number in (0, 3600]"
        )
    gains = document.get("gains", "straight")
    if gains not in GAIN_PROFILES:
        raise ScenarioError(f"{where}: key 'gains' = {_short(gains)} is not one of {GAIN_PROFILES}")
    sections = {}
    for key in ("controller", "sim", "mission"):
        value = document.get(key) or {}
        if not isinstance(value, Mapping):
            raise ScenarioError(f"{where}: key '{key}' must be a mapping, got {_short(value)}")
        sections[key] = value
    controller = dict(sections["controller"])
    sim = _flatten(sections["sim"])
    try:
        mission = from_params(MissionSpec, _flatten(sections["mission"], "mission."), "mission")
        mission = mission.with_guidance(GuidanceConfig.from_config())
        ControllerConfig.from_config(
            gains=gains, **_controller_overrides(controller, sim)
        ).check_frequency(timing(sim).control_period_s)
        if validate_sim is not None:
            validate_sim(sim)
    except (ParameterError, TypeError, ValueError) as error:
        raise ScenarioError(f"{where}: {error}") from None
    if mission.mode == "open_loop" and "base_step_m" in controller:
        raise ScenarioError(
            f"{where}: key 'controller.base_step_m' has no effect in open_loop "
            "mode; set mission.left_step_m and mission.right_step_m"
        )
    description = document.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(
            f"{where}: key 'description' must be a string, got {type(description).__name__}"
        )
    return Scenario(
        name=name,
        duration_s=float(duration),
        gains=gains,
        controller=controller,
        sim=sim,
        mission=mission,
        description=description,
        path=path,
    )
