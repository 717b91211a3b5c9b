"""The controllers by name, as the controller node and the experiments select them (no rclpy).

``make_controller(name, model, gains, dt)`` builds one; ``gains`` is a mapping, or the path or bare
name of a YAML file in config/controllers (default: the controller's own file there) whose
``gains:`` mapping is read. A gains file is validated against the schema generated from its
controller family's GAINS table (:func:`gains_schema`; unknown keys with the nearest name, types,
ranges; docs/CONFIG.md lists them), every value again by the controller (GainError names a bad
key); the value ``calibrate`` (k1, k2 of the velocity/computed-force family) is identified on the
model by :func:`hydro_control.calibration.calibrate` at start.
"""
from __future__ import annotations

import functools
import importlib
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import yaml
from pydantic import AfterValidator, create_model
from pydantic_core import PydanticCustomError

from hydro_common.paths import config_directory
from hydro_common.schema import Schema, field, validate

from .base import Gain, GainError
from .calibration import calibrate

#: name → (module, class, default gains file(s) in config/controllers; later files override earlier)
CONTROLLERS = {
    "velocity": ("hydro_control.computed_force", "VelocityControl", "velocity.yaml"),
    "computed_force": ("hydro_control.computed_force", "ComputedForceControl", "computed_force.yaml"),
    "velocity+mccpm": ("hydro_control.mccpm", "VelocityMCCPM", ("velocity.yaml", "mccpm.yaml")),
    "computed_force+mccpm": ("hydro_control.mccpm", "ComputedForceMCCPM", ("computed_force.yaml", "mccpm.yaml")),
    "pid_position": ("hydro_control.pid", "PIDPosition", "pid_position.yaml"),
    "pid_force": ("hydro_control.pid", "PIDForce", "pid_force.yaml"),
    "backstepping": ("hydro_control.backstepping", "BacksteppingController", "backstepping.yaml"),
    "adaptive_computed_force": ("hydro_control.adaptive", "AdaptiveComputedForce", "adaptive_computed_force.yaml"),
}


#: the keys :func:`hydro_control.calibration.calibrate` identifies (value ``calibrate`` in a file)
CALIBRATED = ("k1", "k2")
#: gain families (one GAINS table each, docs/CONFIG.md) → (module, attribute path)
FAMILIES = {
    "velocity": ("hydro_control.computed_force", "VelocityControl.GAINS"),
    "computed_force": ("hydro_control.computed_force", "ComputedForceControl.GAINS"),
    "mccpm": ("hydro_control.mccpm", "MCCPM_GAINS"),
    "pid": ("hydro_control.pid", "PIDController.GAINS"),
    "backstepping": ("hydro_control.backstepping", "BacksteppingController.GAINS"),
    "adaptive_computed_force": ("hydro_control.adaptive", "AdaptiveComputedForce.GAINS"),
}
#: every gains file shipped in config/controllers → its family (a test keeps this complete)
GAINS_FILES = {"velocity": "velocity", "computed_force": "computed_force", "mccpm": "mccpm",
               "pid_position": "pid", "pid_position_bench": "pid", "pid_force": "pid", "pid_force_bench": "pid",
               "backstepping": "backstepping", "adaptive_computed_force": "adaptive_computed_force"}


def gain_table(family: str | None) -> dict[str, Gain]:
    """A family's GAINS table, a controller's (registry name), or for None every family's gains."""
    if family is None:
        merged = {}
        for name in FAMILIES:
            merged = {**gain_table(name), **merged}
        return merged
    if family in CONTROLLERS and family not in FAMILIES:
        return controller_class(family).GAINS
    module, attr = FAMILIES[family]
    table = importlib.import_module(module)
    for part in attr.split("."):
        table = getattr(table, part)
    return table


def _gain_value(key: str, gain: Gain):
    """The check of one gain's value: a number or a list of numbers (one per actuator) within
    [lower, upper], or ``calibrate`` where calibration identifies the key."""
    def check(value):
        values = value if isinstance(value, list) else [value]
        if value == "calibrate" and key in CALIBRATED:
            return value
        if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            also = ", or 'calibrate'" if key in CALIBRATED else ""
            hint = ""
            try:
                float(value)
                hint = " (YAML 1.1 reads 1e4 as a string: write 1.0e+4)"
            except (TypeError, ValueError):
                pass
            raise PydanticCustomError("gain_type", "expected a number or a list of numbers (one per actuator)"
                                      + also + ", got {got}" + hint, {"got": repr(value)})
        for v in values:
            if not (np.isfinite(v) and gain.lower <= v <= gain.upper):
                raise PydanticCustomError("gain_range", "must be within [{lo}, {hi}], got {got}",
                                          {"lo": f"{gain.lower:g}", "hi": f"{gain.upper:g}", "got": repr(v)})
        return value
    return check


@functools.lru_cache(maxsize=None)
def gains_schema(family: str | None) -> type[Schema]:
    """The schema of a gains file of ``family`` (FAMILIES or a controller name; None: any gain):
    ``gains:`` and ``robots: {<robot>: …}`` mappings of that family's gains."""
    table = gain_table(family)
    fields = {key: (Annotated[Any, AfterValidator(_gain_value(key, g))],
                    field(g.default, unit=g.unit, desc=g.doc, range_doc=f"[{g.lower:g}, {g.upper:g}]",
                          type_doc="number, list or 'calibrate'" if key in CALIBRATED else "number or list"))
              for key, g in table.items()}
    label = (family or "any").replace("+", "_")
    gains = create_model(f"Gains_{label}", __base__=Schema, __doc__=f"Gains of {family or 'any controller'}.",
                         **fields)
    return create_model(f"GainsFile_{label}", __base__=Schema, __doc__="A gains file.",
                        gains=(gains, field(None, default_doc="{}", desc="the gains (every robot)")),
                        robots=(dict[str, gains], field({}, desc="per robot: gains that override 'gains'")))


def controller_class(name: str):
    if name not in CONTROLLERS:
        raise GainError(f"unknown controller {name!r} (one of {', '.join(CONTROLLERS)})")
    module, cls, _ = CONTROLLERS[name]
    return getattr(importlib.import_module(module), cls)


def gains_path(name_or_path) -> Path:
    """A gains file: a path, or a bare name under config/controllers (``pid_position``)."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = config_directory("hydro_control") / "controllers" / f"{name_or_path}.yaml"
    if not path.is_file():
        raise GainError(f"gains file {path} not found")
    return path


def read_gains_file(name_or_path, robot: str | None = None, controller: str | None = None) -> dict:
    """The ``gains:`` mapping of a gains file, overlaid by ``robots: {<robot>: {...}}`` for ``robot``.
    The one reader of gains files: the node, the experiments and the tests all use it. The file is
    validated against the schema of ``controller`` (a registry name or a FAMILIES key), else of the
    family GAINS_FILES gives the file, else against every controller's gains."""
    path = gains_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise GainError(f"{path}: not valid YAML: {exc}") from None
    validate(gains_schema(controller or GAINS_FILES.get(path.stem)), data, str(path), error=GainError)
    gains = dict(data.get("gains") or {})
    gains.update((data.get("robots") or {}).get(robot) or {})
    return gains


def read_gains(name: str, gains=None, robot: str | None = None) -> dict:
    """The gains mapping: ``gains`` itself, a file (path or name in config/controllers), or the
    controller's default file(s), merged in order (an empty mapping if it has none)."""
    if isinstance(gains, dict):
        return dict(gains)
    if not gains:
        files = CONTROLLERS[name][2]
        merged = {}
        for file in (files,) if isinstance(files, str) else files:
            default = config_directory("hydro_control") / "controllers" / file
            if default.is_file():
                merged.update(read_gains_file(default, robot))
        return merged
    return read_gains_file(gains, robot, name)


def model_name(model) -> str | None:
    """The description name of a plant model (robot, platform or bench)."""
    for attr in ("robot", "platform"):
        if hasattr(model, attr):
            return getattr(model, attr).name
    return getattr(model, "name", None)


def resolve_gains(gains: dict, model, calibration=None) -> dict:
    """Replace every ``calibrate`` value by the identification on the model (or ``calibration``,
    a result of :func:`hydro_control.calibration.calibrate` already at hand)."""
    wants = [k for k, v in gains.items() if isinstance(v, str)]
    for key in wants:
        if gains[key] != "calibrate":
            raise GainError(f"gain '{key}' = {gains[key]!r}: a number, a list, or 'calibrate'")
    if wants:
        if calibration is None:
            calibration = calibrate(model)
        result = calibration
        for key in wants:
            if key not in result:
                raise GainError(f"gain '{key}': 'calibrate' identifies only {sorted(result)}")
            gains = dict(gains, **{key: np.asarray(result[key]).tolist()})
    return gains


def make_controller(name: str, model, gains=None, dt: float = 1e-3):
    cls = controller_class(name)
    return cls(model, resolve_gains(read_gains(name, gains, model_name(model)), model), dt)
