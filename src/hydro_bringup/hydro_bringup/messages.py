"""Message types by name, message ↔ plain data (ros2cli's YAML form), without rosidl_runtime_py."""
from __future__ import annotations

import array
import difflib
import importlib

import numpy as np


def import_type(name: str):
    """'sensor_msgs/msg/JointState' (or 'sensor_msgs/JointState') → the message class."""
    parts = name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"bad message type {name!r} (expected pkg/msg/Type)")
    try:
        module = importlib.import_module(f"{parts[0]}.{parts[1]}")
    except ImportError:
        raise ValueError(f"unknown message type {name!r} (no interface package {parts[0]!r})") from None
    if not isinstance(getattr(module, parts[2], None), type):
        near = difflib.get_close_matches(parts[2], [n for n in dir(module) if not n.startswith("_")], n=1)
        hint = f" (did you mean {parts[0]}/{parts[1]}/{near[0]}?)" if near else ""
        raise ValueError(f"unknown message type {name!r}{hint}")
    return getattr(module, parts[2])


def one_line(exc: Exception) -> str:
    """An error as one line: a YAML parse error as its problem and column (PyYAML's message spans
    five lines with a caret), anything else its message with the lines joined."""
    mark = getattr(exc, "problem_mark", None)
    if getattr(exc, "problem", None) and mark is not None:
        return f"not valid YAML: {exc.problem} at column {mark.column + 1}"
    return " ".join(line.strip() for line in str(exc).splitlines() if line.strip())


def type_name(cls) -> str:
    module = cls.__module__.split(".")
    return f"{module[0]}/{module[1]}/{cls.__name__}"


def to_data(msg):
    """Nested dict/list/scalars of a message, in field order (as ros2 topic echo prints them)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {field: to_data(getattr(msg, field)) for field in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple, array.array, np.ndarray)):
        return [to_data(v) for v in msg]
    if isinstance(msg, bytes):
        return list(msg)
    if isinstance(msg, (np.floating,)):
        return float(msg)
    if isinstance(msg, (np.integer,)):
        return int(msg)
    return msg


def set_fields(msg, values: dict):
    """Fill a message from nested data (as ros2 topic pub does with its YAML argument)."""
    if not isinstance(values, dict):
        raise ValueError(f"expected a mapping of fields for {type(msg).__name__}, got {values!r}")
    fields = msg.get_fields_and_field_types()
    for key, value in values.items():
        if key not in fields:
            raise ValueError(f"{type(msg).__name__} has no field {key!r} (fields: {', '.join(fields)})")
        current = getattr(msg, key)
        if hasattr(current, "get_fields_and_field_types"):
            set_fields(current, value)
        elif isinstance(current, list) and fields[key].startswith("sequence<") and "/" in fields[key]:
            inner = fields[key][len("sequence<"):].rstrip(">").split(",")[0]
            cls = import_type(inner.replace("/", "/msg/", 1) if inner.count("/") == 1 else inner)
            items = []
            for v in value:
                item = cls()
                set_fields(item, v)
                items.append(item)
            setattr(msg, key, items)
        else:
            setattr(msg, key, value)
    return msg
