"""hydro_control.trajectory_cdr (a JointTrajectory read straight from its CDR bytes into arrays)
against rclpy: every message of a seeded corpus — empty and odd-length names and frame_ids (the
4-byte alignment), no points, empty fields, points all alike (the gathered path, in every
alignment) and points that differ (point by point), one odd point among thousands — gives the
arrays read_message gives from rclpy's deserialize_message of the same bytes, exactly; the same
messages written big-endian by this file's own encoder (checked first against rclpy: rclpy reads
its little-endian output back as the message) decode to the same arrays; a truncated or absurd
buffer is a CdrError, never another exception."""
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hydro_control.joint_trajectory import read_message
from hydro_control.trajectory_cdr import CdrError, decode

PAD = 0xAB          # what this encoder writes into padding: the decoder must not read it


def encode(msg, order="<") -> bytes:
    """XCDR1 of a JointTrajectory: little ('<') or big ('>') endian, padding filled with PAD."""
    out = bytearray([0, 1 if order == "<" else 0, 0, 0])

    def align(n):
        out.extend([PAD] * (-(len(out) - 4) % n))

    def put(fmt, *values):
        align(struct.calcsize(fmt[-1]))
        out.extend(struct.pack(order + fmt, *values))

    def string(s):
        data = s.encode() + b"\0"
        put("I", len(data))
        out.extend(data)

    put("iI", msg.header.stamp.sec, msg.header.stamp.nanosec)
    string(msg.header.frame_id)
    put("I", len(msg.joint_names))
    for name in msg.joint_names:
        string(name)
    put("I", len(msg.points))
    for p in msg.points:
        for values in (p.positions, p.velocities, p.accelerations, p.effort):
            put("I", len(values))
            if len(values):
                put(f"{len(values)}d", *values)
        put("iI", p.time_from_start.sec, p.time_from_start.nanosec)
    return bytes(out)


def message(rng, m=None, regular=None):
    names = ["j" * int(rng.integers(0, 8)) + str(i) for i in range(int(rng.integers(0, 5)))]
    m = int(rng.integers(0, 12)) if m is None else m
    regular = rng.random() < 0.6 if regular is None else regular
    sizes = rng.integers(0, 4, 4)
    points = []
    for _ in range(m):
        n = sizes if regular else rng.integers(0, 4, 4)
        p = JointTrajectoryPoint(positions=rng.normal(size=n[0]).tolist(), velocities=rng.normal(size=n[1]).tolist(),
                                 accelerations=rng.normal(size=n[2]).tolist(), effort=rng.normal(size=n[3]).tolist())
        p.time_from_start.sec, p.time_from_start.nanosec = int(rng.integers(-3, 100)), int(rng.integers(0, 10**9))
        points.append(p)
    msg = JointTrajectory(joint_names=names, points=points)
    msg.header.frame_id = "f" * int(rng.integers(0, 10))
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(-2, 5)), int(rng.integers(0, 10**9))
    return msg


def assert_same(arrays, msg):
    want = read_message(msg)
    assert arrays.names == want.names and arrays.stamp == want.stamp
    assert np.array_equal(arrays.times, want.times) and np.array_equal(arrays.sizes, want.sizes)
    for f in range(3):
        assert arrays.flat[f].dtype == float and np.array_equal(arrays.flat[f], want.flat[f])


def corpus(seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(400):
        yield message(rng)
    for m in (5, 6, 7, 50, 51):                          # the gathered path: each parity of the count
        for _ in range(20):
            yield message(rng, m=m, regular=True)


def test_every_message_decodes_as_rclpy_reads_it():
    for msg in corpus():
        raw = serialize_message(msg)
        assert_same(decode(raw), deserialize_message(raw, JointTrajectory))


def test_this_encoder_writes_what_rclpy_reads_and_big_endian_decodes_the_same():
    for msg in corpus(seed=1):
        little = encode(msg, "<")
        assert_same(read_message(deserialize_message(little, JointTrajectory)), msg)    # the encoder is right
        assert_same(decode(little), msg)
        assert_same(decode(encode(msg, ">")), msg)
        assert_same(decode(encode(msg, ">") + b"\x01\x02\x03"), msg)                    # bytes after the end


def test_one_odd_point_among_many_and_every_point_alike():
    rng = np.random.default_rng(2)
    for index in (0, 1, 2, 3, 4, 1234, 2999):
        msg = message(rng, m=3000, regular=True)
        p = msg.points[index]
        p.velocities = list(p.velocities) + [1.5]        # one more velocity at that point only
        for order in "<>":
            assert_same(decode(encode(msg, order)), msg)
        assert_same(decode(serialize_message(msg)), msg)


def test_a_truncated_or_absurd_buffer_is_a_cdr_error():
    rng = np.random.default_rng(3)
    for msg in (message(rng, m=7, regular=True), message(rng, m=6, regular=False)):
        raw = encode(msg)
        for cut in range(len(raw)):
            with pytest.raises(CdrError):
                decode(raw[:cut])
    huge = bytearray(encode(JointTrajectory(joint_names=["a"])))
    huge[-4:] = struct.pack("<I", 0xFFFFFFFF)            # 4 billion points in 0 bytes
    with pytest.raises(CdrError, match="cannot fit"):
        decode(bytes(huge))
    bad = encode(JointTrajectory(joint_names=["\u00e9"])).replace("\u00e9".encode(), b"\xff\xfe")
    with pytest.raises(CdrError, match="UTF-8"):
        decode(bad)
