"""Labelled Float64MultiArray layouts of the topic contract (docs/topics.md): readers and writers,
without rclpy.

A matrix message has two dimensions, ``dim[0]`` rows and ``dim[1]`` columns, row-major:
``dim[0] = (row_label, rows, rows*cols)``, ``dim[1] = (col_label, cols, cols)``; a vector message one
dimension ``(label, size, size)``. A stamped array carries ``(step, time)`` in its two padding values
(``data_offset = 2``). Readers check labels, sizes, strides, the data length, the stamp and
finiteness, and reject anything else with a :class:`LayoutError` that says why; writers produce
exactly what the readers accept. Each topic's layout is one :class:`ArrayLayout` below, so a node,
a test or a bag report never spells out labels, offsets or ``reshape(5, n)`` itself::

    dims, offset, data = HYDRAULICS.encode(values, stamp=(k, t))   # values (5, n)
    reading = HYDRAULICS.read(msg)              # any object with .layout.dim/.data (rclpy, rosbags)
    reading.stamp, reading.values, HYDRAULICS.row(reading.values, "p_a")

The message objects themselves are built in :mod:`hydro_common.node` (``array_message``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

STAMP_SIZE = 2                               # stamped arrays: data_offset = 2, data[0:2] = (step, time)


class LayoutError(ValueError):
    """A message whose layout or content does not match the contract."""


class Reading(NamedTuple):
    """A checked message: ``stamp`` (step, time) or None, ``values`` (rows, cols) or (size,)."""
    stamp: tuple[int, float] | None
    values: np.ndarray


@dataclass(frozen=True)
class ArrayLayout:
    """The layout of one Float64MultiArray topic.

    ``labels``: (row label, column label) of a matrix or (label,) of a vector; ``rows``: the row
    counts a reader accepts (matrices); ``row_names``: what each row holds, when fixed; ``stamped``:
    whether the two padding values carry (step, time).
    """
    topic: str
    labels: tuple[str, ...]
    rows: tuple[int, ...] = ()
    row_names: tuple[str, ...] = ()
    stamped: bool = False
    #: rows that may hold NaN: "not measured" (a machine without that sensor, hydro_sim.sensors)
    nan_rows: tuple[str, ...] = ()

    @property
    def offset(self) -> int:
        return STAMP_SIZE if self.stamped else 0

    def dims(self, shape) -> list[tuple[str, int, int]]:
        """[(label, size, stride), ...] for values of ``shape`` ((rows, cols) or (size,))."""
        if len(self.labels) == 2:
            rows, cols = shape
            return [(self.labels[0], rows, rows * cols), (self.labels[1], cols, cols)]
        (size,) = shape
        return [(self.labels[0], size, size)]

    def encode(self, values, stamp=None) -> tuple[list, int, list[float]]:
        """(dims, data_offset, data) of a message holding ``values``; ``stamp`` = (step, time) for a
        stamped layout. Raises LayoutError for a shape or stamp the contract does not allow."""
        values = np.asarray(values, dtype=float)
        if values.ndim != len(self.labels):
            raise LayoutError(f"{self.topic}: need a {len(self.labels)}-D array, got shape {values.shape}")
        if self.rows and values.shape[0] not in self.rows:
            raise LayoutError(f"{self.topic}: '{self.labels[0]}' size must be one of {list(self.rows)}, "
                              f"got {values.shape[0]}")
        if self.stamped:
            if stamp is None:
                raise LayoutError(f"{self.topic} is stamped: give stamp=(step, time)")
            step, time = stamp
            return self.dims(values.shape), STAMP_SIZE, [float(step), float(time)] + values.ravel().tolist()
        if stamp is not None:
            raise LayoutError(f"{self.topic} is not stamped")
        return self.dims(values.shape), 0, values.ravel().tolist()

    def decode(self, dims, data, data_offset: int, size: int | None = None) -> Reading:
        """Check a layout (``dims``: objects with label/size/stride) and return the Reading.
        ``size`` is the column count (matrix) or length (vector) the reader needs; None accepts the
        declared one."""
        stamp = read_stamp(data, data_offset) if self.stamped else None
        if len(self.labels) == 2:
            if size is None:
                size = _declared(dims, 1)
            values = read_matrix(dims, data, data_offset, self.labels[0], self.rows or None,
                                 self.labels[1], size, [self.row_names.index(r) for r in self.nan_rows])
        else:
            if size is None:
                size = _declared(dims, 0)
            values = read_vector(dims, data, data_offset, self.labels[0], size)
        return Reading(stamp, values)

    def read(self, msg, size: int | None = None) -> Reading:
        """decode() of a Float64MultiArray (rclpy, or a rosbags-deserialised message)."""
        return self.decode(msg.layout.dim, msg.data, msg.layout.data_offset, size)

    def row(self, values, name: str) -> np.ndarray:
        """The row called ``name`` (one of ``row_names``) of decoded values."""
        return values[self.row_names.index(name)]

    def rows_by_name(self, values) -> dict[str, np.ndarray]:
        return dict(zip(self.row_names, values))


def _declared(dims, i) -> int:
    if len(dims) <= i:
        raise LayoutError(f"expected at least {i + 1} layout dimension(s), got {len(dims)}")
    return int(dims[i].size)


# -- the contract (docs/topics.md) -------------------------------------------------------------------
REFERENCE = ArrayLayout("reference", ("derivative", "joint"), rows=(3, 4),
                        row_names=("position", "velocity", "acceleration", "jerk"), stamped=True)
FEEDFORWARD = ArrayLayout("feedforward", ("effort", "joint"), rows=(2,),
                          row_names=("joint_effort", "actuator_effort"), stamped=True)
HYDRAULICS = ArrayLayout("hydraulics/state", ("quantity", "actuator"), rows=(5,),
                         row_names=("p_a", "p_b", "spool", "length", "velocity"), stamped=True,
                         nan_rows=("p_a", "p_b", "spool", "velocity"))   # NaN: the machine has no such sensor
VALVE_COMMAND = ArrayLayout("valve_command", ("actuator",), stamped=True)
# the true target position (x, y, z m, base frame) of a camera frame, stamped with its plant step
CAMERA_TARGET = ArrayLayout("camera/target", ("position",), stamped=True)
# one per camera frame, dropped or not, stamped with its plant step: [frame index, images sent (1) or
# dropped (0)] — what lets a lockstep reader tell a dropped frame from a late one without a timeout
CAMERA_FRAME = ArrayLayout("camera/frame", ("frame",), stamped=True)
# the PBVS node's estimate of it (x, y, z m, base frame), stamped with the frame's plant step
VISION_TARGET = ArrayLayout("vision/target", ("position",), stamped=True)


# -- the checks ------------------------------------------------------------------------------------
def read_matrix(dims, data, data_offset: int, row_label: str, rows_allowed, col_label: str,
                cols: int, nan_rows=()) -> np.ndarray:
    """Check a labelled row-major layout and return the (rows, cols) matrix; raise LayoutError with
    the reason. ``dims`` is any sequence of objects with ``label``, ``size`` and ``stride``;
    ``nan_rows``: indices of rows where NaN means "not measured" (never ±inf)."""
    if len(dims) != 2:
        raise LayoutError(f"expected 2 layout dimensions ({row_label} × {col_label}), got {len(dims)}")
    d0, d1 = dims
    if d0.label != row_label or d1.label != col_label:
        raise LayoutError(f"layout labels must be ['{row_label}', '{col_label}'], "
                          f"got [{d0.label!r}, {d1.label!r}]")
    rows, ncols = int(d0.size), int(d1.size)
    if rows_allowed is not None and rows not in rows_allowed:
        raise LayoutError(f"'{row_label}' size must be one of {sorted(rows_allowed)}, got {rows}")
    if ncols != cols:
        raise LayoutError(f"'{col_label}' size must be {cols}, got {ncols}")
    if int(d1.stride) != cols or int(d0.stride) != rows * cols:
        raise LayoutError(f"strides must be [{rows * cols}, {cols}] (row-major), "
                          f"got [{d0.stride}, {d1.stride}]")
    values = np.asarray(data, dtype=float)
    if data_offset < 0 or values.size != data_offset + rows * cols:
        raise LayoutError(f"data has {values.size} values, layout needs offset {data_offset} + "
                          f"{rows}×{cols} = {data_offset + rows * cols}")
    matrix = values[data_offset:].reshape(rows, cols)
    if not np.all(np.isfinite(matrix)):
        bad = ~np.isfinite(matrix)
        bad[[i for i in nan_rows if i < rows]] &= ~np.isnan(matrix[[i for i in nan_rows if i < rows]])
        if bad.any():
            raise LayoutError("data contains NaN or infinite values")
    return matrix


def read_vector(dims, data, data_offset: int, label: str, size: int) -> np.ndarray:
    """Check a labelled 1-D layout and return the values; raise LayoutError with the reason."""
    if len(dims) != 1:
        raise LayoutError(f"expected 1 layout dimension ('{label}'), got {len(dims)}")
    d = dims[0]
    if d.label != label:
        raise LayoutError(f"layout label must be '{label}', got {d.label!r}")
    if int(d.size) != size or int(d.stride) != size:
        raise LayoutError(f"'{label}' size and stride must be {size}, got {d.size}, {d.stride}")
    values = np.asarray(data, dtype=float)
    if data_offset < 0 or values.size != data_offset + size:
        raise LayoutError(f"data has {values.size} values, layout needs offset {data_offset} + {size}")
    vector = values[data_offset:]
    if not np.all(np.isfinite(vector)):
        raise LayoutError("data contains NaN or infinite values")
    return vector


def read_stamp(data, data_offset: int) -> tuple[int, float]:
    """(step, time) from the padding of a stamped array (data_offset = 2, data[0:2] = step, time)."""
    if data_offset != STAMP_SIZE or len(data) < STAMP_SIZE:
        raise LayoutError(f"stamped array needs data_offset = {STAMP_SIZE} holding (step, time), "
                          f"got data_offset = {data_offset}")
    step, time = float(data[0]), float(data[1])
    if not (np.isfinite(step) and np.isfinite(time)) or step < 0 or step != int(step):
        raise LayoutError(f"bad stamp (step {step}, time {time})")
    return int(step), time
