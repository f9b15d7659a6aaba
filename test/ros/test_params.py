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
