"""The stereo_ripeness and fixed_depth nodes fed with images rendered by the simulator.

The pair is rendered in-process by picker_world (the same renderer the sim_bridge uses); ground truth is used
only to check the node's output.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from rosgraph import ROOT, wait_for

CONFIG = ROOT / "config"
SKEW = 0.3  # s between repeated publications while waiting for the node


@pytest.fixture(scope="module")
def rendered() -> dict:
    from picker_core.transforms import apply, invert
    from picker_world.world import World

    w = World("depth_sweep", seed=0)
    try:
        ripe = w.place_fruit_in_view("stereo_left", 0.65, (0.06, 0.02), 0.0, stage=2)  # moves sweep_0
        w.place_fruit(
            w.link_transform("stereo_left_optical_frame")[:3, :3] @ [-0.12, 0.04, 0.9]
            + w.link_transform("stereo_left_optical_frame")[:3, 3],
            (0.07, 0.07, 0.07),
            1,
            fruit_id="turning",
            seed=3,
        )
        left, right = (w.render(c) for c in ("stereo_left", "stereo_right"))
        w_T_base = w.link_transform("base_link")
        truth = {t.id: (apply(invert(w_T_base), np.array(t.position)), t.stage) for t in w.fruits()}
        # The mast camera looks over the stereo fruit: a fruit of its own, rendered after the pair.
        w.place_fruit_in_view("fixed_camera", 1.1, (0.12, 0.05), 0.0, stage=2, fruit_id="fixed_view")
        fixed = w.render("fixed_camera")
        fixed_truth = [
            apply(invert(w_T_base), np.array(t.position)) for t in w.fruits() if t.id == "fixed_view"
        ]
        return {
            "left": left,
            "right": right,
            "fixed": fixed,
            "truth": truth,
            "ripe": ripe,
            "fixed_truth": fixed_truth,
            "base_T_left": invert(w_T_base) @ left.world_T_optical,
            "base_T_right": invert(w_T_base) @ right.world_T_optical,
            "base_T_fixed": invert(w_T_base) @ fixed.world_T_optical,
        }
    finally:
        w.close()


def _static_tf(node, rendered: dict) -> object:  # noqa: ANN001
    from picker_common.tf import TfPublisher, stamped

    tfp = TfPublisher(node)
    now = node.get_clock().now().to_msg()
    tfp.send_static(
        [
            stamped("base_link", "stereo_left_optical_frame", rendered["base_T_left"], now),
            stamped("base_link", "stereo_right_optical_frame", rendered["base_T_right"], now),
            stamped("base_link", "fixed_camera_optical_frame", rendered["base_T_fixed"], now),
        ]
    )
    return tfp


class StereoFeeder:
    def __init__(self, node, rendered: dict) -> None:  # noqa: ANN001
        from picker_common import qos
        from sensor_msgs.msg import CameraInfo, Image

        self.node, self.r = node, rendered
        self.pubs = {
            (side, kind): node.create_publisher(
                CameraInfo if kind == "camera_info" else Image,
                f"stereo/{side}/{kind}",
                qos.CAMERA_INFO if kind == "camera_info" else qos.SENSOR,
            )
            for side in ("left", "right")
            for kind in ("camera_info", "image_raw")
        }
        self.sec = 100

    def publish(self, left=None, right=None, encoding: str = "rgb8", info: bool = True,  # noqa: ANN001
                frame_prefix: str = "stereo") -> int:
        """Publish one pair (default: the rendered one) with a fresh stamp; returns the stamp's seconds."""
        from builtin_interfaces.msg import Time
        from picker_common.images import camera_info_from, numpy_to_image

        self.sec += 1
        stamp = Time(sec=self.sec, nanosec=0)
        for side, img in (("left", left), ("right", right)):
            frame = self.r[side]
            optical = f"{frame_prefix}_{side}_optical_frame"
            arr = frame.rgb if img is None else img
            if encoding == "bgr8":
                arr = np.ascontiguousarray(arr[:, :, ::-1])
            if info:
                self.pubs[(side, "camera_info")].publish(camera_info_from(frame.model, optical, stamp))
            if encoding == "mono8":
                msg = numpy_to_image(np.ascontiguousarray(arr[:, :, 0]), "mono8", stamp, optical)
            else:
                msg = numpy_to_image(arr, encoding, stamp, optical)
            self.pubs[(side, "image_raw")].publish(msg)
        return self.sec


def _pump(node, publish, predicate, timeout: float, what: str) -> None:  # noqa: ANN001
    """Publish every SKEW s and spin until predicate() holds."""
    last = [-1e9]

    def step() -> bool:
        if predicate():
            return True
        if time.monotonic() - last[0] > SKEW:
            last[0] = time.monotonic()
            publish()
        return False

    wait_for(step, timeout, node, what)


def test_stereo_node_ranges_a_rendered_pair(node, launch, rendered: dict) -> None:
    from picker_common import qos
    from picker_interfaces.msg import Fruit, FruitArray
    from sensor_msgs.msg import Image

    got: list[FruitArray] = []
    debug: list[Image] = []
    node.create_subscription(FruitArray, "global/stereo/fruits", got.append, qos.STATE)
    node.create_subscription(Image, "global/stereo/debug_image", debug.append, qos.SENSOR)
    _tf = _static_tf(node, rendered)
    proc = launch(
        "picker_perception", "stereo_ripeness", "--params-file", str(CONFIG / "stereo_ripeness.yaml")
    )
    feeder = StereoFeeder(node, rendered)
    _pump(
        node, feeder.publish, lambda: bool(got) and bool(debug), 40.0, "fruit and debug image from the node"
    )
    msg = got[-1]
    assert msg.header.frame_id == "base_link"
    assert len(msg.fruits) == 2, [(f.id, f.position) for f in msg.fruits]
    for fid, (p_true, stage) in rendered["truth"].items():
        f = min(
            msg.fruits,
            key=lambda f: np.linalg.norm(
                [f.position.x - p_true[0], f.position.y - p_true[1], f.position.z - p_true[2]]
            ),
        )
        err = np.linalg.norm([f.position.x - p_true[0], f.position.y - p_true[1], f.position.z - p_true[2]])
        assert err < 0.005, (fid, err)
        assert f.stage == stage and f.source == "stereo" and f.state == Fruit.STATE_UNKNOWN
        assert f.diameter == pytest.approx(0.07, abs=0.003)
        assert 0.5 < f.confidence <= 1.0
    ripe = [f for f in msg.fruits if f.stage == Fruit.RIPE]
    assert len(ripe) == 1 and ripe[0].ripeness > 0.9
    img = debug[-1]
    assert (img.width, img.height, img.encoding) == (1280, 720, "rgb8")
    # bgr8 is accepted too and gives the same answer.
    n = len(got)
    _pump(node, lambda: feeder.publish(encoding="bgr8"), lambda: len(got) > n + 1, 20.0, "bgr8 result")
    assert len(got[-1].fruits) == 2
    # The per-pair processing cost reaches /diagnostics (harvest summaries and benchmarks read it there).
    from diagnostic_msgs.msg import DiagnosticArray

    diag: dict[str, float] = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == "stereo_ripeness: processing":
                diag.update({kv.key: float(kv.value) for kv in st.values})

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos.STATE)
    _pump(node, feeder.publish, lambda: diag.get("frames", 0) >= 2, 20.0, "processing diagnostics")
    assert 0.0 < diag["median_ms"] <= diag["p90_ms"] < 10000.0
    assert proc.alive(), proc.output()


def test_stereo_node_skips_bad_input(node, launch, rendered: dict) -> None:
    from picker_common import qos
    from picker_interfaces.msg import FruitArray

    got: list[FruitArray] = []
    node.create_subscription(FruitArray, "global/stereo/fruits", got.append, qos.STATE)
    _tf = _static_tf(node, rendered)
    proc = launch(
        "picker_perception", "stereo_ripeness", "--params-file", str(CONFIG / "stereo_ripeness.yaml")
    )
    feeder = StereoFeeder(node, rendered)
    bad: set[int] = set()

    def publish_bad() -> None:
        # No camera_info (only the first pair, which the node may not even see before discovery: later ones
        # would find the camera model of the pairs before), then unsupported encodings and mismatched sizes
        # in turn: none may give output.
        k = 0 if not bad else 1 + len(bad) % 2
        if k == 0:
            bad.add(feeder.publish(info=False))
        elif k == 1:
            bad.add(feeder.publish(encoding="mono8"))
        else:
            bad.add(feeder.publish(right=np.ascontiguousarray(rendered["right"].rgb[:360, :640])))

    _pump(
        node,
        publish_bad,
        lambda: (
            len(bad) >= 9 and "unsupported encodings" in proc.output() and "camera_info says" in proc.output()
        ),
        40.0,
        "the node's warnings about bad input",
    )
    assert not got, [m.header.stamp.sec for m in got]
    good: list[int] = []
    _pump(node, lambda: good.append(feeder.publish()), lambda: bool(got), 20.0, "output for a good pair")
    assert {m.header.stamp.sec for m in got} <= set(good)
    assert "Traceback" not in proc.output()


def test_stereo_pair_whose_tf_lags_its_stamp_is_dropped_not_misplaced(node, launch, rendered: dict) -> None:
    """The cameras ride on a moving lift: a pair whose /tf has not caught up with its stamp after tf_wait_s is
    dropped (the latest transform would place a view taken while the lift moved where the lift was before:
    phantom fruit 0.20 m below real ones in a loaded harvest); once /tf covers a stamp the pair is ranged."""
    from builtin_interfaces.msg import Time
    from picker_common import qos
    from picker_common.tf import TfPublisher, stamped
    from picker_interfaces.msg import FruitArray

    got: list[FruitArray] = []
    node.create_subscription(FruitArray, "global/stereo/fruits", got.append, qos.STATE)
    tfp = TfPublisher(node)
    now = node.get_clock().now().to_msg()
    tfp.send_static([stamped("lag_lift", f"lag_{side}_optical_frame", rendered[f"base_T_{side}"], now)
                     for side in ("left", "right")])
    lift_z = 0.25  # base_link -> lag_lift: the fruit come out this much higher than in the rendered frame

    def lift_samples(t_from: float, t_to: float) -> None:
        n = int(round((t_to - t_from) / 0.05)) + 1
        tfp.send([stamped("base_link", "lag_lift", np.block([[np.eye(3), np.array([[0.0], [0.0], [lift_z]])],
                                                             [np.zeros((1, 3)), np.ones((1, 1))]]),
                          Time(sec=int(t), nanosec=int(round((t % 1.0) * 1e9))))
                  for t in np.linspace(t_from, t_to, n)])

    proc = launch("picker_perception", "stereo_ripeness", "--params-file", str(CONFIG / "stereo_ripeness.yaml"),
                  "-p", "tf_wait_s:=0.5")
    feeder = StereoFeeder(node, rendered)
    feeder.sec = 200
    # /tf only up to 0.45 s before the pair's stamp, and nothing newer while it waits (a node that lags its
    # /tf queue while the lift moves). The first pairs may go out before the node subscribed: a few tries.
    lagging: list[int] = []
    dropped = "stereo pair dropped: no /tf at its stamp"
    for _ in range(8):
        lift_samples(feeder.sec + 1 - 1.0, feeder.sec + 1 - 0.45)
        lagging.append(feeder.publish(frame_prefix="lag"))
        try:
            wait_for(lambda: dropped in proc.output(), 3.0, node, "the node dropping a pair whose /tf lags")
            break
        except AssertionError:
            continue
    assert dropped in proc.output(), proc.output()[-2000:]
    assert not [m for m in got if m.header.stamp.sec in lagging], "a pair was ranged with an older transform"
    # /tf that covers the stamp: ranged, with the lift's offset.
    covered: list[int] = []

    def publish_covered() -> None:
        lift_samples(feeder.sec + 1 - 0.5, feeder.sec + 1 + 0.2)
        covered.append(feeder.publish(frame_prefix="lag"))

    _pump(node, publish_covered, lambda: any(m.header.stamp.sec in covered for m in got), 30.0,
          "a pair whose /tf covers its stamp")
    msg = next(m for m in got if m.header.stamp.sec in covered)
    assert len(msg.fruits) == 2
    for p_true, _stage in rendered["truth"].values():
        err = min(np.linalg.norm([f.position.x - p_true[0], f.position.y - p_true[1],
                                  f.position.z - (p_true[2] + lift_z)]) for f in msg.fruits)
        assert err < 0.005, err
    assert proc.alive() and "Traceback" not in proc.output()


def test_stereo_node_rejects_out_of_range_parameter(launch) -> None:
    p = launch(
        "picker_perception",
        "stereo_ripeness",
        "--params-file",
        str(CONFIG / "stereo_ripeness.yaml"),
        "-p",
        "max_hue_diff:=200.0",
    )
    assert p.wait(timeout=30) == 2
    assert "'max_hue_diff'" in p.output()


def test_fixed_depth_rejects_band_lists_of_unequal_length(launch) -> None:
    """The colour bands are parallel lists: one entry short is named, and the node exits without a traceback."""
    p = launch("picker_perception", "fixed_depth", "--params-file", str(CONFIG / "fixed_depth_citrus.yaml"),
               "-p", "band_hue_lo:=[8]")
    assert p.wait(timeout=30) == 2
    assert "'band_hue_lo'" in p.output() and "Traceback" not in p.output()


def test_fixed_depth_node(node, launch, rendered: dict, tmp_path: Path) -> None:
    from builtin_interfaces.msg import Time
    from picker_common import qos
    from picker_common.images import camera_info_from, numpy_to_image
    from picker_interfaces.msg import FruitArray
    from sensor_msgs.msg import CameraInfo, Image

    got: list[FruitArray] = []
    debug: list[Image] = []
    node.create_subscription(FruitArray, "global/fixed/fruits", got.append, qos.STATE)
    node.create_subscription(Image, "global/fixed/debug_image", debug.append, qos.SENSOR)
    _tf = _static_tf(node, rendered)
    launch("picker_perception", "fixed_depth", "--params-file", str(CONFIG / "fixed_depth.yaml"))
    info_pub = node.create_publisher(CameraInfo, "fixed_camera/camera_info", qos.CAMERA_INFO)
    img_pub = node.create_publisher(Image, "fixed_camera/image_raw", qos.SENSOR)
    frame = rendered["fixed"]

    def publish() -> None:
        stamp = Time(sec=7, nanosec=0)
        info_pub.publish(camera_info_from(frame.model, "fixed_camera_optical_frame", stamp))
        img_pub.publish(numpy_to_image(frame.rgb, "rgb8", stamp, "fixed_camera_optical_frame"))

    _pump(node, publish, lambda: bool(got) and bool(debug), 40.0, "fixed_depth output")
    msg = got[-1]
    assert msg.header.frame_id == "base_link"
    assert len(msg.fruits) == 1 and msg.fruits[0].source == "fixed", msg.fruits
    f = msg.fruits[0]
    # Within 1 % of the camera-fruit distance (7 cm fruit, 7 cm prior), in base_link through /tf_static.
    p_true = rendered["fixed_truth"][0]
    cam_pos = rendered["base_T_fixed"][:3, 3]
    err = np.linalg.norm(np.array([f.position.x, f.position.y, f.position.z]) - p_true)
    assert err / np.linalg.norm(p_true - cam_pos) < 0.01, err
    assert f.stage == 2 and f.confidence > 0.9
    assert (debug[-1].width, debug[-1].height) == (640, 480)
