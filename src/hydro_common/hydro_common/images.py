"""sensor_msgs images of hydro's simulated camera (rclpy messages): :func:`image_message` (an array
into an Image, one copy) and :func:`camera_info` (pinhole K, P = [K | 0], plumb_bob D = 0)."""
from __future__ import annotations

import array
import sys

import numpy as np
from sensor_msgs.msg import CameraInfo, Image


def image_message(array_: np.ndarray, encoding: str, msg: Image | None = None) -> Image:
    """An Image holding ``array_`` (H×W×C uint8 or H×W float32): the data copied once into an
    array('B') — the setter's fast path (a bytes object would be checked value by value)."""
    msg = msg or Image()
    arr = np.ascontiguousarray(array_)
    msg.height, msg.width = arr.shape[:2]
    msg.encoding, msg.is_bigendian, msg.step = encoding, int(sys.byteorder == "big"), arr.strides[0]
    data = array.array("B")
    data.frombytes(arr.reshape(-1).view(np.uint8).data)      # one copy (0.1 ms; tobytes() + array: 0.7 ms)
    msg.data = data
    return msg


def camera_info(K, width: int, height: int, frame_id: str) -> CameraInfo:
    """CameraInfo of an ideal pinhole camera: K, P = [K | 0], plumb_bob with D = 0, R = I."""
    K = np.asarray(K, dtype=float).reshape(3, 3)
    info = CameraInfo(width=int(width), height=int(height), distortion_model="plumb_bob", d=[0.0] * 5)
    info.header.frame_id = frame_id
    info.k, info.r = K.ravel().tolist(), np.eye(3).ravel().tolist()
    info.p = np.c_[K, np.zeros(3)].ravel().tolist()
    return info
