"""Where hydro's configuration lives (the ament index first, then the source tree) and the one reader
of robot, platform and bench descriptions, which validates them against their schema (no rclpy)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import yaml

try:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
except ImportError:                # no ROS installed: this interpreter's prefix and the source tree only
    get_package_share_directory = None

from .descriptions import validate_description
from .errors import ModelError

# the package that installs config/robots into share/<pkg>/config (setup.py: config=["robots"])
CONFIG_PACKAGE = "hydro_common"


def share_directory(package: str = CONFIG_PACKAGE) -> Path | None:
    """share/<package> from the ament index (AMENT_PREFIX_PATH), else from this interpreter's prefix."""
    if get_package_share_directory is not None:
        try:
            return Path(get_package_share_directory(package))
        except (PackageNotFoundError, OSError):   # OSError: AMENT_PREFIX_PATH unset
            pass
    candidate = Path(sys.prefix) / "share" / package
    return candidate if (candidate / "package.xml").is_file() else None


def config_directory(package: str = CONFIG_PACKAGE) -> Path:
    """The ``config`` folder: HYDRO_CONFIG_DIR if set, share/<package>/config, or the source tree's."""
    override = os.environ.get("HYDRO_CONFIG_DIR")
    if override:
        return Path(override)
    share = share_directory(package)
    if share is not None and (share / "config").is_dir():
        return share / "config"
    source = Path(__file__).resolve().parents[3] / "config"
    if source.is_dir():
        return source
    raise FileNotFoundError(
        f"hydro config not found: {package} is not in the ament index (set AMENT_PREFIX_PATH) and "
        f"no source tree config/ next to {Path(__file__).resolve().parents[3]}")


def robots_directory() -> Path:
    """config/robots: robot, platform and bench descriptions (YAML) and the generated URDFs."""
    return config_directory() / "robots"


def read_description(name: str) -> tuple[Path, dict]:
    """(path, parsed YAML) of ``config/robots/<name>.yaml`` or of a path to such a YAML — the one
    place a robot, platform or bench description is found and read. The description is validated
    against its schema (:mod:`hydro_common.descriptions`, docs/CONFIG.md); errors name the file and
    the key."""
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = robots_directory() / f"{name}.yaml"
    if not path.is_file():
        directory = robots_directory()
        known = ", ".join(sorted(p.stem for p in directory.glob("*.yaml"))) if directory.is_dir() else "none"
        raise ModelError(f"unknown robot {name!r}: no {path} (available: {known})")
    try:
        description = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ModelError(f"{path}: not valid YAML: {exc}") from None
    validate_description(description, str(path))
    return path, description
