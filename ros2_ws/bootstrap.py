#!/usr/bin/env python3
"""Finish the pip route: make the venv look like a ROS 2 install prefix for our packages.

pip puts package markers and share/<pkg> (setup.py data_files) into <venv>/share, but its
console_scripts go to <venv>/bin, not to <prefix>/lib/<pkg>/ where `ros2 run` looks. This script
writes one executable per console_script entry point of each hydro package into
<venv>/lib/<pkg>/, and an environment file <venv>/setup.sh (also sourced by bin/activate) that
sets AMENT_PREFIX_PATH to the venv. Run it with the venv's python after `pip install`.

An editable install (`pip install -e`, `make dev`) installs no data files: for each package installed
editable this script writes its ament index marker and links share/<pkg>/package.xml, its config
folders (setup.py: config=[...]) and its launch files (launch=True) to the source tree, so an edit
there is seen at once, as the Python modules are.
"""
import ast
import json
import os
import shutil
import stat
import sys
from importlib import metadata
from pathlib import Path

PACKAGES = ("hydro_common", "hydro_dynamics", "hydro_sim", "hydro_control", "hydro_vision", "hydro_studies",
            "hydro_bringup")
MARK = "# hydro: AMENT_PREFIX_PATH"


def editable_source(dist) -> Path | None:
    """The source directory of a package installed editable (pip's direct_url.json), else None."""
    try:
        info = json.loads(dist.read_text("direct_url.json") or "{}")
    except ValueError:
        return None
    url = info.get("url", "")
    if not info.get("dir_info", {}).get("editable") or not url.startswith("file://"):
        return None
    return Path(url[len("file://"):])


def setup_data(source: Path) -> tuple[list, bool]:
    """(config folders, launch?) that source/setup.py passes to ament_python_package (read, not run)."""
    for node in ast.walk(ast.parse((source / "setup.py").read_text())):
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "ament_python_package":
            kw = {k.arg: ast.literal_eval(k.value) for k in node.keywords if k.arg in ("config", "launch")}
            return list(kw.get("config", [])), bool(kw.get("launch", False))
    raise ValueError(f"{source / 'setup.py'}: no ament_python_package(...) call")


def _link(path: Path, target: Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.is_dir():                     # a regular install's copy, in the prefix: not the source
        shutil.rmtree(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.symlink_to(target)


def link_share(prefix: Path, pkg: str, source: Path) -> None:
    """What a regular install puts into share/ for pkg, as links to the source tree."""
    marker = prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text("")
    share = prefix / "share" / pkg
    _link(share / "package.xml", source / "package.xml")
    folders, launch = setup_data(source)
    repo_config = (source / ".." / ".." / "config").resolve()     # as src/hydro_setup.py finds it
    for folder in folders:
        _link(share / "config" / folder, repo_config / folder)
    if launch:
        # a real folder with one link per launch file, as colcon --symlink-install lays it out: `ros2
        # launch PKG FILE` looks for FILE with os.walk, which does not enter a linked folder (a new
        # launch file needs another make dev)
        folder = share / "launch"
        if folder.is_symlink() or folder.is_file():
            folder.unlink()
        elif folder.is_dir():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        for path in sorted((source / "launch").glob("*.launch.py")):
            (folder / path.name).symlink_to(path)


def main() -> int:
    prefix = Path(sys.prefix)
    written, linked = [], []
    for pkg in PACKAGES:
        try:
            dist = metadata.distribution(pkg)
        except metadata.PackageNotFoundError:
            continue
        source = editable_source(dist)
        if source is not None:
            link_share(prefix, pkg, source)
            linked.append(pkg)
        elif not (prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg).exists():
            print(f"error: {pkg} has no ament index marker in {prefix}/share: reinstall it "
                  f"(make venv, or make dev for an editable install)", file=sys.stderr)
            return 1
        lib = prefix / "lib" / pkg
        lib.mkdir(parents=True, exist_ok=True)
        for ep in dist.entry_points:
            if ep.group != "console_scripts":
                continue
            module, _, func = ep.value.partition(":")
            exe = lib / ep.name
            # a Ctrl-C (ros2 launch's, a terminal's) while the node still imports: exit 0 (a stop, as after
            # it; ros2 launch: "finished cleanly"), no traceback from whichever import it hit (run_node installs its own)
            exe.write_text(f"#!{sys.executable}\n# generated by ros2_ws/bootstrap.py for `ros2 run {pkg} "
                           f"{ep.name}`\nimport signal\nimport sys\n"
                           f"signal.signal(signal.SIGINT, lambda *_: sys.exit(0))\n"
                           f"from {module} import {func}\n"
                           f"sys.exit({func}())\n")
            exe.chmod(exe.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
            written.append(f"{pkg}/{ep.name}")
    setup_sh = prefix / "setup.sh"
    setup_sh.write_text(f'{MARK}\nexport AMENT_PREFIX_PATH="{prefix}${{AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}}"\n')
    activate = prefix / "bin" / "activate"
    if activate.exists() and MARK not in activate.read_text():
        with activate.open("a") as fh:
            fh.write(f'\n{MARK}\n. "{setup_sh}"\n')
    print(f"ament prefix {prefix}: lib/{', lib/'.join(written) or '(no executables)'}"
          + (f"; share/ linked to the source of {', '.join(linked)} (editable)" if linked else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
