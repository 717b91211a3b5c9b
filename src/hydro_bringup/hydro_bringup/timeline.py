"""The signals ``hydro view`` plots, on the plant's time axis (no rclpy): from a bag, or filled live.

A :class:`Timeline` holds, per sample k of ``joint_states``: the time t_k, q_k, and — matched by
their stamp (step k, time t_k; docs/topics.md) — the reference's q_d, the chamber pressures p_A,
p_B (Pa abs), spool and actuator length of ``hydraulics/state``, and the valve command answering
state k. A topic missing for some samples is held from its last value (before its first value:
its first value); a topic absent from the whole run stays NaN and its series is not drawn.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from hydro_common.errors import ModelError
from hydro_common.layout import HYDRAULICS, REFERENCE, VALVE_COMMAND, LayoutError

FIELDS = ("q", "q_d", "p_a", "p_b", "spool", "length", "u")


class Timeline:
    """Aligned samples: ``t`` (N,), ``q``/``q_d`` (N, nq), ``p_a``/``p_b``/``spool``/``length``/``u``
    (N, n_act); ``has[field]`` says whether the run carried it."""

    def __init__(self, joint_names, actuator_names, t, **arrays):
        self.joint_names = list(joint_names)
        self.actuator_names = list(actuator_names)
        self.t = np.asarray(t, dtype=float)
        n, nq, na = len(self.t), len(self.joint_names), len(self.actuator_names)
        self.has = {}
        for name in FIELDS:
            width = nq if name in ("q", "q_d") else na
            value = arrays.get(name)
            value = np.full((n, width), np.nan) if value is None else np.asarray(value, dtype=float)
            if value.shape != (n, width):
                raise ValueError(f"{name}: need shape {(n, width)}, got {value.shape}")
            self.has[name] = bool(np.isfinite(value).any())
            setattr(self, name, value)

    def __len__(self) -> int:
        return len(self.t)

    def index_at(self, t: float) -> int:
        """The last sample at or before time t (the first one before the run)."""
        return max(int(np.searchsorted(self.t, t + 1e-9, side="right")) - 1, 0)

    def window(self, i: int, seconds: float, max_points: int = 400) -> np.ndarray:
        """Indices of the samples within ``seconds`` up to sample i, at most ``max_points`` of them
        evenly strided, always ending exactly at i (so a chart's last point is the current value)."""
        j0 = int(np.searchsorted(self.t, self.t[i] - seconds, side="left"))
        count = i - j0 + 1
        stride = max(1, -(-count // max_points))
        return np.arange(i, j0 - 1, -stride)[::-1]

    def sample(self, i: int) -> dict:
        return {"t": float(self.t[i]), **{name: getattr(self, name)[i] for name in FIELDS}}


def _held(times: np.ndarray, stamped: dict, width: int) -> np.ndarray:
    """Values keyed by µs time, on the time axis, held forward (and back before the first one)."""
    out = np.full((len(times), width), np.nan)
    if not stamped:
        return out
    keys = np.round(times * 1e6).astype(np.int64)
    last, first = None, None
    for k, key in enumerate(keys):
        value = stamped.get(int(key))
        if value is not None and len(value) == width:
            last = value
            first = k if first is None else first
        if last is not None:
            out[k] = last
    if first:
        out[:first] = out[first]
    return out


@dataclass
class BagRun:
    """The plant-loop messages of a bag, as recorded (a lockstep re-send is there twice): joint
    names; ``joints`` [(t, q, q̇, effort)] in bag order; ``hyd`` [(t, rows)] of hydraulics/state;
    and by stamp (µs) the reference's q_d, desired_joint_states' positions and the valve commands."""
    names: list | None = None
    joints: list = field(default_factory=list)
    hyd: list = field(default_factory=list)
    ref: dict = field(default_factory=dict)
    desired: dict = field(default_factory=dict)
    cmd: dict = field(default_factory=dict)
    #: the plant's ground_truth/joint_states and ground_truth/hydraulics/state (a machine with
    #: sensors other than ideal), kept apart from what the sensors measured
    truth_joints: list = field(default_factory=list)
    truth_hyd: list = field(default_factory=list)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def read_run(path) -> BagRun:
    """Read a bag recorded by ``hydro launch --record`` or ``hydro bag record`` (MCAP or sqlite3;
    any namespace): the one reader of ``hydro view`` and ``hydro report``. Messages the layouts
    reject are skipped (the plant rejects them too)."""
    path = Path(path)
    if not path.exists():
        raise ModelError(f"{path}: no such bag")
    run = BagRun()
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            for conn, _, raw in reader.messages():
                topic = conn.topic
                leaf = topic.rsplit("/", 1)[-1]
                if leaf not in ("joint_states", "desired_joint_states", "reference", "valve_command") \
                        and not topic.endswith("hydraulics/state"):
                    continue
                msg = reader.deserialize(raw, conn.msgtype)
                truth = "ground_truth/" in topic
                try:
                    if truth and leaf == "joint_states":
                        run.truth_joints.append((_stamp(msg), np.array(msg.position, dtype=float),
                                                 np.array(msg.velocity, dtype=float)))
                    elif truth:
                        (_, t), values = HYDRAULICS.read(msg)
                        run.truth_hyd.append((t, values.copy()))
                    elif leaf == "joint_states":
                        run.names = list(msg.name)
                        position = np.array(msg.position, dtype=float)
                        velocity = np.array(msg.velocity, dtype=float)    # empty: not measured
                        run.joints.append((_stamp(msg), position,
                                           velocity if velocity.size else np.full(position.size, np.nan),
                                           np.array(msg.effort, dtype=float)))
                    elif leaf == "desired_joint_states":
                        run.desired[round(_stamp(msg) * 1e6)] = np.array(msg.position, dtype=float)
                    elif leaf == "reference":
                        (_, t), values = REFERENCE.read(msg)
                        run.ref[round(t * 1e6)] = values[0].copy()
                    elif leaf == "valve_command":
                        (_, t), values = VALVE_COMMAND.read(msg)
                        run.cmd[round(t * 1e6)] = values.copy()
                    else:
                        (_, t), values = HYDRAULICS.read(msg)
                        run.hyd.append((t, values.copy()))
                except LayoutError:
                    continue
    except ModelError:
        raise
    except Exception as exc:                     # rosbags' own errors: not a bag, unknown storage
        raise ModelError(f"{path}: cannot read the bag ({exc})") from exc
    return run


def read_bag(path) -> Timeline:
    """The :class:`Timeline` of a bag (:func:`read_run`), one sample per plant step."""
    run = read_run(path)
    if not run.joints:
        raise ModelError(f"{path}: no joint_states in the bag")
    joints = sorted(run.joints, key=lambda s: s[0])
    t = np.array([s[0] for s in joints])
    keep = np.concatenate([[True], np.diff(t) > 0])          # a lockstep re-send repeats a state
    t = t[keep]
    q = np.array([s[1] for s, k in zip(joints, keep) if k])
    hyd = {round(th * 1e6): rows for th, rows in run.hyd}
    cmd = run.cmd
    n_act = len(next(iter(hyd.values()))[0]) if hyd else (len(next(iter(cmd.values()))) if cmd else 0)
    arrays = {"q": q, "q_d": _held(t, run.ref or run.desired, q.shape[1]), "u": _held(t, cmd, n_act)}
    for r, name in enumerate(("p_a", "p_b", "spool", "length")):
        arrays[name] = _held(t, {k: v[r] for k, v in hyd.items()}, n_act)
    return Timeline(run.names, [f"a{i + 1}" for i in range(n_act)], t, **arrays)


class LiveTimeline:
    """A bounded live history (the newest ``capacity`` samples), appended once per view frame."""

    def __init__(self, joint_names, actuator_names, capacity: int = 4000):
        self.joint_names, self.actuator_names = list(joint_names), list(actuator_names)
        self.capacity = int(capacity)
        self._rows: list[dict] = []

    def append(self, t: float, **values) -> None:
        if self._rows and t <= self._rows[-1]["t"]:
            return
        self._rows.append({"t": float(t), **values})
        if len(self._rows) > self.capacity:
            del self._rows[: len(self._rows) - self.capacity]

    def __len__(self) -> int:
        return len(self._rows)

    def snapshot(self) -> Timeline:
        nq, na = len(self.joint_names), len(self.actuator_names)
        out = {}
        for name in FIELDS:
            width = nq if name in ("q", "q_d") else na
            out[name] = np.array([r.get(name) if r.get(name) is not None else np.full(width, np.nan)
                                  for r in self._rows]).reshape(len(self._rows), width)
        return Timeline(self.joint_names, self.actuator_names, [r["t"] for r in self._rows], **out)
