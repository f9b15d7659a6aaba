"""Build tf2_msgs/msg/TFMessage into a Python environment, so rclpy can publish the real /tf type.

The ROS 2 Jazzy wheels on PyPI ship no tf2_msgs (docs/design.md section 2), but they do ship
the interface generators (rosidl_adapter, rosidl_generator_type_description, rosidl_generator_c
and _py, rosidl_typesupport_c, _fastrtps_c and _introspection_c: dependencies of
ros-jazzy-rclpy and ros-jazzy-common-interfaces) with the headers and libraries of every package
TFMessage uses. This script runs those generators' Python entry points on the one-line
TFMessage.msg of Jazzy's geometry2 (pliobot_msgs_py.ros.tf_message.TF_MESSAGE_DEFINITION) and
compiles what they write with gcc, as ament_cmake's rosidl_generate_interfaces would for a
package holding only that message: no ament_cmake, no CMake, no extra wheel.

    python scripts/build_tf2_msgs.py              # into the running venv (sys.prefix)
    python scripts/build_tf2_msgs.py --prefix DIR # elsewhere: DIR/lib and DIR/lib/python3.11/...

It installs, as the wheels lay out their own interface packages:
  <prefix>/lib/libtf2_msgs__rosidl_{generator_c,typesupport_c,typesupport_fastrtps_c,
      typesupport_introspection_c,generator_py}.so   (on LD_LIBRARY_PATH through the wheels'
      ros_wheels_bootstrapper, which puts <prefix>/lib there)
  <site-packages>/tf2_msgs/  (the Python package: `from tf2_msgs.msg import TFMessage`)
  <prefix>/share/tf2_msgs/msg/TFMessage.{msg,idl,json}  and the ament index entry
The type's hash (RIHS01, REP 2011) is computed by rosidl_generator_type_description from the
installed geometry_msgs descriptions; the script refuses to install unless it is the one
pliobot_msgs_py.ros.rosbag2_metadata computes independently for recordings (Jazzy's,
RIHS01_e369d0f0...).

Exit status: 0 built and installed; 1 a generator or the compiler failed (its output is shown).
It takes about 3 s; `--check` only imports the installed package and its type support (exit 1
if it cannot).
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time

from pliobot_msgs_py.ros.rosbag2_metadata import type_hash
from pliobot_msgs_py.ros.tf_message import TF_MESSAGE_DEFINITION, TF_MESSAGE_TYPE

PACKAGE = "tf2_msgs"
MESSAGE = "TFMessage"
DEPENDENCIES = ("geometry_msgs", "std_msgs", "builtin_interfaces")
"""The interface packages TFMessage's fields reach, all shipped by the wheels."""
TYPESUPPORTS = ("rosidl_typesupport_fastrtps_c", "rosidl_typesupport_introspection_c")


def _say(text: str) -> None:
    print(f"[build_tf2_msgs] {text}", flush=True)


def _generate(ros: pathlib.Path, work: pathlib.Path) -> dict[str, list[pathlib.Path]]:
    """Run the generators; return the generated source files per library."""
    os.environ.setdefault("AMENT_PREFIX_PATH", str(ros))
    # The generators, called through their rosidl_cli extension classes: the `rosidl` command
    # itself refuses to run here, as each wheel registers its entry points twice (an egg-info
    # and a dist-info), and `rosidl translate` needs catkin_pkg, which no wheel ships.
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_cli.command.hash.api import generate_type_hashes
    from rosidl_generator_c.cli import GenerateC
    from rosidl_generator_py.cli import GeneratePython
    from rosidl_typesupport_c.cli import GenerateCTypesupport
    from rosidl_typesupport_fastrtps_c.cli import GenerateFastRTPSCTypesupport
    from rosidl_typesupport_introspection_c.cli import GenerateIntrospectionCTypesupport

    msg_dir = work / "src" / "msg"
    msg_dir.mkdir(parents=True)
    (msg_dir / f"{MESSAGE}.msg").write_text(TF_MESSAGE_DEFINITION)
    convert_msg_to_idl(work / "src", PACKAGE, pathlib.Path(f"msg/{MESSAGE}.msg"), work / "idl/msg")
    idl = [f"{work / 'idl'}:msg/{MESSAGE}.idl"]
    includes = [str(ros / "share" / dep) for dep in DEPENDENCIES]
    generate_type_hashes(
        package_name=PACKAGE, interface_files=idl, include_paths=includes, output_path=work / "hash"
    )
    description = work / "hash" / "msg" / f"{MESSAGE}.json"
    found = json.loads(description.read_text())["type_hashes"][0]["hash_string"]
    expected = type_hash(TF_MESSAGE_TYPE)
    if found != expected:
        raise RuntimeError(f"{TF_MESSAGE_TYPE} hashes to {found}, not {expected}")
    _say(f"type hash {found}")
    out = {}
    for name, extension in (
        ("generator_c", GenerateC),
        ("typesupport_c", GenerateCTypesupport),
        ("typesupport_fastrtps_c", GenerateFastRTPSCTypesupport),
        ("typesupport_introspection_c", GenerateIntrospectionCTypesupport),
        ("generator_py", GeneratePython),
    ):
        kwargs = dict(
            package_name=PACKAGE,
            interface_files=idl,
            include_paths=includes,
            output_path=work / "gen" / name / PACKAGE,
        )
        generator = extension(name)
        if "type_description_files" in inspect.signature(generator.generate).parameters:
            kwargs["type_description_files"] = [str(description)]
        files = [pathlib.Path(f) for f in generator.generate(**kwargs)]
        # generator_py's entry-point sources (_<package>_s.ep.*.c) are the extension modules,
        # built on their own below; its library is the message's conversion functions only.
        out[name] = [f for f in files if f.suffix in (".c", ".cpp") and ".ep." not in f.name]
    return out


def _compile(
    target: pathlib.Path, sources, include_dirs, libs, lib_dir: pathlib.Path, work: pathlib.Path
) -> None:
    """Compile and link one shared library, RPATH'd to its install directory."""
    objects = []
    for source in sources:
        obj = work / "obj" / f"{target.stem}.{source.parent.name}.{source.name}.o"
        obj.parent.mkdir(parents=True, exist_ok=True)
        cc = "g++" if source.suffix == ".cpp" else "gcc"
        std = ["-std=c++17"] if cc == "g++" else ["-std=c11"]
        flags = ["-O2", "-fPIC", "-fvisibility=default", "-DNDEBUG", *std]
        _run([cc, *flags, *(f"-I{d}" for d in include_dirs), "-c", str(source), "-o", str(obj)])
        objects.append(str(obj))
    link = ["g++", "-shared", "-o", str(target), *objects, f"-L{lib_dir}"]
    link += [f"-l{lib}" for lib in libs] + [
        "-Wl,-rpath,$ORIGIN:$ORIGIN/../../..",
        f"-Wl,-rpath,{lib_dir}",
    ]
    _run(link)


def _run(command: list[str]) -> None:
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)}\n{done.stdout}{done.stderr}")


def build(ros: pathlib.Path, prefix: pathlib.Path, site: pathlib.Path) -> None:
    """Generate and compile tf2_msgs against the ROS wheels under `ros`, install into `prefix`
    (libraries, share) and `site` (the Python package)."""
    import numpy

    ros_lib, ros_include = ros / "lib", ros / "include"
    with tempfile.TemporaryDirectory(prefix="tf2_msgs-") as tmp:
        work = pathlib.Path(tmp)
        sources = _generate(ros, work)
        gen = work / "gen"
        built = work / "lib"
        built.mkdir()
        os.environ["LIBRARY_PATH"] = f"{built}:{os.environ.get('LIBRARY_PATH', '')}"
        wheel_includes = [ros_include, *sorted(p for p in ros_include.iterdir() if p.is_dir())]
        own = [
            gen / n
            for n in ("generator_c", "typesupport_fastrtps_c", "typesupport_introspection_c")
        ]
        includes = [*own, *wheel_includes]
        py_includes = [sysconfig.get_paths()["include"], numpy.get_include()]
        deps = list(DEPENDENCIES)
        lib = f"{PACKAGE}__rosidl"
        plan = [
            (
                "generator_c",
                [*(f"{d}__rosidl_generator_c" for d in deps), "rosidl_runtime_c", "rcutils"],
            ),
            (
                "typesupport_introspection_c",
                [
                    f"{lib}_generator_c",
                    *(f"{d}__rosidl_typesupport_introspection_c" for d in deps),
                    "rosidl_typesupport_introspection_c",
                    "rosidl_runtime_c",
                    "rcutils",
                ],
            ),
            (
                "typesupport_fastrtps_c",
                [
                    f"{lib}_generator_c",
                    *(f"{d}__rosidl_typesupport_fastrtps_c" for d in deps),
                    *(f"{d}__rosidl_generator_c" for d in deps),
                    "rosidl_typesupport_fastrtps_c",
                    "rosidl_typesupport_fastrtps_cpp",
                    "fastcdr",
                    "rmw",
                    "rosidl_runtime_c",
                    "rcutils",
                ],
            ),
            (
                "typesupport_c",
                [
                    f"{lib}_generator_c",
                    "rosidl_typesupport_c",
                    "rcpputils",
                    "rosidl_runtime_c",
                    "rcutils",
                ],
            ),
            (
                "generator_py",
                [
                    f"{lib}_generator_c",
                    f"{lib}_typesupport_c",
                    *(f"{d}__rosidl_generator_py" for d in deps),
                    *(f"{d}__rosidl_generator_c" for d in deps),
                    "rosidl_runtime_c",
                    "rcutils",
                ],
            ),
        ]
        for name, libs in plan:
            extra = py_includes if name == "generator_py" else []
            _compile(
                built / f"lib{lib}_{name}.so",
                sources[name],
                [*includes, *extra],
                libs,
                ros_lib,
                work,
            )
            _say(f"built lib{lib}_{name}.so")
        # The Python extension modules, one per type support, as rosidl_generator_py's CMake
        # builds them: <package>_s__<typesupport>.so in the package's directory.
        python_dir = gen / "generator_py" / PACKAGE
        py_dir = work / "py" / PACKAGE
        shutil.copytree(python_dir, py_dir, ignore=shutil.ignore_patterns("*.c"))
        for typesupport in ("rosidl_typesupport_c", *TYPESUPPORTS):
            entry = python_dir / f"_{PACKAGE}_s.ep.{typesupport}.c"
            ts_lib = f"{lib}_{typesupport.removeprefix('rosidl_')}"
            _compile(
                py_dir / f"{PACKAGE}_s__{typesupport}.so",
                [entry],
                [*includes, *py_includes],
                [
                    f"{lib}_generator_py",
                    ts_lib,
                    f"{lib}_generator_c",
                    "rosidl_runtime_c",
                    "rcutils",
                    "rmw",
                    "rosidl_typesupport_c",
                ],
                ros_lib,
                work,
            )
        (py_dir / "__init__.py").touch()
        _install(work, built, py_dir, prefix, site)


def _install(work, built, py_dir, prefix: pathlib.Path, site: pathlib.Path) -> None:
    lib_dir = prefix / "lib"
    lib_dir.mkdir(parents=True, exist_ok=True)
    for so in built.glob("*.so"):
        shutil.copy2(so, lib_dir / so.name)
    target = site / PACKAGE
    if target.exists():
        shutil.rmtree(target)
    site.mkdir(parents=True, exist_ok=True)
    shutil.copytree(py_dir, target)
    share = prefix / "share" / PACKAGE / "msg"
    share.mkdir(parents=True, exist_ok=True)
    shutil.copy2(work / "src" / "msg" / f"{MESSAGE}.msg", share)
    shutil.copy2(work / "idl" / "msg" / f"{MESSAGE}.idl", share)
    shutil.copy2(work / "hash" / "msg" / f"{MESSAGE}.json", share)
    index = prefix / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True, exist_ok=True)
    (index / PACKAGE).touch()
    _say(f"installed {lib_dir}/lib{PACKAGE}__*.so and {target}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--prefix",
        type=pathlib.Path,
        default=pathlib.Path(sys.prefix),
        help="install prefix (default: the running venv)",
    )
    parser.add_argument("--check", action="store_true", help="only check the installed package")
    args = parser.parse_args(argv)
    if args.check:
        try:
            from tf2_msgs.msg import TFMessage

            TFMessage.__class__.__import_type_support__()
        except ImportError as exc:
            print(f"build_tf2_msgs: tf2_msgs is not importable: {exc}", file=sys.stderr)
            return 1
        print(f"tf2_msgs importable from {pathlib.Path(sys.modules['tf2_msgs'].__file__).parent}")
        return 0
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = args.prefix / "lib" / version / "site-packages"
    t0 = time.monotonic()
    try:
        build(pathlib.Path(sys.prefix), args.prefix.resolve(), site.resolve())
    except RuntimeError as exc:
        print(f"build_tf2_msgs: {exc}", file=sys.stderr)
        return 1
    _say(f"done in {time.monotonic() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
