"""Model mismatch as data: the machine the plant simulates differs from the model the controllers get
(no rclpy).

A mismatch is a mapping of named perturbations applied to a deep copy of a robot, platform or bench
description — the *machine*; the controllers, the feedforward and the trajectory node keep loading
the nominal description — the *model*. Keys (``<key>`` for every actuator, ``<key>.<actuator>`` for
one; docs/CONFIG.md "Mismatch"):

=================  =========================================================================
bulk_modulus       the oil's β₀ (hydraulics.fluid)
valve_flow_gain    every metering edge's flow gain (rated_flow, k_q or the orifice C_q)
valve_lap          the laps of every edge (absolute value only: a normalised lap)
leakage            the internal leakage coefficient
friction           Coulomb, static and viscous friction (and LuGre σ₀, σ₁, σ₂)
payload_mass       the payload's mass and inertia together (platform ``payload``; a serial robot's
                   ``fixed_links``, e.g. hdhsm7's 3 t load L8)
link_mass          every link's mass and inertia (serial ``links``; the platform body and legs)
supply_pressure    a constant supply's pressure; a pump's pressure, cracking and full-open
                   pressures together
supply_flow        a pump's flow
=================  =========================================================================

Values: ``-30%`` / ``+20 %`` relative, ``x2`` (also ``×2``, ``*2``) a factor, a plain number (or
``=1.2e9``) absolute. Named sets live in config/mismatch/*.yaml (``typical``: β −30 %, valves
−15 %, friction ×2, payload +20 %); ``none`` or an empty mapping is the exact model. An unknown key
or actuator is refused with the nearest valid name.
"""
from __future__ import annotations

import copy
import difflib
import re
import tempfile
from pathlib import Path

import yaml

from hydro_common.errors import ModelError
from hydro_common.paths import config_directory, read_description
from hydro_dynamics.urdf_gen import generate_urdf

KEYS = ("bulk_modulus", "valve_flow_gain", "valve_lap", "leakage", "friction", "payload_mass", "link_mass",
        "supply_pressure", "supply_flow")
#: keys that may name one actuator (``valve_flow_gain.leg1``)
PER_ACTUATOR = ("valve_flow_gain", "valve_lap", "leakage", "friction")
#: keys a relative change or factor makes no sense for
ABSOLUTE_ONLY = ("valve_lap",)
#: keys that take only a relative change or factor (the valve's flow gain has three YAML forms)
RELATIVE_ONLY = ("valve_flow_gain", "leakage", "friction", "payload_mass", "link_mass")
NONE = ("", "none", "ideal", "nominal")

_NUMBER = r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?"


class Change(tuple):
    """(op, value): op 'scale' (value the factor) or 'set' (value the absolute number)."""

    def __new__(cls, op, value):
        return super().__new__(cls, (op, float(value)))

    @property
    def op(self):
        return self[0]

    @property
    def value(self):
        return self[1]

    def apply(self, x: float) -> float:
        return self.value * float(x) if self.op == "scale" else self.value

    def __str__(self):
        if self.op == "set":
            return f"={self.value:g}"
        pct = 100.0 * (self.value - 1.0)
        return f"{pct:+g} %" if abs(pct) < 100 and abs(pct - round(pct)) < 1e-9 else f"×{self.value:g}"


def parse_value(text, where: str) -> Change:
    """'-30%' → scale 0.7, 'x2' → scale 2, '1.2e9' / '=1.2e9' / 1.2e9 → set."""
    if isinstance(text, bool):
        raise ModelError(f"{where}: expected '-30%', 'x2' or a number, got {text!r}")
    if isinstance(text, (int, float)):
        return Change("set", text)
    s = str(text).strip().replace(" ", "").replace("−", "-")
    if m := re.fullmatch(rf"({_NUMBER})%", s):
        return Change("scale", 1.0 + float(m.group(1)) / 100.0)
    if m := re.fullmatch(rf"[x×*]({_NUMBER})", s):
        return Change("scale", float(m.group(1)))
    if m := re.fullmatch(rf"=?({_NUMBER})", s):
        return Change("set", float(m.group(1)))
    raise ModelError(f"{where}: expected a relative change ('-30%'), a factor ('x2') or a number, got {text!r}")


def _nearest(word, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else f" (known: {', '.join(options)})"


def mismatch_directory():
    return config_directory() / "mismatch"


def named_sets() -> list[str]:
    d = mismatch_directory()
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def read_named(name: str) -> dict:
    """The ``mismatch:`` mapping of config/mismatch/<name>.yaml."""
    path = mismatch_directory() / f"{name}.yaml"
    if not path.is_file():
        raise ModelError(f"unknown mismatch set {name!r}{_nearest(name, named_sets() or ['none'])}")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ModelError(f"{path}: not valid YAML: {exc}") from None
    extra = set(data) - {"mismatch", "description"}
    if extra:
        raise ModelError(f"{path}: unknown key {sorted(extra)[0]!r} (a set has 'description' and 'mismatch')")
    return dict(data.get("mismatch") or {})


def parse(spec, where: str = "mismatch") -> dict[str, Change]:
    """A mismatch from a set name (``typical``), ``key=value,…`` text, a mapping, or None/'none'.
    Names and ``key=value`` items combine left to right: ``typical,friction=x3``."""
    if spec is None:
        return {}
    if isinstance(spec, dict):
        items = list(spec.items())
    else:
        items = []
        for part in (p.strip() for p in str(spec).split(",")):
            if part.lower() in NONE:
                continue
            if "=" in part:
                key, value = part.split("=", 1)
                items.append((key.strip(), value.strip() if not value.startswith("=") else value))
            else:
                items += list(read_named(part).items())
    out = {}
    for key, value in items:
        key = str(key)
        base, _, actuator = key.partition(".")
        if base not in KEYS:
            raise ModelError(f"{where}: unknown key {base!r}{_nearest(base, KEYS)}")
        if actuator and base not in PER_ACTUATOR:
            raise ModelError(f"{where}.{key}: {base} is one value for the machine, not per actuator")
        change = parse_value(value, f"{where}.{key}")
        if base in ABSOLUTE_ONLY and change.op != "set":
            raise ModelError(f"{where}.{key}: give an absolute value (a normalised lap), got {value!r}")
        if base in RELATIVE_ONLY and change.op != "scale":
            raise ModelError(f"{where}.{key}: give a relative change ('-15%') or a factor ('x2'), got {value!r}")
        out[key] = change
    return out


def describe(mismatch: dict[str, Change]) -> str:
    """'bulk_modulus −30 %, friction ×2' (or 'none')."""
    return ", ".join(f"{k} {v}" for k, v in mismatch.items()) or "none"


def as_text(mismatch: dict[str, Change]) -> str:
    """The ``key=value,…`` form :func:`parse` reads back (a plant-node parameter)."""
    def value(c):
        return f"={c.value!r}" if c.op == "set" else f"x{c.value!r}"
    return ",".join(f"{k}={value(c)}" for k, c in mismatch.items())


# -- applying it ------------------------------------------------------------------------------------
def _scale_body(body: dict, change: Change):
    """A body's mass and inertia scaled together (the same shape, density × factor)."""
    if change.op != "scale":
        raise ModelError("a mass change must be relative")
    body["mass"] = change.apply(body["mass"])
    for key in ("inertia", "inertia_kgmm2"):
        if key in body:
            body[key] = [[change.value * float(x) for x in row] for row in body[key]]
    for key in ("inertia_transverse",):
        if key in body:
            body[key] = change.apply(body[key])


def _valve(spec: dict, change: Change):
    valve = spec.setdefault("valve", {})
    if "rated_flow" in valve:
        valve["rated_flow"] = change.apply(valve["rated_flow"])
    elif "k_q" in valve:
        k = valve["k_q"]
        valve["k_q"] = [change.apply(x) for x in k] if isinstance(k, list) else change.apply(k)
    else:
        valve["discharge_coefficient"] = change.apply(valve["discharge_coefficient"])


def _actuator(spec: dict, key: str, change: Change):
    if key == "valve_flow_gain":
        _valve(spec, change)
    elif key == "valve_lap":
        spec.setdefault("valve", {})["laps"] = change.value
    elif key == "leakage":
        leak = spec.setdefault("leakage", {})
        leak["internal"] = change.apply(leak.get("internal", 0.0))
    elif key == "friction":
        fr = spec.setdefault("friction", {})
        for k in ("coulomb", "static", "viscous", "sigma0", "sigma1", "sigma2"):
            if k in fr:
                fr[k] = change.apply(fr[k])


def apply(desc: dict, mismatch: dict[str, Change], where: str = "mismatch") -> dict:
    """A deep copy of a description with the mismatch applied (the machine's description)."""
    if not mismatch:
        return desc
    desc = copy.deepcopy(desc)
    hyd = desc.setdefault("hydraulics", {})
    actuators = hyd.get("actuators", {})
    for name in list(actuators):
        actuators[name] = copy.deepcopy(actuators[name])     # YAML anchors share one spec
    for key, change in mismatch.items():
        base, _, one = key.partition(".")
        if base in PER_ACTUATOR:
            if one and one not in actuators:
                raise ModelError(f"{where}.{key}: no actuator {one!r}{_nearest(one, list(actuators))}")
            for name in [one] if one else list(actuators):
                _actuator(actuators[name], base, change)
        elif base == "bulk_modulus":
            fluid = hyd.setdefault("fluid", {})
            fluid["bulk_modulus"] = change.apply(fluid.get("bulk_modulus", 1.5e9))
        elif base in ("supply_pressure", "supply_flow"):
            sup = hyd.setdefault("supply", {})
            if base == "supply_flow":
                if sup.get("type") != "pump":
                    raise ModelError(f"{where}.{key}: the supply is a constant-pressure source, it has no flow")
                sup["pump_flow"] = change.apply(sup["pump_flow"])
            else:
                for k in ("pressure", "cracking_pressure", "full_open_pressure"):
                    if k in sup:
                        sup[k] = change.apply(sup[k])
        elif base == "payload_mass":
            if desc.get("type") == "parallel_platform":
                if "payload" not in desc:
                    raise ModelError(f"{where}.{key}: {desc.get('name')} has no payload")
                _scale_body(desc["payload"], change)
            elif desc.get("fixed_links"):
                desc["fixed_links"] = copy.deepcopy(desc["fixed_links"])
                for body in desc["fixed_links"]:
                    _scale_body(body, change)
            else:
                raise ModelError(f"{where}.{key}: {desc.get('name')} has no payload (no fixed_links)")
        elif base == "link_mass":
            if desc.get("type") == "parallel_platform":
                _scale_body(desc["platform"], change)
                for part in ("cylinder", "piston"):
                    _scale_body(desc["legs"][part], change)
            elif desc.get("type") == "actuator_bench":
                desc["bench"]["mass"] = change.apply(desc["bench"]["mass"])
            else:
                desc["links"] = copy.deepcopy(desc["links"])
                for body in desc["links"]:
                    _scale_body(body, change)
    desc["name"] = desc.get("name", "machine")
    return desc


def machine_description(robot, mismatch) -> tuple:
    """(path, description) of the machine: the robot's description (a name, a YAML path or a
    (path, description) pair) with ``mismatch`` (anything :func:`parse` takes) applied. A serial
    robot whose masses change gets its URDF generated from the changed description
    (hydro_dynamics.urdf_gen, which a test keeps equal to the committed URDFs) in a private
    directory, since its rigid-body model is read from the URDF."""
    path, desc = robot if isinstance(robot, tuple) else read_description(robot)
    changes = parse(mismatch, f"{desc.get('name', 'robot')}.mismatch")
    if not changes:
        return path, desc
    machine = apply(desc, changes, f"{desc.get('name', 'robot')}.mismatch")
    masses = any(k.split(".")[0] in ("payload_mass", "link_mass") for k in changes)
    if masses and desc.get("type", "serial") == "serial":
        directory = Path(tempfile.mkdtemp(prefix="hydro-machine-"))
        (directory / machine["urdf"]).write_text(generate_urdf(machine))
        path = directory / Path(path).name
    return Path(path), machine
