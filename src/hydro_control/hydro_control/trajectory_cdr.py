"""trajectory_msgs/JointTrajectory straight from its serialised bytes (CDR, as a raw subscription
hands them over) into :class:`~hydro_control.joint_trajectory.TrajectoryArrays` — no Python object
per point (no rclpy).

rclpy's own deserialisation builds a JointTrajectoryPoint, three arrays and a Duration per point:
60–110 ms for 10 000 points on this machine, and a full garbage collection of the 50 000 new
objects on top; reading the points out of those objects costs 15–55 ms more. Here a message whose
points all carry the same number of positions, velocities, accelerations and efforts (what a
planner sends, and every message JTC accepts) is read with a few numpy gathers over the buffer;
one whose points differ (a malformed one, refused later with the first bad point) point by point.

The layout (XCDR1, what rmw_fastrtps writes): a 4-byte encapsulation header (byte 1 bit 0: little
endian), then, aligned to the primitive's size counted from the end of that header: Header (int32
sec, uint32 nanosec, string frame_id), string[] joint_names, JointTrajectoryPoint[] points, each
point four float64[] (uint32 count, then the values, 8-aligned when there are any) and a Duration
(int32 sec, uint32 nanosec). A string is a uint32 length counting its NUL, the bytes, the NUL.
Bytes after the last point are ignored (a serialised message may be padded). :class:`CdrError`
for a buffer that ends early or is not such a message.
"""
from __future__ import annotations

import struct

import numpy as np

from .joint_trajectory import TrajectoryArrays


class CdrError(ValueError):
    """Bytes that are not a serialised JointTrajectory."""


class _Reader:
    def __init__(self, raw):
        self.buf = memoryview(raw).cast("B")
        if len(self.buf) < 4:
            raise CdrError(f"{len(self.buf)} bytes: no CDR encapsulation header")
        self.order = "<" if self.buf[1] & 1 else ">"
        self.pos = 4

    def align(self, size: int) -> None:
        self.pos += -(self.pos - 4) % size

    def need(self, size: int) -> None:
        if self.pos + size > len(self.buf):
            raise CdrError(f"the message ends at byte {len(self.buf)}, {self.pos + size} needed")

    def u32(self) -> int:
        self.align(4)
        self.need(4)
        value = struct.unpack_from(self.order + "I", self.buf, self.pos)[0]
        self.pos += 4
        return value

    def time(self) -> tuple[int, int]:
        self.align(4)
        self.need(8)
        value = struct.unpack_from(self.order + "iI", self.buf, self.pos)
        self.pos += 8
        return value

    def string(self) -> str:
        n = self.u32()
        self.need(n)
        text = bytes(self.buf[self.pos:self.pos + n])
        self.pos += n
        if n and text[-1:] != b"\0":
            raise CdrError(f"string at byte {self.pos - n} not NUL-terminated")
        try:
            return text[:-1].decode("utf-8") if n else ""
        except UnicodeDecodeError as exc:
            raise CdrError(f"string at byte {self.pos - n} is not UTF-8: {exc}") from None

    def count(self, what: str, item: int) -> int:
        n = self.u32()
        if n * item > len(self.buf) - self.pos:         # a count no buffer can hold: refuse before any loop
            raise CdrError(f"{n} {what} cannot fit in the {len(self.buf) - self.pos} bytes left")
        return n

    def doubles(self) -> tuple[int, int]:
        """(count, byte offset of the first value) of a float64[]; the reader moves past it."""
        n = self.count("float64 values", 8)
        if n:
            self.align(8)
            self.need(8 * n)
        start = self.pos
        self.pos += 8 * n
        return n, start


def _header(r: _Reader) -> float:
    sec, nanosec = r.time()
    r.string()                                          # frame_id
    return float(sec) + float(nanosec) * 1e-9


def _point(r: _Reader):
    """sizes (4,), the start offsets of the three value fields, time_from_start (sec, nanosec)."""
    fields = [r.doubles() for _ in range(4)]
    return [n for n, _ in fields], [start for _, start in fields[:3]], r.time()


def decode(raw) -> TrajectoryArrays:
    """The :class:`TrajectoryArrays` of a serialised JointTrajectory (CdrError if it is not one)."""
    r = _Reader(raw)
    stamp = _header(r)
    names = [r.string() for _ in range(r.count("joint names", 4))]
    m = r.count("points", 24)
    dt = np.dtype(np.float64).newbyteorder(r.order)
    if m == 0:
        return TrajectoryArrays(names, stamp, np.zeros(0), np.zeros((0, 4), np.int64), [np.zeros(0)] * 3)
    starts, sizes = [r.pos], []
    for _ in range(min(m, 3)):
        sizes.append(_point(r)[0])
        starts.append(r.pos)
    if m > 4 and all(n == sizes[0] for n in sizes) and (starts[3] - starts[1]) % 8 == 0:
        out = _regular(r, m, starts, sizes[0], dt)
        if out is not None:
            return TrajectoryArrays(names, stamp, *out)
    r.pos = starts[0]
    return TrajectoryArrays(names, stamp, *_irregular(r, m, dt))


def _regular(r: _Reader, m: int, starts, sizes, dt):
    """Points alike in their counts: a point's alignment (mod 8) decides its layout, and from point 1
    on the alignments repeat every two points (a point of 8k bytes keeps it, one of 8k + 4 flips it),
    so point 0 has its layout, points 1, 3, … point 1's, points 2, 4, … point 2's. Each point's counts
    are checked where its layout puts them, then the values are gathered. None if a count differs."""
    k = np.arange(m)
    kind = np.where(k == 0, 0, 1 + (k - 1) % 2)
    origin = np.where(k == 0, starts[0], starts[1] + ((k - 1) // 2) * (starts[3] - starts[1])
                      + np.where(kind == 2, starts[2] - starts[1], 0))
    end = int(origin[-1]) + starts[kind[-1] + 1] - starts[kind[-1]]
    if end > len(r.buf):
        raise CdrError(f"the message ends at byte {len(r.buf)}, {end} needed for {m} points")
    # per layout: the offsets, from the point's start, of the four counts, the three fields' first
    # values and the Duration
    table = np.zeros((3, 8), np.int64)
    for j in range(3):
        r.pos = starts[j]
        for f in range(4):
            r.align(4)
            table[j, f] = r.pos - starts[j]
            _, first = r.doubles()
            if f < 3:
                table[j, 4 + f] = first - starts[j]
        r.align(4)
        table[j, 7] = r.pos - starts[j]
    at = origin[:, None] + table[kind]                                      # (m, 8) byte offsets
    u32 = np.dtype(np.uint32).newbyteorder(r.order)
    if np.any(_gather(r.buf, at[:, :4], u32) != np.array(sizes)):
        return None
    flat = [_gather(r.buf, at[:, 4 + f, None] + 8 * np.arange(sizes[f]), dt).reshape(-1).astype(float)
            for f in range(3)]
    sec = _gather(r.buf, at[:, 7], np.dtype(np.int32).newbyteorder(r.order)).astype(float)
    nanosec = _gather(r.buf, at[:, 7] + 4, u32).astype(float)
    r.pos = end
    return sec + nanosec * 1e-9, np.tile(np.array(sizes, np.int64), (m, 1)), flat


def _gather(buf, offsets, dtype) -> np.ndarray:
    """The values of ``dtype`` at the byte ``offsets`` of buf (each aligned to the type's size
    counted from byte 4, as CDR aligns them)."""
    size = dtype.itemsize
    view = np.frombuffer(buf, dtype, count=(len(buf) - 4) // size, offset=4)
    return view[(np.asarray(offsets) - 4) // size]


def _irregular(r: _Reader, m: int, dt):
    """Point by point: the counts and offsets in Python, the values gathered at the end."""
    sizes, starts, secs, nanosecs = np.empty((m, 4), np.int64), np.empty((m, 3), np.int64), [0] * m, [0] * m
    for k in range(m):
        sizes[k], starts[k], (secs[k], nanosecs[k]) = _point(r)
    flat = []
    for f in range(3):
        n = sizes[:, f]
        first = np.repeat(starts[:, f], n)                                   # each value's field start
        index = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)     # its index in the field
        flat.append(_gather(r.buf, first + 8 * index, dt).astype(float))
    return np.array(secs, float) + np.array(nanosecs, float) * 1e-9, sizes, flat
