"""fixed_depth: one fixed (eye-to-hand) camera -> fruit positions from a crop size prior (Mehta eq. 6-9).

Subscribes fixed_camera/{image_raw,camera_info}; looks up base_link <- camera optical frame (eq. 9's A_ef,
from /tf_static); publishes global/fixed/fruits (FruitArray in base_frame, source "fixed", confidence =
visible-area ratio) for every processed frame and global/fixed/debug_image only while subscribed. The
estimator (cone / ellipse / raw_area) is picker_core.mono_depth; segmentation is shared with the stereo node.

Bad input (unsupported encoding, image size different from camera_info, missing camera_info or transform)
skips the frame with a throttled warning; blobs that cannot be estimated are dropped, never guessed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from picker_common import qos
from picker_common.images import ImageEncodingError, camera_from_info, image_to_rgb, numpy_to_image
from picker_common.node_main import run_node
from picker_common.params import declare_params, param
from picker_common.processing import ProcessingReport
from picker_common.tf import TfListener
from picker_core.camera import CameraModelError, PinholeCamera
from picker_core.mono_depth import DepthMethod, MonoDepthParams, estimate_fruits
from picker_core.segmentation import STAGE_NAMES, SegmentationError, draw_blobs, segment
from picker_core.transforms import TransformError
from picker_interfaces.msg import FruitArray
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from picker_perception.perception_common import declare_segmentation, fruit_array, with_defaults

THROTTLE_S = 5.0


# Greenhouse tomatoes are 6-8 cm: a 7 cm sphere as the prior (the core's default is Mehta's citrus).
DEPTH_PARAMS = with_defaults(MonoDepthParams, d_ox_m=0.07, d_oy_m=0.07)


@dataclass(frozen=True)
class FixedDepthParams:
    """The node's own parameters; segmentation and the depth estimator are the core's."""

    base_frame: str = field(default="base_link", metadata=param("frame of the published fruit"))
    max_rate_hz: float = field(
        default=10.0, metadata=param("process at most this many frames per second (Hz)", range=(0.1, 100.0),
                                     dynamic=True)
    )


class FixedDepthNode(Node):
    def __init__(self) -> None:
        super().__init__("fixed_depth")
        # max_rate_hz and the segmentation thresholds are read per frame: a new value applies from the next one.
        self.cfg = declare_params(self, FixedDepthParams, on_change=lambda c: setattr(self, "cfg", c))
        self.seg = declare_segmentation(self, on_change=lambda s: setattr(self, "seg", s))
        self.depth: MonoDepthParams = declare_params(self, DEPTH_PARAMS)
        self.tf = TfListener(self)
        self._info: CameraInfo | None = None
        self._camera: PinholeCamera | None = None
        self._camera_key: tuple | None = None
        self._last_processed = -np.inf
        self.processing = ProcessingReport(self, "frame")
        self.pub = self.create_publisher(FruitArray, "global/fixed/fruits", qos.STATE)
        self.debug_pub = self.create_publisher(Image, "global/fixed/debug_image", qos.SENSOR)
        self.create_subscription(CameraInfo, "fixed_camera/camera_info", self._on_info, qos.CAMERA_INFO)
        self.create_subscription(Image, "fixed_camera/image_raw", self._on_image, qos.SENSOR)
        d = self.depth
        self.get_logger().info(
            f"fixed_depth ready: method {DepthMethod(d.method).value}, prior {d.d_ox_m * 1000:.2f} x "
            f"{d.d_oy_m * 1000:.2f} mm, fruit in {self.cfg.base_frame}"
        )

    def _on_info(self, msg: CameraInfo) -> None:
        self._info = msg

    def _model(self) -> PinholeCamera | None:
        if self._info is None:
            self.get_logger().warning(
                "waiting for fixed_camera/camera_info", throttle_duration_sec=THROTTLE_S
            )
            return None
        key = (tuple(self._info.p), self._info.width, self._info.height)
        if key != self._camera_key:
            try:
                self._camera = camera_from_info(self._info)
            except (CameraModelError, ValueError) as exc:
                self.get_logger().warning(f"unusable camera_info: {exc}", throttle_duration_sec=THROTTLE_S)
                return None
            self._camera_key = key
        return self._camera

    def _on_image(self, msg: Image) -> None:
        now = time.monotonic()
        if now - self._last_processed < 1.0 / self.cfg.max_rate_hz:
            return
        self._last_processed = now
        log = self.get_logger()
        cam = self._model()
        if cam is None:
            return
        if msg.encoding not in ("rgb8", "bgr8"):
            log.warning(
                f"unsupported encoding {msg.encoding!r} (need rgb8 or bgr8): skipped",
                throttle_duration_sec=THROTTLE_S,
            )
            return
        try:
            rgb = image_to_rgb(msg)
        except ImageEncodingError as exc:
            log.warning(f"bad image: {exc}", throttle_duration_sec=THROTTLE_S)
            return
        if rgb.shape[:2] == (cam.height, cam.width):
            rgb = cam.rectify(rgb)  # camera_info's lens distortion D undone (the image itself when D = 0)
        if rgb.shape[:2] != (cam.height, cam.width):
            log.warning(
                f"image is {rgb.shape[1]}x{rgb.shape[0]}, camera_info says {cam.width}x{cam.height}: skipped",
                throttle_duration_sec=THROTTLE_S,
            )
            return
        try:
            stamp_s = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            base_T_cam = self.tf.lookup(self.cfg.base_frame, msg.header.frame_id, stamp_s)
        except (TransformError, LookupError) as exc:
            log.warning(f"no transform for the fixed camera: {exc}", throttle_duration_sec=THROTTLE_S)
            return
        t0 = time.perf_counter()
        try:
            seg = segment(rgb, self.seg)
        except SegmentationError as exc:
            log.warning(f"frame skipped: {exc}", throttle_duration_sec=THROTTLE_S)
            return
        fruits, _dropped = estimate_fruits(seg.blobs, cam, self.depth, base_T_cam)
        self.processing.add((time.perf_counter() - t0) * 1e3)
        fr = [f for f in fruits if f.position_base is not None]
        prior = self.depth.size_prior.mean_diameter_m
        self.pub.publish(
            fruit_array(
                Header(stamp=msg.header.stamp, frame_id=self.cfg.base_frame),
                "fixed",
                [f.position_base for f in fr if f.position_base is not None],
                [prior] * len(fr),  # the size prior is the diameter this estimator assumes
                [f.stage for f in fr],
                [f.ripeness for f in fr],
                [f.confidence for f in fr],
            )
        )
        if self.debug_pub.get_subscription_count() > 0:
            blobs = [seg.blobs[f.blob_index] for f in fr]
            labels = [f"{STAGE_NAMES[f.stage]} z={f.depth_m:.2f} m" for f in fr]
            img = draw_blobs(rgb, blobs, labels)
            self.debug_pub.publish(numpy_to_image(img, "rgb8", msg.header.stamp, msg.header.frame_id))
        self.processing.report()


def main(args: list[str] | None = None) -> int:
    return run_node(FixedDepthNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
