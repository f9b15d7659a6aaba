"""What a wheel ships and where an installation finds it: config/ as the share directory
`<prefix>/share/pliobot/config`, found by pliobot_msgs_py.share in the order it documents.

The wheel is built offline from a copy of the source (`pip wheel --no-deps --no-build-isolation`,
so the checkout gets no build/ or egg-info); installing it in a fresh venv is scripts/check_wheel's.
"""

from __future__ import annotations

import configparser
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

from pliobot_msgs_py import share
from pliobot_msgs_py.params import CONFIG_DIR

ROOT = Path(__file__).resolve().parents[2]
DATA = "pliobot-{version}.data/data/share/pliobot/config/"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    source = tmp_path_factory.mktemp("source") / "pliobot"
    shutil.copytree(
        ROOT,
        source,
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "build", "*.egg-info", "__pycache__", "out", "*.mcap", "test", "docs"
        ),
    )
    out = tmp_path_factory.mktemp("dist")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--quiet",
            "--wheel-dir",
            str(out),
            str(source),
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    (path,) = out.glob("pliobot-*.whl")
    with zipfile.ZipFile(path) as archive:
        yield archive


def _version() -> str:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]


def test_the_wheel_ships_every_config_file_and_scenario_as_share_data(wheel):
    data = DATA.format(version=_version())
    shipped = {name[len(data) :] for name in wheel.namelist() if name.startswith(data)}
    in_checkout = {
        p.relative_to(ROOT / "config").as_posix() for p in (ROOT / "config").rglob("*.yaml")
    }
    assert len(in_checkout) > 20 and "scenarios/square.yaml" in in_checkout
    assert shipped == in_checkout


def test_the_wheel_holds_every_module_the_node_starter_and_the_executables(wheel):
    names = wheel.namelist()
    assert {
        "pliobot_msgs_py/share.py",
        "pliobot_control/lab/start_nodes.py",
        "pliobot_control/lab/graph/cli.py",
    } <= set(names)
    package_files = {
        p.relative_to(ROOT).as_posix()
        for package in ("pliobot_sim", "pliobot_control", "pliobot_msgs_py")
        for p in (ROOT / package).rglob("*")
        if p.suffix in (".py", ".md")
    }
    assert "pliobot_control/lab/report/narrative.md" in package_files
    assert package_files <= set(names), sorted(package_files - set(names))
    (entry_points,) = [n for n in names if n.endswith(".dist-info/entry_points.txt")]
    parser = configparser.ConfigParser()
    parser.read_string(wheel.read(entry_points).decode())
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert dict(parser["console_scripts"]) == scripts
    assert {
        "pliobot-run",
        "pliobot-sim",
        "pliobot-controller",
        "pliobot-mission",
        "pliobot-record",
    } <= set(scripts)


def _installed_layout(prefix: Path) -> Path:
    config = prefix / "share" / "pliobot" / "config"
    (config / "scenarios").mkdir(parents=True)
    (config / "sim.yaml").write_text("/**:\n  ros__parameters: {}\n")
    return config


def test_an_installed_prefix_is_found_when_there_is_no_checkout(tmp_path):
    config = _installed_layout(tmp_path / "venv")
    found = share.find_config_dir(
        environ={}, checkout=None, prefixes=[tmp_path / "elsewhere", tmp_path / "venv"]
    )
    assert found == config


def test_site_packages_with_a_config_folder_is_not_a_checkout(tmp_path):
    # An installed wheel's packages sit in site-packages, which holds no pyproject.toml: a stray
    # site-packages/config (another distribution's) must not be taken for ours.
    site = tmp_path / "site-packages"
    (site / "config").mkdir(parents=True)
    config = _installed_layout(tmp_path / "venv")
    assert share.find_config_dir(environ={}, checkout=site, prefixes=[tmp_path / "venv"]) == config


def test_the_checkout_wins_over_an_installed_snapshot_and_the_variable_over_both(tmp_path):
    _installed_layout(tmp_path / "venv")
    assert (
        share.find_config_dir(environ={}, checkout=ROOT, prefixes=[tmp_path / "venv"])
        == ROOT / "config"
    )
    mine = tmp_path / "my-config"
    mine.mkdir()
    assert (
        share.find_config_dir(
            environ={share.ENV_VAR: str(mine)}, checkout=ROOT, prefixes=[tmp_path / "venv"]
        )
        == mine
    )


def test_nothing_found_is_one_line_naming_every_place_looked(tmp_path):
    with pytest.raises(share.ShareError) as caught:
        share.find_config_dir(
            environ={}, checkout=tmp_path / "src", prefixes=[tmp_path / "a", tmp_path / "b"]
        )
    message = str(caught.value)
    assert "\n" not in message
    for place in (
        tmp_path / "src" / "config",
        tmp_path / "a" / "share" / "pliobot" / "config",
        tmp_path / "b" / "share" / "pliobot" / "config",
    ):
        assert str(place) in message
    with pytest.raises(share.ShareError, match="PLIOBOT_CONFIG_DIR is .*not a folder"):
        share.find_config_dir(environ={share.ENV_VAR: str(tmp_path / "missing")})


def test_this_checkout_reads_its_own_config():
    assert share.find_config_dir(environ={}) == ROOT / "config"
    assert CONFIG_DIR == share.config_dir()
