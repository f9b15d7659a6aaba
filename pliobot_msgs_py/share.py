"""Where the project's parameter files live: `config/` (node and model YAML, `scenarios/`).

Found the way a ROS package finds its share directory (`<prefix>/share/<package>/`); the first
of these that exists wins:

1. `$PLIOBOT_CONFIG_DIR`, when set: a complete copy of `config/` to run with instead (copy the
   installed one, edit it, point the variable at it);
2. the source checkout's `config/`, when these packages are imported from a checkout (an
   editable install, as `scripts/test` makes): edits there take effect at once;
3. `<prefix>/share/pliobot/config` under the prefixes pip installs a wheel's data files to (this
   environment's, then the user's): where `pip install pliobot-*.whl` puts them.

    from pliobot_msgs_py.share import config_dir
    config_dir() / "sim.yaml"

With none of them, `ShareError` says in one line every place it looked.
"""

from __future__ import annotations

import os
import site
import sys
import sysconfig
from collections.abc import Iterable, Mapping
from pathlib import Path

PACKAGE = "pliobot"
ENV_VAR = "PLIOBOT_CONFIG_DIR"

CHECKOUT = Path(__file__).resolve().parents[1]
"""The folder above this package: a source checkout when it holds pyproject.toml and config/
(in an installed wheel it is site-packages, which holds neither)."""


class ShareError(FileNotFoundError):
    """No config folder where one was looked for; the message names each place."""


def install_prefixes() -> list[Path]:
    """Where pip puts a wheel's data files (the `.data/data/` tree of PEP 427, installed under
    the scheme's "data" path): this interpreter's default scheme (a venv: its prefix), the user
    scheme (`pip install --user`) where user site-packages are on, then sys.prefix."""
    paths = [sysconfig.get_path("data")]
    if site.ENABLE_USER_SITE:  # off in a venv, where pip refuses --user
        paths.append(sysconfig.get_path("data", sysconfig.get_preferred_scheme("user")))
    paths.append(sys.prefix)
    unique: list[Path] = []
    for path in map(Path, paths):
        if path not in unique:
            unique.append(path)
    return unique


def find_config_dir(
    environ: Mapping[str, str] | None = None,
    checkout: Path | None = CHECKOUT,
    prefixes: Iterable[Path] | None = None,
) -> Path:
    """The config folder by the order of the module docstring; `checkout=None` skips the
    checkout, `prefixes` replaces install_prefixes() (both for tests of an installed layout)."""
    environ = os.environ if environ is None else environ
    override = environ.get(ENV_VAR)
    if override:
        path = Path(override).expanduser()
        if path.is_dir():
            return path
        raise ShareError(f"${ENV_VAR} is {override!r}, which is not a folder")
    looked = []
    if checkout is not None:
        path = Path(checkout) / "config"
        if path.is_dir() and (Path(checkout) / "pyproject.toml").is_file():
            return path
        looked.append(f"{path} (source checkout)")
    for prefix in install_prefixes() if prefixes is None else prefixes:
        path = Path(prefix) / "share" / PACKAGE / "config"
        if path.is_dir():
            return path
        looked.append(str(path))
    raise ShareError(
        f"no {PACKAGE} config folder: looked in {', '.join(looked)}; "
        f"install the wheel, or set ${ENV_VAR}"
    )


def config_dir() -> Path:
    """This process's config folder (see find_config_dir)."""
    return find_config_dir()
