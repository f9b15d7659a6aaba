"""Every YAML file the project reads (parameter files, scenarios), read safely.

    document = read_yaml(path, "scenario", max_bytes)    # ParameterError of one line otherwise
    check_params_files(["--ros-args", "--params-file", "my.yaml"])   # before rcl reads them

The rules: a UTF-8 file name (ROS parameters are UTF-8 strings), a regular file (opened without
waiting, so a FIFO never blocks), UTF-8 text of at most `MAX_YAML_BYTES` (or the caller's bound),
nested at most `MAX_YAML_DEPTH` deep, no aliases (an alias can expand a small file into
gigabytes), and numbers as YAML 1.2 and ROS's parameter parser read them (`1e3` is 1000.0, where
PyYAML's YAML 1.1 rules make it a string). Anything else is a `ParameterError` of one line naming
the file and, where it applies, the line and column. A process parses a given text once
(`parse_yaml_text` keeps the last PARSED_TEXTS documents by their text) and hands each caller its
own deep copy: a study's thousand runs read the same few files.
"""

from __future__ import annotations

import copy
import functools
import math
import os
import re
import stat
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from pliobot_msgs_py.errors import ParameterError
from pliobot_msgs_py.file_kinds import file_kind

MAX_YAML_BYTES = 1_000_000
"""The largest YAML file read (the project's own are below 10 kB)."""
MAX_YAML_DEPTH = 32
"""The deepest nesting of mappings and lists a YAML file may have (the project's: 4)."""


class _SafeLoader(yaml.SafeLoader):
    """yaml.SafeLoader with YAML 1.2 floats, no aliases and a nesting limit."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None,
                None,
                f"alias *{event.anchor} is not allowed (aliases can expand a small "
                "file without bound)",
                event.start_mark,
            )
        depth = getattr(self, "_depth", 0)
        if depth >= MAX_YAML_DEPTH:
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, f"nested deeper than {MAX_YAML_DEPTH} levels", event.start_mark
            )
        self._depth = depth + 1
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth = depth


_SafeLoader.yaml_implicit_resolvers = {
    key: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?
                |[-+]?[0-9]+[eE][-+]?[0-9]+
                |[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _float_12(loader, node):
    value = loader.construct_scalar(node)
    lowered = value.lower()
    if lowered.endswith("inf"):
        return -math.inf if lowered.startswith("-") else math.inf
    if lowered == ".nan":
        return math.nan
    return float(value)


_SafeLoader.add_constructor("tag:yaml.org,2002:float", _float_12)


PARSED_TEXTS = 64
"""How many distinct YAML texts a process keeps parsed (the config files and scenarios)."""


@functools.lru_cache(maxsize=PARSED_TEXTS)
def parse_yaml_text(text: str) -> Any:
    """The document of a YAML text under read_yaml's rules, parsed once per distinct text; the
    result is shared: copy it before changing it (read_yaml does). Raises yaml's errors."""
    return yaml.load(text, Loader=_SafeLoader)


def utf8_path(path: str | Path, what: str) -> str:
    """`path` as text, or ParameterError of one line if its name is not UTF-8 (a ROS parameter,
    where the run passes file names, is a UTF-8 string)."""
    text = str(path)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(text).decode("utf-8", "backslashreplace")
        raise ParameterError(
            f"{what} {shown}: the file name is not UTF-8 (ROS parameters are UTF-8 strings); "
            "rename the file"
        ) from None
    return text


def params_files(args: Sequence[str]) -> list[str]:
    """The FILE of every `--params-file FILE` among `args` (a command line, `--ros-args ...`)."""
    args = list(args)
    return [value for flag, value in zip(args, args[1:]) if flag == "--params-file"]


def check_params_files(ros_args: Sequence[str]) -> None:
    """Read every `--params-file FILE` of `ros_args` by read_yaml's rules before rcl does (rcl's
    own reader blocks on a FIFO and reads a file of any size): ParameterError of one line."""
    for path in params_files(ros_args):
        read_yaml(path, "--params-file")


def read_yaml(path: str | Path, what: str = "YAML file", max_bytes: int = MAX_YAML_BYTES) -> Any:
    """The document of a YAML file, read safely (module docstring); ParameterError of one line
    naming `what` and the file otherwise: a name that is not UTF-8, a file that is not a regular
    one (a FIFO would block the reader: it is opened without waiting and never read), one of
    more than `max_bytes`."""
    path = Path(utf8_path(path, what))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
        with os.fdopen(fd, "rb") as file:
            info = os.fstat(file.fileno())
            if not stat.S_ISREG(info.st_mode):
                raise ParameterError(
                    f"{what} {path}: is {file_kind(info.st_mode)}, not a file to read"
                )
            if info.st_size > max_bytes:
                raise ParameterError(
                    f"{what} {path}: {info.st_size} bytes, more than the {max_bytes} a "
                    f"{what} may have"
                )
            raw = file.read(max_bytes + 1)
    except OSError as error:
        raise ParameterError(f"{what} {path}: cannot read it ({error.strerror or error})") from None
    if len(raw) > max_bytes:  # grew since fstat
        raise ParameterError(f"{what} {path}: more than the {max_bytes} bytes a {what} may have")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ParameterError(
            f"{what} {path}: not UTF-8 text (byte 0x{raw[error.start]:02x} at offset {error.start})"
        ) from None
    try:
        return copy.deepcopy(parse_yaml_text(text))
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = " ".join(str(error.problem or error.context or "not valid YAML").split())
        raise ParameterError(f"{what} {path}: not valid YAML: {problem}{where}") from None
    except (yaml.YAMLError, RecursionError, ValueError) as error:
        problem = " ".join(str(error).split()) or type(error).__name__
        raise ParameterError(f"{what} {path}: not valid YAML: {problem}") from None
