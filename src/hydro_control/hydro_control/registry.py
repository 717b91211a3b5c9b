"""The controllers by name and their gains: the one factory and the one gain loader (no rclpy).

* :func:`make_controller` ``(name, model, gains, dt)`` — the controller ``name`` of
  :data:`CONTROLLERS` (a plain table of classes) on ``model`` (the nominal model:
  hydro_sim.model.load_model) with the gains of :func:`load_gains`. The controller node, the
  in-process runner, the experiments and the tests all build their controllers here.
* :func:`load_gains` ``(controller, source, model=…, robot=…)`` — a gains file (a path, or a bare
  name under config/controllers; default: the controller's own files, :data:`DEFAULT_FILES`) or a
  mapping → the checked gains: the file's ``gains:`` overlaid by its ``robots: {<robot>: …}``
  section, every ``calibrate`` (the gains declared ``Gain(…, calibrate=True)``: k1, k2 of the
  velocity/computed-force family) identified by :func:`hydro_control.calibration.calibrate` on
  ``model`` — the model the controller gets — or taken from a ``calibration`` already at hand.
* The one check of a gain's name, type and range is the schema generated from its controller's
  GAINS table (:func:`hydro_control.base.check_gains`; :func:`gains_schema` for a whole file; docs/CONFIG.md
  lists them): a file, a mapping and a run-time :meth:`~hydro_control.base.Controller.set_gains`
  get the same message, e.g. ``gains.Kp: must be within [0, 1000], got -1.0`` (a file's prefixed
  with its path). The controllers check only relations between gains (``payload_min ≤ payload_max``).
"""
from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import yaml
from pydantic import create_model

from hydro_common.paths import config_directory
from hydro_common.schema import Schema, field, validate

from .adaptive import AdaptiveComputedForce
from .backstepping import BacksteppingController
from .base import CALIBRATE, Controller, Gain, GainError, check_gains, gains_model
from .calibration import calibrate
from .computed_force import ComputedForceControl, VelocityControl
from .mccpm import MCCPM, ComputedForceMCCPM, VelocityMCCPM
from .pid import PIDController, PIDForce, PIDPosition

__all__ = ["CONTROLLERS", "DEFAULT_FILES", "FAMILIES", "GAINS_FILES", "CALIBRATED", "make_controller",
           "load_gains", "read_gains_file", "controller_class", "gains_schema", "gain_table", "gains_path",
           "model_name", "GainError"]

#: name → controller class (the controller node's ``controller`` parameter, RunSpec.controller)
CONTROLLERS: dict[str, type[Controller]] = {
    "velocity": VelocityControl,
    "computed_force": ComputedForceControl,
    "velocity+mccpm": VelocityMCCPM,
    "computed_force+mccpm": ComputedForceMCCPM,
    "pid_position": PIDPosition,
    "pid_force": PIDForce,
    "backstepping": BacksteppingController,
    "adaptive_computed_force": AdaptiveComputedForce,
}
#: name → its default gains files in config/controllers (later files override earlier ones)
DEFAULT_FILES: dict[str, tuple[str, ...]] = {
    "velocity": ("velocity",),
    "computed_force": ("computed_force",),
    "velocity+mccpm": ("velocity", "mccpm"),
    "computed_force+mccpm": ("computed_force", "mccpm"),
    "pid_position": ("pid_position",),
    "pid_force": ("pid_force",),
    "backstepping": ("backstepping",),
    "adaptive_computed_force": ("adaptive_computed_force",),
}
#: gain families (one GAINS table each, one section of docs/CONFIG.md) → the class that declares it
FAMILIES: dict[str, type] = {
    "velocity": VelocityControl,
    "computed_force": ComputedForceControl,
    "mccpm": MCCPM,
    "pid": PIDController,
    "backstepping": BacksteppingController,
    "adaptive_computed_force": AdaptiveComputedForce,
}
#: every gains file shipped in config/controllers → its family (a test keeps this complete)
GAINS_FILES = {"velocity": "velocity", "computed_force": "computed_force", "mccpm": "mccpm",
               "pid_position": "pid", "pid_position_bench": "pid", "pid_force": "pid", "pid_force_bench": "pid",
               "backstepping": "backstepping", "adaptive_computed_force": "adaptive_computed_force"}


class AnyGains:
    """Every family's gains (the schema of a gains file of no known family; a key of two families
    is declared as the first of them declares it)."""
    GAINS: dict[str, Gain] = {key: g for cls in reversed(FAMILIES.values()) for key, g in cls.GAINS.items()}


#: the keys some controller lets ``calibrate`` identify
CALIBRATED = tuple(key for key, g in AnyGains.GAINS.items() if g.calibrate)


def controller_class(name: str) -> type[Controller]:
    """The class of a controller name; GainError naming the known ones for another."""
    if name not in CONTROLLERS:
        raise GainError(f"unknown controller {name!r} (one of {', '.join(CONTROLLERS)})")
    return CONTROLLERS[name]


def _owner(family: str | None):
    """The class whose GAINS a family, controller name or None (any gain) stands for."""
    if family is None:
        return AnyGains
    if family in FAMILIES:
        return FAMILIES[family]
    return controller_class(family)


def gain_table(family: str | None) -> dict[str, Gain]:
    """A family's GAINS table, a controller's (registry name), or for None every family's gains."""
    return _owner(family).GAINS


@functools.lru_cache(maxsize=None)
def gains_schema(family: str | None) -> type[Schema]:
    """The schema of a gains file of ``family`` (FAMILIES or a controller name; None: any gain):
    ``gains:`` and ``robots: {<robot>: …}`` mappings of that family's gains (base.gains_model)."""
    owner = _owner(family)
    gains = gains_model(owner)
    label = (family or "any").replace("+", "_")
    return create_model(f"GainsFile_{label}", __base__=Schema, __doc__="A gains file.",
                        gains=(gains, field(None, default_doc="{}", desc="the gains (every robot)")),
                        robots=(dict[str, gains], field({}, desc="per robot: gains that override 'gains'")))


def gains_path(name_or_path) -> Path:
    """A gains file: a path, or a bare name under config/controllers (``pid_position``)."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = config_directory("hydro_control") / "controllers" / f"{name_or_path}.yaml"
    if not path.is_file():
        raise GainError(f"gains file {path} not found")
    return path


def read_gains_file(name_or_path, robot: str | None = None, controller: str | None = None) -> dict:
    """One gains file: its ``gains:`` mapping overlaid by ``robots: {<robot>: {...}}`` for ``robot``,
    checked against the schema of ``controller`` (a registry name or a FAMILIES key), else of the
    family GAINS_FILES gives the file, else against every controller's gains; ``calibrate`` values
    are left as they are (:func:`load_gains` resolves them)."""
    path = gains_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise GainError(f"{path}: not valid YAML: {exc}") from None
    validate(gains_schema(controller or GAINS_FILES.get(path.stem)), data, str(path), error=GainError)
    gains = dict(data.get("gains") or {})
    gains.update((data.get("robots") or {}).get(robot) or {})
    return gains


def model_name(model) -> str | None:
    """The description name of a model (robot, platform or bench): the ``robots:`` section it gets."""
    for attr in ("robot", "platform"):
        if hasattr(model, attr):
            return getattr(model, attr).name
    return getattr(model, "name", None)


def load_gains(controller: str | None, source=None, *, model=None, robot: str | None = None,
               calibration=None) -> dict:
    """The gains of ``controller`` (a registry name; a FAMILIES key or None with a file ``source``),
    checked against its GAINS schema. ``source``: None — the controller's default files
    (:data:`DEFAULT_FILES`, merged in order; an empty mapping if it has none); a path or bare name of
    a gains file (:func:`read_gains_file`); a mapping (checked as ``gains``, the files not read).
    ``robot``: the ``robots:`` section that overrides a file's ``gains`` (default: ``model``'s
    name). Every ``calibrate`` is replaced by the identification on ``model`` (or ``calibration``, a
    result of :func:`hydro_control.calibration.calibrate` at hand); without either it stays."""
    if robot is None and model is not None:
        robot = model_name(model)
    if isinstance(source, dict):
        gains = check_gains(_owner(controller), source)
    elif source is None or source == "":
        if controller not in DEFAULT_FILES:
            controller_class(controller)        # an unknown name: GainError naming the known ones
        gains = {}
        for file in DEFAULT_FILES.get(controller, ()):
            default = config_directory("hydro_control") / "controllers" / f"{file}.yaml"
            if default.is_file():
                gains.update(read_gains_file(default, robot, GAINS_FILES.get(file, controller)))
    else:
        gains = read_gains_file(source, robot, controller)
    wants = [key for key, value in gains.items() if isinstance(value, str) and value == CALIBRATE]
    if wants and (model is not None or calibration is not None):
        result = calibration if calibration is not None else calibrate(model)
        for key in wants:
            if key not in result:
                raise GainError(f"gains.{key}: 'calibrate' identifies only {sorted(result)}")
            gains[key] = np.asarray(result[key]).tolist()
    return gains


def make_controller(name: str, model, gains=None, dt: float = 1e-3, *, calibration=None) -> Controller:
    """The controller ``name`` on ``model`` (the nominal model) with :func:`load_gains` of ``gains``
    (None: its default files; a file; a mapping), ``calibrate`` identified on ``model`` (or taken
    from ``calibration``), run every ``dt`` s."""
    cls = controller_class(name)
    return cls(model, load_gains(name, gains, model=model, calibration=calibration), dt)
