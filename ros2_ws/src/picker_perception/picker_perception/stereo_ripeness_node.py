"""stereo_ripeness: rectified stereo pair -> ripe/turning/unripe fruit ranged in base_link (Shi §3.3).

Subscribes stereo/{left,right}/{image_raw,camera_info}; pairs the two images by header stamp; looks up
base_link <- left optical frame on /tf + /tf_static; publishes global/stereo/fruits (FruitArray in
base_frame) for every processed pair (empty when nothing is seen) and global/stereo/debug_image (annotated
left image) only while someone subscribes. All image math is in picker_core.stereo / segmentation.

Bad input never becomes a point: unsupported encodings (rgb8/bgr8 only), mismatched image sizes, missing
or inconsistent camera_info, or a missing transform skip the frame with a throttled warning; fruit with
zero, negative or out-of-range disparity are dropped by the core.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np
from picker_common import qos
from picker_common.images import ImageEncodingError, camera_from_info, image_to_rgb, numpy_to_image
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from picker_common.processing import ProcessingReport
from picker_common.tf import TfListener
from picker_core.camera import CameraModelError, PinholeCamera, StereoCamera
from picker_core.resources import ResourceError, config_file
from picker_core.segmentation import STAGE_NAMES, SegmentationParams, draw_blobs
from picker_core.stereo import RangeCorrection, StereoError, StereoMatchParams, StereoResult, StereoRipenessRanger
from picker_core.transforms import ExtrapolationError, HistoryGapError, TransformError
from picker_interfaces.msg import FruitArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from picker_perception.perception_common import declare_segmentation, fruit_array, with_defaults

THROTTLE_S = 5.0
MAX_TF_WAITING = 6  # pairs held for their /tf (two surveys' views)


# Greenhouse tomatoes are 6-8 cm: ranged blobs outside 4.5-11 cm are fragments or clusters. The planner uses
# stereo fruit up to 3.0 m ahead of the arm base (chassis_planner.yaml stereo_max_observation_range_m), the
# pair sits 0.2 m ahead of it (robot.yaml): farther fruit are not published (their range error grows as z^2).
MATCH_PARAMS = with_defaults(StereoMatchParams, min_diameter_m=0.045, max_diameter_m=0.11, max_depth_m=2.8)
# Clusters of green fruit stay whole in the stereo views (the unripe gates then drop most of them): the
# planner never picks unripe fruit, and splitting them was most of the time of the slowest citrus pairs
# (scripts/bench.sh perception). The fixed camera splits them (its citrus stages).
SEGMENTATION_DEFAULTS = {"split_unripe": False}


@dataclass(frozen=True)
class StereoRipenessParams:
    """The node's own parameters (pairing, rates, frames); segmentation and matching are the core's."""

    base_frame: str = field(default="base_link", metadata=param("frame of the published fruit"))
    max_stamp_skew_s: float = field(
        default=0.002, metadata=param("left/right stamps closer than this form a pair (s)", range=(0.0, 0.1),
                                      dynamic=True)
    )
    max_pending: int = field(default=4, metadata=param("unpaired images kept per side", range=(1, 30)))
    tf_wait_s: float = field(
        default=2.0,
        metadata=param("how long a pair may wait for /tf at its stamp (wall s; tf2 message-filter style): then "
                       "a pair whose /tf is still behind its stamp is dropped (the lift or the robot may have "
                       "moved since the newest sample); one with a frame not yet known uses the latest transform",
                       range=(0.0, 10.0), dynamic=True),
    )
    max_rate_hz: float = field(
        default=10.0, metadata=param("process at most this many pairs per second (Hz)", range=(0.1, 100.0),
                                     dynamic=True)
    )
    range_correction_file: str = field(
        default="stereo_range_correction.yaml",
        metadata=param("Shi eq. 11 model file (relative: in the config directory, picker_core.resources); "
                       "empty = no correction"),
    )


def load_range_correction(name: str) -> RangeCorrection:
    if not name:
        return RangeCorrection()
    try:
        return RangeCorrection.from_file(config_file(name))
    except (ResourceError, StereoError) as exc:
        raise ParameterError(f"parameter 'range_correction_file': {exc}") from exc


def _stamp_ns(msg: Image) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class StereoRipenessNode(Node):
    def __init__(self) -> None:
        super().__init__("stereo_ripeness")
        # Rates, waits and thresholds are read per pair: a new value applies from the next pair on.
        self.cfg = declare_params(self, StereoRipenessParams, on_change=lambda c: setattr(self, "cfg", c))
        self.seg = declare_segmentation(self, on_change=self._on_thresholds, **SEGMENTATION_DEFAULTS)
        self.match: StereoMatchParams = declare_params(self, MATCH_PARAMS, on_change=self._on_thresholds)
        self.correction = load_range_correction(self.cfg.range_correction_file)
        self.tf = TfListener(self)
        self._info: dict[str, CameraInfo | None] = {"left": None, "right": None}
        self._ranger: StereoRipenessRanger | None = None
        self._rect: tuple[PinholeCamera, PinholeCamera] | None = None  # the pair's models with their lens D
        self._ranger_key: tuple | None = None
        self._pending: dict[str, dict[int, Image]] = {"left": {}, "right": {}}
        self._last_processed = -np.inf
        # Pairs waiting for their /tf (oldest first; a busy node drains its /tf queue one message per executor
        # turn, so the newest sample can lag the stamp of a pair taken while the lift moved).
        self._tf_wait: list[tuple[Image, Image, float]] = []
        self.create_timer(0.02, self._retry_tf_wait, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.processing = ProcessingReport(self, "pair")
        self.pub = self.create_publisher(FruitArray, "global/stereo/fruits", qos.STATE)
        self.debug_pub = self.create_publisher(Image, "global/stereo/debug_image", qos.SENSOR)
        for side in ("left", "right"):
            self.create_subscription(
                CameraInfo,
                f"stereo/{side}/camera_info",
                functools.partial(self._on_info, side),
                qos.CAMERA_INFO,
            )
            self.create_subscription(
                Image, f"stereo/{side}/image_raw", functools.partial(self._on_image, side), qos.SENSOR
            )
        self.get_logger().info(
            f"stereo_ripeness ready: correction a={self.correction.a:.4g} b={self.correction.b:.3f}, "
            f"{len(self.seg.bands)} colour bands, fruit in {self.cfg.base_frame}"
        )

    def _on_thresholds(self, cfg: SegmentationParams | StereoMatchParams) -> None:
        """A run-time change of segmentation or matching thresholds (validated by picker_common.params)."""
        if isinstance(cfg, SegmentationParams):
            self.seg = cfg
        else:
            self.match = cfg
        if self._ranger is not None:
            self._ranger.seg, self._ranger.match = self.seg, self.match

    # ---- inputs ------------------------------------------------------------------------------------

    def _on_info(self, side: str, msg: CameraInfo) -> None:
        try:  # a malformed model must not replace the side's last good one
            camera_from_info(msg)
        except (CameraModelError, ValueError) as exc:
            self.get_logger().warning(f"stereo/{side}/camera_info ignored: {exc}", throttle_duration_sec=THROTTLE_S)
            return
        self._info[side] = msg

    def _on_image(self, side: str, msg: Image) -> None:
        pend = self._pending[side]
        pend.pop(_stamp_ns(msg), None)
        pend[_stamp_ns(msg)] = msg
        while len(pend) > self.cfg.max_pending:  # the earliest arrived goes: a stamp far ahead never evicts
            del pend[next(iter(pend))]            # every image after it
        other = self._pending["right" if side == "left" else "left"]
        stamp = _stamp_ns(msg)
        skew = int(self.cfg.max_stamp_skew_s * 1e9)
        match = min((s for s in other if abs(s - stamp) <= skew), key=lambda s: abs(s - stamp), default=None)
        if match is None:
            return
        left = msg if side == "left" else other[match]
        right = other[match] if side == "left" else msg
        newest = max(stamp, match)
        for p in self._pending.values():  # everything up to this pair is consumed or stale
            for s in [s for s in p if s <= newest]:
                del p[s]
        now = time.monotonic()
        if now - self._last_processed < 1.0 / self.cfg.max_rate_hz:
            return
        self._last_processed = now
        self._process(left, right)

    def _stereo_ranger(self) -> StereoRipenessRanger | None:
        li, ri = self._info["left"], self._info["right"]
        if li is None or ri is None:
            self.get_logger().warning(
                "waiting for stereo camera_info on both sides", throttle_duration_sec=THROTTLE_S
            )
            return None
        key = (tuple(li.p), tuple(ri.p), tuple(li.d), tuple(ri.d), li.width, li.height, ri.width, ri.height)
        if key != self._ranger_key:
            try:
                stereo = StereoCamera(camera_from_info(li), camera_from_info(ri))
            except (CameraModelError, ValueError) as exc:
                self.get_logger().warning(
                    f"unusable stereo camera_info: {exc}", throttle_duration_sec=THROTTLE_S
                )
                return None
            self._ranger = StereoRipenessRanger(stereo, self.seg, self.match, self.correction)
            self._rect = (stereo.left, stereo.right)
            self._ranger_key = key
            self.get_logger().info(
                f"stereo model {stereo.left.width}x{stereo.left.height}, fx={stereo.left.fx:.2f}, "
                f"B={stereo.baseline_m * 1000:.1f} mm"
            )
        return self._ranger

    # ---- processing --------------------------------------------------------------------------------

    def _retry_tf_wait(self) -> None:
        waiting, self._tf_wait = self._tf_wait, []
        for left, right, first in waiting:  # in stamp order; those still without /tf queue up again
            self._process(left, right, first)

    def _wait_for_retry(self, left_msg: Image, right_msg: Image, first_try_s: float | None) -> bool:
        """Keep the pair for the retry timer while within tf_wait_s of its first try; False once that is over."""
        first = time.monotonic() if first_try_s is None else first_try_s
        if time.monotonic() - first >= self.cfg.tf_wait_s:
            return False
        if len(self._tf_wait) >= MAX_TF_WAITING:
            dropped = self._tf_wait.pop(0)
            self.get_logger().warning(
                f"stereo pair at {_stamp_ns(dropped[0]) * 1e-9:.3f} s dropped: {MAX_TF_WAITING} pairs wait for /tf",
                throttle_duration_sec=THROTTLE_S)
        self._tf_wait.append((left_msg, right_msg, first))
        return True

    def _process(self, left_msg: Image, right_msg: Image, first_try_s: float | None = None) -> None:
        log = self.get_logger()
        ranger = self._stereo_ranger()
        if ranger is None:
            # A pair may arrive a moment before the first camera_info (executor order): wait as for /tf.
            self._wait_for_retry(left_msg, right_msg, first_try_s)
            return
        if left_msg.encoding not in ("rgb8", "bgr8") or right_msg.encoding not in ("rgb8", "bgr8"):
            log.warning(
                f"unsupported encodings {left_msg.encoding!r}/{right_msg.encoding!r} "
                "(need rgb8 or bgr8): skipped",
                throttle_duration_sec=THROTTLE_S,
            )
            return
        try:
            base_T_left = self.tf.lookup(self.cfg.base_frame, left_msg.header.frame_id, _stamp_ns(left_msg) * 1e-9)
        except HistoryGapError as exc:
            # Lost /tf samples around the stamp (or older than the history): the latest transform could be
            # from after the robot or the lift moved on, so the pair is dropped rather than misplaced.
            log.warning(f"stereo pair dropped: {exc}", throttle_duration_sec=THROTTLE_S)
            return
        except ExtrapolationError as exc:
            if self._wait_for_retry(left_msg, right_msg, first_try_s):
                return  # /tf of this stamp may still be on its way
            # The latest transform is older than the pair: a view captured while the lift moved would be placed
            # where the lift was then. Dropped, as for a gap (tests/graph/test_perception_nodes.py,
            # test_stereo_pair_whose_tf_lags_its_stamp_is_dropped_not_misplaced).
            log.warning(f"stereo pair dropped: no /tf at its stamp within {self.cfg.tf_wait_s:.1f} s ({exc})",
                        throttle_duration_sec=THROTTLE_S)
            return
        except (TransformError, LookupError) as exc:
            if self._wait_for_retry(left_msg, right_msg, first_try_s):
                return  # the first /tf of an edge may still be on its way
            try:  # a frame never seen at a stamp (e.g. only latched): the latest is all there is
                base_T_left = self.tf.lookup(self.cfg.base_frame, left_msg.header.frame_id)
            except (TransformError, LookupError):
                log.warning(f"no transform for the stereo pair: {exc}", throttle_duration_sec=THROTTLE_S)
                return
            log.warning(f"no /tf at the pair's stamp ({exc}): using the latest transform",
                        throttle_duration_sec=THROTTLE_S)
        try:
            left = image_to_rgb(left_msg)
            right = image_to_rgb(right_msg)
            if self._rect is not None and left.shape[:2] == (self._rect[0].height, self._rect[0].width):
                # camera_info's lens distortion D undone (the images themselves when D = 0)
                left, right = self._rect[0].rectify(left), self._rect[1].rectify(right)
        except ImageEncodingError as exc:
            log.warning(f"bad stereo image: {exc}", throttle_duration_sec=THROTTLE_S)
            return
        t0 = time.perf_counter()
        try:
            result = ranger.process(left, right, base_T_left)
        except StereoError as exc:
            log.warning(f"stereo pair skipped: {exc}", throttle_duration_sec=THROTTLE_S)
            return
        self.processing.add((time.perf_counter() - t0) * 1e3)
        header = Header(stamp=left_msg.header.stamp, frame_id=self.cfg.base_frame)
        fr = [f for f in result.fruits if f.position_base is not None]
        self.pub.publish(
            fruit_array(
                header,
                "stereo",
                [f.position_base for f in fr if f.position_base is not None],
                [f.diameter_m for f in fr],
                [f.stage for f in fr],
                [f.ripeness for f in fr],
                [f.confidence for f in fr],
            )
        )
        if self.debug_pub.get_subscription_count() > 0:
            self._publish_debug(left, left_msg, result)
        self.processing.report()

    def _publish_debug(self, left: np.ndarray, msg: Image, result: StereoResult) -> None:
        blobs = [result.left.blobs[f.left_index] for f in result.fruits]
        labels = [f"{STAGE_NAMES[f.stage]} {f.position_left[2]:.2f} m" for f in result.fruits]
        img = draw_blobs(left, blobs, labels)
        self.debug_pub.publish(numpy_to_image(img, "rgb8", msg.header.stamp, msg.header.frame_id))


def main(args: list[str] | None = None) -> int:
    return run_node(StereoRipenessNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
