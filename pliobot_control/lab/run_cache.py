"""The on-disk cache of a study's finished runs, keyed by what a run's bits depend on.

    cache = RunCache("out/study-cache")
    key = cache.key(job)                  # canonical(job) and code_version(), hashed
    if (entry := cache.load(key)) is RunCache.MISSING:
        cache.store(key, job, run(job), wall_s)

`canonical` writes a run's inputs as JSON-able data that says exactly what they are (floats by
repr, every bit); `code_version` hashes the project's sources, its config folder and the
versions of the libraries that do the arithmetic, so a cache never answers for other code.
pliobot_control.lab.executor.run_all uses it (docs/decisions.md#study-executor).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.metadata
import importlib.util
import json
import math
import os
import pickle
import platform
import tempfile
from pathlib import Path
from typing import Any

from pliobot_msgs_py.params import CONFIG_DIR

PACKAGES = ("pliobot_msgs_py", "pliobot_sim", "pliobot_control")
"""The project's packages: their sources are part of `code_version`."""

ARITHMETIC_LIBRARIES = ("numpy", "numba", "llvmlite", "pybullet", "PyYAML")
"""Libraries whose version can change a run's last bits: part of `code_version`."""


def canonical(value: Any) -> Any:
    """`value` as JSON-able data that says exactly what it is: dataclasses by type and fields,
    floats by repr (every bit), mappings sorted; for hashing a run's inputs."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            "__type__": f"{type(value).__module__}.{type(value).__qualname__}",
            **{f.name: canonical(getattr(value, f.name)) for f in dataclasses.fields(value)},
        }
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return {"__float__": repr(value)}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, dict):
        return {
            "__dict__": sorted([json.dumps(canonical(k)), canonical(v)] for k, v in value.items())
        }
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return {"__array__": canonical(value.tolist())}
    raise TypeError(f"cannot hash a run input of type {type(value).__name__}: {value!r}")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """A hash of what a run's bits depend on besides its inputs: every source file of the
    project's packages, every file of its config folder, and the versions of Python and of
    ARITHMETIC_LIBRARIES."""
    digest = hashlib.sha256()
    roots = []
    for package in PACKAGES:
        spec = importlib.util.find_spec(package)
        roots += [(package, Path(p)) for p in spec.submodule_search_locations]
    roots.append(("config", Path(CONFIG_DIR)))
    for name, root in roots:
        for path in sorted(root.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts and path.suffix != ".pyc":
                digest.update(f"{name}/{path.relative_to(root).as_posix()}\0".encode())
                digest.update(path.read_bytes())
                digest.update(b"\0")
    versions = [f"python {platform.python_version()} {platform.machine()}"]
    for library in ARITHMETIC_LIBRARIES:
        try:
            versions.append(f"{library} {importlib.metadata.version(library)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{library} absent")
    digest.update("\n".join(versions).encode())
    return digest.hexdigest()[:16]


_MISSING = object()


class RunCache:
    """Finished runs on disk, one pickle per run under `directory`: `key(inputs)` hashes the
    canonical inputs with `code_version()`; `load` returns the stored (value, wall_s) or
    `RunCache.MISSING`; `store` writes atomically (a temporary file, then a rename), so a study
    killed mid-write leaves no half file. Pickles: a cache is trusted like the code that wrote
    it (only load your own)."""

    MISSING = _MISSING

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)

    def key(self, inputs: Any) -> str:
        text = json.dumps([canonical(inputs), code_version()], sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.pkl"

    def load(self, key: str) -> tuple[Any, float] | object:
        """(value, the run's wall time on its worker) or MISSING."""
        path = self._path(key)
        try:
            with path.open("rb") as stream:
                entry = pickle.load(stream)
            return entry["value"], float(entry["wall_s"])
        except FileNotFoundError:
            return _MISSING
        except (
            pickle.UnpicklingError,
            EOFError,
            KeyError,
            AttributeError,
            ImportError,
            TypeError,
            ValueError,
        ):
            return _MISSING  # written by other code: run it again

    def store(self, key: str, inputs: Any, value: Any, wall_s: float = math.nan) -> None:
        path = self._path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as stream:
                pickle.dump(
                    {
                        "inputs": canonical(inputs),
                        "code_version": code_version(),
                        "value": value,
                        "wall_s": wall_s,
                    },
                    stream,
                    protocol=pickle.HIGHEST_PROTOCOL,
                )
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
