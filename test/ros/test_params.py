"""The parameter-file loader that cores and nodes share, and the one declaration per parameter."""

import dataclasses
import re
from dataclasses import dataclass

import pytest
import yaml

from pliobot_control.controller import ControllerConfig, PlantLimits
from pliobot_control.controller_params import ControllerNodeConfig
from pliobot_control.guidance import GuidanceConfig
from pliobot_control.mission_node import MissionNodeConfig
from pliobot_msgs_py import params as params_module
from pliobot_msgs_py import yaml_files
from pliobot_msgs_py.params import (
    CONFIG_DIR,
    FROM_FILES,
    ParameterError,
    Spec,
    config_files,
    declared_in,
    defaults,
    from_params,
    load,
    load_params,
    param,
    require_range,
    section,
    spec_of,
    specs,
)
from pliobot_msgs_py.recorder_node import RecorderNodeConfig
from pliobot_msgs_py.timing import TimingParams
from pliobot_sim.config import SimConfig, SimNodeConfig, SimParams
from pliobot_sim.model import piezo
from pliobot_sim.model.body import BodyParams
from pliobot_sim.model.contact import ContactParams
from pliobot_sim.model.hinge import HingeParams
from pliobot_sim.model.kinematics import LegGeometry
from pliobot_sim.model.leg_dynamics import LegDynamicsParams
from pliobot_sim.model.piezo import PiezoParams
from pliobot_sim.state_publisher_node import StatePublisherNodeConfig
from pliobot_sim.validation.lifted_leg import RUN_PARAMS, SolverParams


@dataclass(frozen=True)
class _Example:
    length_m: float = 1.0
    count: int = 2
    name: str = "pace"
    flags: tuple[float, ...] = (0.0,)

    def __post_init__(self):
        require_range("example.length_m", self.length_m, 0.0, 10.0, low_open=True)


def _write(tmp_path, text, name="p.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_wildcard_and_node_sections_merge_node_wins(tmp_path):
    path = _write(
        tmp_path,
        """
/**:
  ros__parameters:
    example: {length_m: 2.0, count: 3}
my_node:
  ros__parameters:
    example: {count: 4}
""",
    )
    assert load_params(path, "my_node") == {"example.length_m": 2.0, "example.count": 4}
    assert load_params(path, "other") == {"example.length_m": 2.0, "example.count": 3}


def test_later_file_overrides_earlier(tmp_path):
    a = _write(tmp_path, "/**:\n  ros__parameters:\n    example: {length_m: 2.0}\n", "a.yaml")
    b = _write(tmp_path, "/**:\n  ros__parameters:\n    example: {length_m: 3.0}\n", "b.yaml")
    assert load_params([a, b])["example.length_m"] == 3.0


def test_from_params_types_defaults_and_unknown_keys():
    example = from_params(_Example, {"example.length_m": 2, "example.flags": [1, 2]}, "example")
    assert example == _Example(length_m=2.0, flags=(1.0, 2.0))
    with pytest.raises(ParameterError, match="unknown parameter.*example.lenght_m"):
        from_params(_Example, {"example.lenght_m": 2.0}, "example")
    with pytest.raises(ParameterError, match="'example.count' must be an integer"):
        from_params(_Example, {"example.count": 1.5}, "example")
    with pytest.raises(ParameterError, match="'example.length_m' must be finite"):
        from_params(_Example, {"example.length_m": float("nan")}, "example")
    with pytest.raises(ParameterError, match=r"'example.length_m' = -1.0 is outside \(0, 10\]"):
        from_params(_Example, {"example.length_m": -1.0}, "example")


def test_malformed_file_refused(tmp_path):
    with pytest.raises(ParameterError, match="no 'ros__parameters'"):
        load_params(_write(tmp_path, "/**:\n  example: {}\n"))


def test_declared_parameters_take_their_values_and_ranges_from_one_declaration(
    tmp_path, monkeypatch
):
    """`declared_in` names the file, read by `load` when called (never when the class is
    defined); `param` checks every construction; a declared field has no usable default."""
    dc = dataclasses
    monkeypatch.setattr(params_module, "CONFIG_DIR", tmp_path)

    @dc.dataclass(frozen=True)
    @declared_in("demo", "demo")
    class Demo:
        gain_per_s: float = param("How fast it acts.", 0.0, 10.0, low_open=True)
        mode: str = param("Which way it runs.", choices=("slow", "fast"))
        count: int = param("How many there are.", 1, 5)

        def __post_init__(self):  # a cross-field rule runs after the declared ranges
            if self.mode == "fast" and self.count > 4:
                raise ParameterError("parameter 'count' must be <= 4 when fast")

    with pytest.raises(ParameterError, match=r"^missing config file\(s\): .*demo\.yaml$"):
        load(Demo)  # defined without its file
    (tmp_path / "demo.yaml").write_text(
        "/**:\n  ros__parameters:\n    demo:\n"
        "      gain_per_s: 2.5\n      mode: slow\n      count: 3\n"
    )
    assert load(Demo) == Demo(2.5, "slow", 3)  # the file's values, nothing else
    assert load(Demo, {"count": 4}) == Demo(2.5, "slow", 4)
    assert defaults(Demo, "demo") == {"demo.gain_per_s": 2.5, "demo.mode": "slow", "demo.count": 3}
    with pytest.raises(
        ParameterError,
        match=r"^parameter 'demo.gain_per_s' has no value: build "
        r"Demo from the files with pliobot_msgs_py\.params"
        r"\.load\(Demo\) \(config/demo\.yaml\)",
    ):
        Demo()
    with pytest.raises(ParameterError, match="'demo.count' has no value"):
        from_params(Demo, {"demo.gain_per_s": 1.0, "demo.mode": "slow"}, "demo")
    (tmp_path / "demo.yaml").write_text(
        "/**:\n  ros__parameters:\n    demo:\n"
        "      gain_per_s: 2.5\n      mode: fast\n      count: 3\n"
    )
    assert load(Demo).mode == "fast"  # read again at each call
    assert spec_of(Demo, "gain_per_s").range_text() == "(0, 10]"
    assert specs(Demo, "demo")["demo.mode"].range_text() == "one of slow | fast"
    with pytest.raises(ParameterError, match=r"'demo.gain_per_s' = 0.0 is outside \(0, 10\]"):
        from_params(Demo, {"demo.gain_per_s": 0.0}, "demo")
    with pytest.raises(ParameterError, match=r"'demo.mode' = 'medium' is not one of"):
        from_params(Demo, {"demo.gain_per_s": 1.0, "demo.mode": "medium"}, "demo")
    with pytest.raises(ParameterError, match="count"):
        Demo(1.0, mode="fast", count=5)

    (tmp_path / "bad.yaml").write_text(
        "/**:\n  ros__parameters:\n    demo:\n      gain_per_s: 1.0\n      stray_m: 1.0\n"
    )

    @dc.dataclass(frozen=True)
    @declared_in("bad", "demo")
    class Bad:
        gain_per_s: float = param("How fast it acts.", 0.0, 10.0)

    with pytest.raises(ParameterError, match="sets demo.stray_m, which Bad does not declare"):
        load(Bad)

    @dc.dataclass(frozen=True)
    @declared_in("demo", "demo")
    class Missing:
        gain_per_s: float = param("How fast it acts.", 0.0, 10.0)
        mode: str = param("Which way it runs.", choices=("slow", "fast"))
        count: int = param("How many there are.", 1, 5)
        extra_s: float = param("Not in the file.", 0.0, 1.0)

    with pytest.raises(ParameterError, match="no value for declared parameter 'demo.extra_s'"):
        load(Missing)


def test_open_bounds_and_values_only_code_knows(tmp_path, monkeypatch):
    """`high_open` states an open upper bound; `param(..., default=)` is a value code computes
    (not in the file, which may not set it); a sentence must end with a full stop."""
    (tmp_path / "demo.yaml").write_text("/**:\n  ros__parameters:\n    demo:\n      share: 0.5\n")
    monkeypatch.setattr(params_module, "CONFIG_DIR", tmp_path)

    @dataclasses.dataclass(frozen=True)
    @declared_in("demo", "demo")
    class Demo:
        share: float = param("A share of the whole, never all of it.", 0.0, 1.0, high_open=True)
        names: tuple[str, ...] = param("What code alone knows.", default=("a", "b"))

    assert load(Demo) == Demo(0.5, ("a", "b")) == Demo(0.5)
    assert spec_of(Demo, "share").range_text() == "[0, 1)"
    assert not spec_of(Demo, "share").closed and spec_of(Demo, "names").in_code
    with pytest.raises(ParameterError, match=r"'demo.share' = 1.0 is outside \[0, 1\)"):
        Demo(share=1.0)
    (tmp_path / "both.yaml").write_text("/**:\n  ros__parameters:\n    demo:\n      names: [c]\n")

    @dataclasses.dataclass(frozen=True)
    @declared_in("both", "demo")
    class Both:
        names: tuple[str, ...] = param("What code alone knows.", default=("a",))

    with pytest.raises(ParameterError, match="sets 'demo.names', which Both computes in code"):
        load(Both)
    with pytest.raises(ValueError, match="ending with '.'"):
        param("No full stop")


# -- every converted class: one declaration per parameter, its value in config/ -----------------

CONVERTED = (
    TimingParams,
    PiezoParams,
    HingeParams,
    ContactParams,
    LegGeometry,
    LegDynamicsParams,
    ControllerConfig,
    GuidanceConfig,
    ControllerNodeConfig,
    MissionNodeConfig,
    RecorderNodeConfig,
    BodyParams,
    SimParams,
    SimNodeConfig,
    StatePublisherNodeConfig,
    SolverParams,
    *RUN_PARAMS.values(),
)
"""The classes whose parameters are declared once (`param` + `declared_in`): all of them."""


@pytest.mark.parametrize("cls", CONVERTED, ids=lambda c: c.__name__)
def test_every_field_is_one_declaration_whose_value_is_in_its_file(cls):
    file, prefix, node_name = cls.__pliobot_source__
    values = section(load_params(config_files(file), node_name), prefix)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    declared = specs(cls)
    assert [f.name for f in fields] == list(declared), "every constructor field is a param"
    for f in fields:
        spec: Spec = declared[f.name]
        assert spec.description[0].isupper() and spec.description.endswith("."), f.name
        assert not re.search(r"(?<!Eq)(?<!Eqs)\. [A-Z]", spec.description), (
            f"{f.name}: one sentence"
        )
        if spec.in_code:
            assert f.name not in values, f"{f.name}: computed in code, so not in config/{file}.yaml"
        else:
            assert f.name in values, f"config/{file}.yaml has no {prefix}.{f.name}"
            expected = tuple(values[f.name]) if isinstance(values[f.name], list) else values[f.name]
            assert f.default is FROM_FILES, f"{f.name}: no value in code, the file's only"
            assert defaults(cls)[f.name] == expected, f"{f.name}: defaults() reads the file"
    assert set(values) <= {f.name for f in fields}
    load(cls)  # the file's values satisfy the declared ranges and the cross-field rules


def test_every_section_of_config_has_one_declaring_class():
    """Walk config/*.yaml: each (file, node section, top-level prefix) is read by a converted
    class (the lifted leg's by several, one per nested section); the steering gains are a
    ControllerConfig profile."""
    project = {c for c in params_module.DECLARED if c.__module__.startswith("pliobot_")}
    assert project == set(CONVERTED), "a declared class is missing from CONVERTED"
    sources = [
        (c.__pliobot_source__[0], c.__pliobot_source__[2], c.__pliobot_source__[1])
        for c in CONVERTED
    ]
    assert len(sources) == len(set(sources))
    found = set()
    for path in sorted(CONFIG_DIR.glob("*.yaml")):
        document = yaml.safe_load(path.read_text())
        for node_name, body in document.items():
            for prefix in body["ros__parameters"]:
                found.add((path.stem, node_name, prefix))
    steering = ("controller", "/**", "controller_gains_steering")
    sections = {(f, n, p.split(".")[0]) for f, n, p in sources}
    assert found - {steering} == sections
    gains = section(load_params(config_files("controller")), "controller_gains_steering")
    assert set(gains) <= set(specs(ControllerConfig))


def test_shared_quantities_are_defined_once():
    """One control period for the simulator and the controller: the run's TimingParams
    (config/timing.yaml), which neither the sim's nor the controller's config declares; the
    controller's amplitude limit a declared share of the stroke the simulator clamps at, of the
    run's piezo."""
    assert "control_period_s" not in specs(SimParams) and "control_period_s" not in specs(
        ControllerConfig
    )
    run = SimConfig.from_config()
    timing = load(TimingParams)
    assert run.timing == timing and run.control_period_s == timing.control_period_s
    plant = PlantLimits.of(run.timing, run.piezo)
    assert plant.control_period_s == timing.control_period_s
    free = float(piezo.free_stroke_m(load(PiezoParams)))
    assert plant.free_stroke_m == run.kinematics.stroke_limit_m == free
    config = ControllerConfig.from_config()
    assert config.amplitude_limit_m(plant) == config.stroke_fraction * free


def test_a_text_is_parsed_once_and_every_reader_gets_its_own_copy(tmp_path):
    """read_yaml's parse cache: the same text gives equal, separate documents (one reader's
    change reaches no other), and a file rewritten with other text is read anew."""
    path = tmp_path / "p.yaml"
    path.write_text("a:\n  b: [1.0, 2.0]\n")
    read_yaml = yaml_files.read_yaml
    first = read_yaml(path)
    first["a"]["b"].append(3.0)
    hits = yaml_files.parse_yaml_text.cache_info().hits
    assert read_yaml(path) == {"a": {"b": [1.0, 2.0]}}
    assert yaml_files.parse_yaml_text.cache_info().hits == hits + 1  # not parsed again
    path.write_text("a:\n  b: [1.0, 5.0]\n")  # same size, other text
    assert read_yaml(path) == {"a": {"b": [1.0, 5.0]}}
