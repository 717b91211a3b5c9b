#!/usr/bin/env python3
"""Build the ROS 2 interface packages of ros2_ws/interfaces/ into the venv (make venv runs it).

No wheel of control_msgs, tf2_msgs or controller_manager_msgs exists on the package index, so their
interfaces (the FollowJointTrajectory action MoveIt drives an arm with, JointTrajectoryControllerState,
TFMessage of /tf, the controller manager's list/load/configure/switch/unload services; and
composition_interfaces, which launch_ros.actions imports, so the real `ros2 launch` needs it) are generated
here with the PyPI rosidl generator, typesupport and ament_cmake wheels and plain CMake (the `cmake`
wheel), as colcon would build an ament_cmake package, and installed into the venv, which is the
ament prefix (share/, lib/, lib/pythonX.Y/site-packages/). The packages keep the upstream names and
fields, so their type hashes are upstream's (tests/test_interfaces.py).

Cached: the build folder is <venv>/.interfaces-<key>, the key a hash of the interface files, this
script, wheel_fixes.cmake and the versions of Python, numpy, cmake and every ros-* distribution
installed. With the key's stamp present (and its installed files), a run does nothing. A new key
rebuilds: the files the previous build installed are removed first, then the new ones installed.

    .venv/bin/python ros2_ws/build_interfaces.py [--force]
"""
import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import time
from importlib import metadata
from pathlib import Path

HERE = Path(__file__).resolve().parent
INTERFACES = HERE / "interfaces"
FIXES = INTERFACES / "wheel_fixes.cmake"
PACKAGES = ("tf2_msgs", "control_msgs", "controller_manager_msgs",   # built in this order (none needs another)
            "composition_interfaces")
STAMP = "installed"                               # in the cache folder: what the build installed


class BuildError(Exception):
    pass


def cache_key(prefix: Path) -> str:
    """A hash of everything the generated code depends on."""
    h = hashlib.sha256()
    for path in sorted(p for p in INTERFACES.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        h.update(str(path.relative_to(INTERFACES)).encode() + b"\0" + path.read_bytes() + b"\0")
    h.update(Path(__file__).read_bytes())
    h.update(f"{sys.version}|{sys.platform}|{prefix}".encode())
    versions = sorted(f"{d.metadata['Name']}=={d.version}" for d in metadata.distributions()
                      if (d.metadata["Name"] or "").lower().startswith("ros-")
                      or (d.metadata["Name"] or "").lower() in ("cmake", "numpy"))
    h.update("\n".join(versions).encode())
    return h.hexdigest()[:16]


def installed_files(cache: Path) -> list[Path]:
    stamp = cache / STAMP
    return [Path(line) for line in stamp.read_text().splitlines() if line] if stamp.exists() else []


def up_to_date(cache: Path) -> bool:
    files = installed_files(cache)
    return bool(files) and all(f.exists() for f in files)


def remove_previous(prefix: Path, keep: Path) -> None:
    """Uninstall what an earlier key's build installed and drop its cache folder."""
    for old in prefix.glob(".interfaces-*"):
        if old == keep or not old.is_dir():
            continue
        for f in installed_files(old):
            if f.is_file() or f.is_symlink():
                f.unlink()
        shutil.rmtree(old, ignore_errors=True)


def tool_paths(prefix: Path) -> dict:
    cmake = prefix / "bin" / "cmake"
    if not cmake.exists():
        cmake = shutil.which("cmake")
        if cmake is None:
            raise BuildError("cmake not found in the venv or on PATH: pip install -r requirements.txt (cmake)")
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").exists():
        raise BuildError(f"Python headers missing ({include}/Python.h): install this Python's development files")
    try:
        import numpy
    except ImportError:
        raise BuildError("numpy is not installed in this venv: pip install -r requirements.txt") from None
    return {"cmake": str(cmake), "python_include": str(include), "numpy_include": numpy.get_include()}


def build_env(prefix: Path) -> dict:
    env = dict(os.environ)
    # The ROS wheels' bootstrapper marks a python it has re-executed; the generators' python must
    # bootstrap itself (it is this venv's, but never carry the mark into a child that may not be).
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    env["AMENT_PREFIX_PATH"] = str(prefix)        # ament_cmake finds the wheels' packages by it at configure
    env["CMAKE_PREFIX_PATH"] = str(prefix)
    env["PATH"] = f"{prefix / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    return env


def run(step: str, pkg: str, cmd: list, log: Path, env: dict) -> None:
    with open(log, "a") as out:
        out.write(f"\n$ {' '.join(cmd)}\n")
        out.flush()
        done = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)
    if done.returncode != 0:
        tail = "\n".join("    " + line for line in log.read_text(errors="replace").splitlines()[-15:])
        raise BuildError(f"{pkg}: {step} failed (exit {done.returncode}; full log {log})\n{tail}")


def build(prefix: Path, cache: Path, tools: dict) -> list[Path]:
    env = build_env(prefix)
    jobs = str(max(1, os.cpu_count() or 1))
    installed = []
    for pkg in PACKAGES:
        build_dir = cache / "build" / pkg
        build_dir.mkdir(parents=True, exist_ok=True)
        log = build_dir / "build.log"
        log.write_text("")
        run("configure", pkg, [tools["cmake"], "-S", str(INTERFACES / pkg), "-B", str(build_dir),
                               "-DCMAKE_BUILD_TYPE=Release", "-DBUILD_TESTING=OFF",
                               f"-DCMAKE_INSTALL_PREFIX={prefix}",
                               f"-DPython3_EXECUTABLE={sys.executable}",
                               f"-DCMAKE_PROJECT_INCLUDE={FIXES}",
                               f"-DHYDRO_PYTHON_INCLUDE={tools['python_include']}",
                               f"-DHYDRO_NUMPY_INCLUDE={tools['numpy_include']}"], log, env)
        run("build", pkg, [tools["cmake"], "--build", str(build_dir), "--parallel", jobs], log, env)
        run("install", pkg, [tools["cmake"], "--install", str(build_dir)], log, env)
        manifest = build_dir / "install_manifest.txt"
        installed += [Path(line) for line in manifest.read_text().splitlines() if line]
    return installed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--force", action="store_true", help="rebuild even when the stamp is current")
    args = parser.parse_args(argv)
    prefix = Path(sys.prefix)
    try:
        key = cache_key(prefix)
        cache = prefix / f".interfaces-{key}"
        if not args.force and up_to_date(cache):
            print(f"build_interfaces: {', '.join(PACKAGES)} up to date ({cache.name})")
            return 0
        tools = tool_paths(prefix)
        remove_previous(prefix, keep=cache)
        for f in installed_files(cache):                  # --force, or files of this key gone
            if f.is_file() or f.is_symlink():
                f.unlink()
        shutil.rmtree(cache, ignore_errors=True)
        start = time.monotonic()
        installed = build(prefix, cache, tools)
        (cache / STAMP).write_text("".join(f"{f}\n" for f in installed))
        print(f"build_interfaces: built and installed {', '.join(PACKAGES)} into {prefix} "
              f"in {time.monotonic() - start:.0f} s ({cache.name})")
        return 0
    except BuildError as e:
        print(f"build_interfaces: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
