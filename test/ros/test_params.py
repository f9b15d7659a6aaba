"""The parameter-file loader that cores and nodes share."""

from dataclasses import dataclass

import pytest

from pliobot_msgs_py.params import ParameterError, from_params, load_params, require_range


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
    path = _write(tmp_path, """
/**:
  ros__parameters:
    example: {length_m: 2.0, count: 3}
my_node:
  ros__parameters:
    example: {count: 4}
""")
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


def test_declared_parameters_take_their_values_and_ranges_from_one_declaration(tmp_path, monkeypatch):
    """`declared_in` fills the defaults from the file; `param` checks every construction."""
    import dataclasses as dc

    from pliobot_msgs_py import params as params_module
    from pliobot_msgs_py.params import declared_in, param, spec_of, specs

    (tmp_path / "demo.yaml").write_text("/**:\n  ros__parameters:\n    demo:\n"
                                        "      gain_per_s: 2.5\n      mode: slow\n      count: 3\n")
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

    assert Demo() == Demo(2.5, "slow", 3)                       # the file's values, nothing else
    assert spec_of(Demo, "gain_per_s").range_text() == "(0, 10]"
    assert specs(Demo, "demo")["demo.mode"].range_text() == "one of slow | fast"
    with pytest.raises(ParameterError, match=r"'demo.gain_per_s' = 0.0 is outside \(0, 10\]"):
        from_params(Demo, {"demo.gain_per_s": 0.0}, "demo")
    with pytest.raises(ParameterError, match=r"'demo.mode' = 'medium' is not one of"):
        from_params(Demo, {"demo.mode": "medium"}, "demo")
    with pytest.raises(ParameterError, match="count"):
        Demo(mode="fast", count=5)

    (tmp_path / "bad.yaml").write_text("/**:\n  ros__parameters:\n    demo:\n      gain_per_s: 1.0\n"
                                       "      stray_m: 1.0\n")
    with pytest.raises(ParameterError, match="sets demo.stray_m, which Bad does not declare"):
        @dc.dataclass(frozen=True)
        @declared_in("bad", "demo")
        class Bad:
            gain_per_s: float = param("How fast it acts.", 0.0, 10.0)
    with pytest.raises(ParameterError, match="no value for declared parameter 'demo.extra_s'"):
        @dc.dataclass(frozen=True)
        @declared_in("demo", "demo")
        class Missing:
            gain_per_s: float = param("How fast it acts.", 0.0, 10.0)
            mode: str = param("Which way it runs.", choices=("slow", "fast"))
            count: int = param("How many there are.", 1, 5)
            extra_s: float = param("Not in the file.", 0.0, 1.0)
