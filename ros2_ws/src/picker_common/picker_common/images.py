"""sensor_msgs/Image <-> numpy without cv_bridge, and CameraInfo <-> picker_core PinholeCamera.

Publishing uses `ndarray.tobytes()` (assigning an ndarray to msg.data costs 100-330 ms per frame in rclpy);
receiving uses `np.frombuffer` (no copy). Supported encodings: rgb8, bgr8, mono8.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera
from sensor_msgs.msg import CameraInfo, Image

CHANNELS = {"rgb8": 3, "bgr8": 3, "mono8": 1}
MAX_IMAGE_SIDE = 16384  # pixels: no camera of the robot comes near it
DISTORTION_LENGTHS = (0, 4, 5, 8, 12, 14)  # plumb_bob, rational_polynomial and OpenCV's longer models


class ImageEncodingError(ValueError):
    """An image message cannot be converted (encoding, size or step mismatch)."""


def image_to_numpy(msg: Image) -> NDArray[np.uint8]:
    """HxWx3 (rgb8/bgr8, channel order as encoded) or HxW (mono8) view of the message data."""
    ch = CHANNELS.get(msg.encoding)
    if ch is None:
        raise ImageEncodingError(f"unsupported encoding {msg.encoding!r} (supported: {', '.join(CHANNELS)})")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise ImageEncodingError(f"empty image {w}x{h}")
    if step < w * ch:
        raise ImageEncodingError(f"step {step} < width*channels {w * ch}")
    buf = np.frombuffer(msg.data, dtype=np.uint8)
    if buf.size != step * h:
        raise ImageEncodingError(f"data has {buf.size} bytes, expected step*height = {step * h}")
    arr = buf.reshape(h, step)[:, : w * ch]
    return arr.reshape(h, w, ch) if ch == 3 else arr.reshape(h, w)


def image_to_rgb(msg: Image) -> NDArray[np.uint8]:
    """HxWx3 RGB regardless of the source encoding (copies only when a conversion is needed)."""
    arr = image_to_numpy(msg)
    if msg.encoding == "bgr8":
        return np.ascontiguousarray(arr[:, :, ::-1])
    if msg.encoding == "mono8":
        return np.repeat(arr[:, :, None], 3, axis=2)
    return arr


def numpy_to_image(arr: NDArray[np.uint8], encoding: str, stamp: Time, frame_id: str) -> Image:
    ch = CHANNELS.get(encoding)
    if ch is None:
        raise ImageEncodingError(f"unsupported encoding {encoding!r} (supported: {', '.join(CHANNELS)})")
    a = np.ascontiguousarray(arr, dtype=np.uint8)
    if (ch == 3 and (a.ndim != 3 or a.shape[2] != 3)) or (ch == 1 and a.ndim != 2):
        raise ImageEncodingError(f"array of shape {a.shape} does not fit encoding {encoding}")
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(a.shape[0]), int(a.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = 0
    msg.step = int(a.shape[1] * ch)
    msg.data = a.tobytes()
    return msg


def camera_from_info(info: CameraInfo) -> PinholeCamera:
    """The pinhole model of a CameraInfo (P, which includes the stereo Tx = -fx*B) with its lens
    distortion D (plumb_bob; the raw image is undistorted with PinholeCamera.rectify)."""
    frame = info.header.frame_id[:64]
    p = np.asarray(info.p, dtype=float).reshape(3, 4)
    if not np.all(np.isfinite(p)) or p[0, 0] <= 0 or p[1, 1] <= 0:
        raise ValueError(f"camera_info of frame {frame!r} has no valid P (fx={p[0, 0]}, fy={p[1, 1]})")
    if not (0 < info.width <= MAX_IMAGE_SIDE and 0 < info.height <= MAX_IMAGE_SIDE):
        raise ValueError(f"camera_info of frame {frame!r} has an impossible size {info.width}x{info.height}")
    if len(info.d) not in DISTORTION_LENGTHS or not all(math.isfinite(v) for v in info.d):
        raise ValueError(f"camera_info of frame {frame!r} has an unusable distortion D ({len(info.d)} values)")
    d = tuple(float(v) for v in info.d) if any(float(v) != 0.0 for v in info.d) else ()
    return PinholeCamera(int(info.width), int(info.height), float(p[0, 0]), float(p[1, 1]),
                         float(p[0, 2]), float(p[1, 2]), float(p[0, 3]), d)


def camera_info_from(cam: PinholeCamera, frame_id: str, stamp: Time) -> CameraInfo:
    info = CameraInfo()
    info.header.stamp = stamp
    info.header.frame_id = frame_id
    info.width, info.height = cam.width, cam.height
    info.distortion_model = "plumb_bob"
    info.d = [float(v) for v in cam.d] if cam.d else [0.0] * 5
    info.k = [float(v) for v in cam.K.reshape(-1)]
    info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.p = [float(v) for v in cam.P.reshape(-1)]
    return info
