"""ROS parameter YAML files as plain dictionaries and typed dataclasses, with no ROS import.

The files in `config/` are ordinary ROS 2 parameter files (`--ros-args --params-file`):

    /**:                      # or a node name
      ros__parameters:
        piezo:
          length_m: 0.012

Nested mappings flatten to dotted parameter names (`piezo.length_m`), exactly as rclpy
declares them. The pure cores read the same files through `load_params`, so a core
under test and a node in a graph see the same numbers.

Every YAML file goes through pliobot_msgs_py.yaml_files.read_yaml (its rules: UTF-8, bounded,
no aliases, YAML 1.2 numbers); anything wrong is a `ParameterError` of one line
(pliobot_msgs_py.errors, imported here for the callers that take it from this module).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pliobot_msgs_py.errors import ParameterError
from pliobot_msgs_py.share import config_dir
from pliobot_msgs_py.yaml_files import read_yaml

CONFIG_DIR = config_dir()
"""The project's `config/` folder: the checkout's, or the installed share directory
(pliobot_msgs_py.share says where it looks)."""


def flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> {dotted.name: value}; lists and scalars are leaves."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def load_params(paths: Iterable[Path | str] | Path | str, node_name: str = "/**") -> dict[str, Any]:
    """Read ROS parameter files and return the flat parameters that apply to `node_name`.

    Sections `/**` apply to every node; a section named after the node (with or without a
    leading slash) applies to it alone and wins. Later files override earlier ones.
    """
    if isinstance(paths, (str, Path)):
        paths = [paths]
    merged: dict[str, Any] = {}
    bare = node_name.lstrip("/")
    for path in paths:
        path = Path(path)
        document = read_yaml(path, "parameter file") or {}
        if not isinstance(document, Mapping):
            raise ParameterError(f"{path}: top level must be a mapping of node names")
        sections = []
        for key, body in document.items():
            if not isinstance(body, Mapping) or "ros__parameters" not in body:
                raise ParameterError(f"{path}: section {key!r} has no 'ros__parameters' mapping")
            if key == "/**":
                sections.insert(0, body["ros__parameters"])
            elif key.lstrip("/") == bare:
                sections.append(body["ros__parameters"])
        for section in sections:
            merged.update(flatten(section or {}))
    return merged


def config_files(*names: str) -> list[Path]:
    """Paths of `config/<name>.yaml`, refusing names that do not exist."""
    paths = [CONFIG_DIR / f"{name}.yaml" for name in names]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ParameterError(f"missing config file(s): {', '.join(missing)}")
    return paths


def section(params: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """The parameters under `prefix.` with the prefix stripped."""
    head = prefix + "."
    return {k[len(head) :]: v for k, v in params.items() if k.startswith(head)}


def _coerce(name: str, value: Any, annotation: Any) -> Any:
    origin = typing.get_origin(annotation)
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"parameter '{name}' must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ParameterError(f"parameter '{name}' must be finite, got {value!r}")
        return value
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"parameter '{name}' must be an integer, got {value!r}")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ParameterError(f"parameter '{name}' must be true or false, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ParameterError(f"parameter '{name}' must be a string, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ParameterError(f"parameter '{name}' must be a list, got {value!r}")
        (item_type, *_) = typing.get_args(annotation) or (float,)
        items = [_coerce(f"{name}[{i}]", v, item_type) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(annotation):
            try:
                return _coerce(name, value, option)
            except ParameterError as error:
                errors.append(str(error))
        raise ParameterError("; ".join(errors))
    return value


def from_params(cls: type, params: Mapping[str, Any], prefix: str = "", strict: bool = True):
    """Build dataclass `cls` from flat parameters under `prefix`.

    Missing fields take the dataclass default (a declared field has none: the error names it);
    unknown keys are refused (when `strict`),
    naming the key. Types are checked against the annotations; ranges by the fields' `param`
    declarations and cross-field rules by the class's `__post_init__` (ParameterError naming
    the field, which this renames to the dotted name).
    """
    values = section(params, prefix) if prefix else dict(params)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(k for k in values if k not in fields)
    if strict and unknown:
        where = f"{prefix}." if prefix else ""
        raise ParameterError(
            f"unknown parameter(s) {', '.join(where + k for k in unknown)}; "
            f"known: {', '.join(sorted(fields))}"
        )
    kwargs = {}
    for name in fields:
        if name in values:
            full = f"{prefix}.{name}" if prefix else name
            kwargs[name] = _coerce(full, values[name], hints[name])
    try:
        return cls(**kwargs)
    except TypeError as error:  # a field without default is missing
        raise ParameterError(f"{cls.__name__} from '{prefix}': {error}") from None
    except ParameterError as error:  # name the parameter as the file and ROS spell it
        message = str(error)
        if prefix:
            for name in fields:
                message = message.replace(f"parameter '{name}'", f"parameter '{prefix}.{name}'")
        raise ParameterError(message) from None


def require_range(
    name: str,
    value: float,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> None:
    """Raise ParameterError naming `name` unless low <= value <= high (strict where `low_open`,
    `high_open`). NaN and infinities are always refused.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(f"parameter '{name}' = {value!r} must be a finite number")
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and (value >= high if high_open else value > high)
    if too_low or too_high:
        raise ParameterError(
            f"parameter '{name}' = {value!r} is outside "
            f"{interval_text(low, high, low_open, high_open)}"
        )


def interval_text(
    low: float | None, high: float | None, low_open: bool = False, high_open: bool = False
) -> str:
    """'[0, 1]', '(0, inf]', '(0, 1)': an interval as a reader writes it."""
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"{'(' if low_open else '['}{lo}, {hi}{')' if high_open else ']'}"


def require_finite(name: str, value) -> float:
    """`value` as a float; ParameterError naming the argument if it is NaN or infinite."""
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"argument '{name}' must be finite, got {value!r}")
    return value


def require_positive(name: str, value) -> float:
    """`value` as a finite float > 0; ParameterError naming the argument otherwise."""
    value = require_finite(name, value)
    require_range(name, value, 0.0, low_open=True)
    return value


# -- declaring parameters once ------------------------------------------------------------------
#
# A parameter is declared once, as a dataclass field: its name carries its unit, `param(...)`
# gives its range and one sentence, and `declared_in(file, prefix)` says which file holds its
# value (config/<file>.yaml, under `prefix`). That one declaration feeds the range check (every
# construction), the ROS parameter descriptor (`pliobot_msgs_py.ros.ros_params`) and the loader:
# `load(cls)` reads the file when it is called, never at import, and builds a checked instance,
# so a run's configuration is the files as they are when the run starts. A declared field has no
# usable default (building the class without it is an error naming it): its value is the file's,
# never a second copy of it in code. A quantity that follows from others (a derived default) is a
# property of the class or a function of the instances in use, not a parameter; a value that only
# code can know (the contract's topic list) is `param(..., default=...)` and is absent from the
# file.

SPEC = "pliobot.spec"
"""The key of a field's `Spec` in its dataclass field metadata."""

DECLARED: list[type] = []
"""Every class `declared_in` has decorated, in import order (tests walk it)."""


class _FromFiles:
    """The default of a declared field: no value; `load` gives it the file's."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "FROM_FILES"

    def __reduce__(self):
        return (_FromFiles, ())


FROM_FILES = _FromFiles()
"""The placeholder default of a declared field (a dataclass needs one to keep fields in order)."""


@dataclasses.dataclass(frozen=True)
class Spec:
    """What a parameter may be: one sentence, and its range (numbers) or choices (strings)."""

    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    in_code: bool = False  # the default is written in code, not in the file

    def check(self, name: str, value: Any) -> None:
        """Raise ParameterError naming `name` when `value` is outside the declaration."""
        if self.choices is not None:
            if value not in self.choices:
                raise ParameterError(f"parameter '{name}' = {value!r} is not one of {self.choices}")
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return  # booleans, strings and lists are checked by type alone
        if self.low is not None or self.high is not None:
            require_range(
                name, value, self.low, self.high, low_open=self.low_open, high_open=self.high_open
            )
        elif not math.isfinite(value):
            raise ParameterError(f"parameter '{name}' = {value!r} must be a finite number")

    @property
    def closed(self) -> bool:
        """A number bounded on both sides, both ends included (what a ROS range can state)."""
        return (
            self.choices is None
            and self.low is not None
            and self.high is not None
            and not self.low_open
            and not self.high_open
        )

    def range_text(self) -> str:
        """The allowed values as a reader writes them: '[0, 10]', '(0, inf]', 'one of a | b'."""
        if self.choices is not None:
            return "one of " + " | ".join(self.choices)
        if self.low is None and self.high is None:
            return ""
        return interval_text(self.low, self.high, self.low_open, self.high_open)


def param(
    description: str,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    choices: Iterable[str] | None = None,
    default: Any = dataclasses.MISSING,
) -> Any:
    """Declare a dataclass field as a parameter (its value comes from `declared_in`'s file).

    `low`/`high` bound a number (closed unless `low_open`/`high_open`); `choices` enumerate a
    string. `default` is only for a value that code alone can know (it must not be in the file).
    """
    if not description.endswith("."):
        raise ValueError(f"parameter description {description!r}: one sentence, ending with '.'")
    in_code = default is not dataclasses.MISSING
    spec = Spec(
        description,
        low,
        high,
        low_open,
        high_open,
        tuple(choices) if choices is not None else None,
        in_code,
    )
    return dataclasses.field(default=default if in_code else FROM_FILES, metadata={SPEC: spec})


def spec_of(cls: type, name: str) -> Spec | None:
    """The declaration of field `name` of dataclass `cls`, or None if it is not a parameter."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            return f.metadata.get(SPEC)
    raise KeyError(f"{cls.__name__} has no field {name!r}")


def declared_in(file: str, prefix: str, node_name: str = "/**"):
    """Class decorator, applied under `@dataclass`: the `param` fields' values live in
    config/<file>.yaml under `prefix` (as `node_name` reads it; `load` reads them), and every
    construction is checked against the declarations before the class's own `__post_init__`
    (cross-field rules). Reads no file: a class is defined the same with any config folder.
    """

    def wrap(cls):
        declared = [
            name
            for name in cls.__annotations__
            if isinstance(cls.__dict__.get(name), dataclasses.Field)
            and SPEC in cls.__dict__[name].metadata
        ]
        own_post_init = cls.__dict__.get("__post_init__")

        def __post_init__(self):
            for name in declared:
                value = getattr(self, name)
                if value is FROM_FILES:
                    raise ParameterError(
                        f"parameter '{prefix}.{name}' has no value: build {cls.__name__} from the "
                        f"files with pliobot_msgs_py.params.load({cls.__name__}) (config/{file}"
                        ".yaml), or give every parameter"
                    )
                cls.__dataclass_fields__[name].metadata[SPEC].check(f"{prefix}.{name}", value)
            if own_post_init is not None:
                own_post_init(self)

        cls.__post_init__ = __post_init__
        cls.__pliobot_source__ = (file, prefix, node_name)
        DECLARED.append(cls)
        return cls

    return wrap


def source_of(cls: type) -> tuple[str, str, str]:
    """(file, prefix, node name) where declared class `cls` keeps its values."""
    try:
        return cls.__pliobot_source__
    except AttributeError:
        raise TypeError(
            f"{cls.__name__} is not a declared class (pliobot_msgs_py.params.declared_in)"
        ) from None


def file_values(
    cls: type, paths: Iterable[Path | str] | Path | str | None = None, prefix: str | None = None
) -> dict[str, Any]:
    """{field: value} of declared class `cls` as its file (or the parameter files `paths`, later
    ones winning) sets them now, each of the annotated type; ParameterError of one line when the
    file lacks a declared parameter, sets one the class computes in code or one it does not
    declare, or is missing. `prefix` replaces the declared one (a second section of the file)."""
    file, declared_prefix, node_name = source_of(cls)
    prefix = declared_prefix if prefix is None else prefix
    where = f"config/{file}.yaml" if paths is None else "the parameter files"
    values = section(load_params(config_files(file) if paths is None else paths, node_name), prefix)
    hints = typing.get_type_hints(cls)
    out = {}
    names = set()
    for f in dataclasses.fields(cls):
        names.add(f.name)
        spec = f.metadata.get(SPEC)
        if spec is None:
            continue
        if spec.in_code:
            if f.name in values:
                raise ParameterError(
                    f"{where} sets '{prefix}.{f.name}', which {cls.__name__} computes in code"
                )
            continue
        if f.name not in values:
            raise ParameterError(f"{where} has no value for declared parameter '{prefix}.{f.name}'")
        out[f.name] = _coerce(f"{prefix}.{f.name}", values[f.name], hints[f.name])
    extra = sorted(set(values) - names)
    if extra:
        raise ParameterError(
            f"{where} sets {', '.join(prefix + '.' + k for k in extra)}, "
            f"which {cls.__name__} does not declare"
        )
    return out


def load(
    cls: type,
    overrides: Mapping[str, Any] | None = None,
    paths: Iterable[Path | str] | Path | str | None = None,
):
    """An instance of declared class `cls`: its file's values as they are now (or those of the
    parameter files `paths`), then `overrides` ({field: value}), all checked (from_params).
    Reads the file at each call; ParameterError of one line naming the file or the field."""
    prefix = source_of(cls)[1]
    flat = {f"{prefix}.{k}": v for k, v in file_values(cls, paths).items()}
    flat.update({f"{prefix}.{k}": v for k, v in (overrides or {}).items()})
    return from_params(cls, flat, prefix)


def specs(cls: type, prefix: str = "") -> dict[str, Spec]:
    """{dotted name: Spec} of every declared parameter of dataclass `cls`, under `prefix`."""
    head = f"{prefix}." if prefix else ""
    return {head + f.name: f.metadata[SPEC] for f in dataclasses.fields(cls) if SPEC in f.metadata}


def defaults(cls: type, prefix: str = "") -> dict[str, Any]:
    """{dotted name: value} of every declared parameter of dataclass `cls`: the file's values,
    read now (file_values), and the defaults written in code."""
    head = f"{prefix}." if prefix else ""
    from_file = file_values(cls)
    return {
        head + f.name: from_file[f.name] if f.name in from_file else f.default
        for f in dataclasses.fields(cls)
        if SPEC in f.metadata
    }
