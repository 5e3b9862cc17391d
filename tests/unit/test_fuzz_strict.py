"""The live benchmark's strict fuzz: every command is refused (nothing moves), no fruit reaches the planner's
map, no arm report is taken, and every image or camera model is one no node can use."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_common.images import camera_from_info
from picker_core.params import validate
from picker_core.planning.cruise import Pose2D, aisles_from_layout, cruise_legs
from picker_core.planning.errors import PlanningError
from picker_core.planning.harvest import HarvestConfig, HarvestManager
from picker_eval.bench.fuzz import COMMAND_KINDS, KINDS, Fuzzer
from picker_planning import messages as m
from picker_world.bridge_core import SimBridgeCore
from picker_world.bridge_params import SimBridgeParams

from tests.unit.test_fuzz_commands import CALLBACKS, Receiver


@pytest.mark.parametrize("seed", [0, 1])
def test_strict_commands_are_all_refused(seed: int) -> None:
    core = SimBridgeCore(validate(SimBridgeParams, {"scenario": "lab_box", "renderer": "tiny", "rtf": 0.0}))
    try:
        rx, fz = Receiver(core), Fuzzer(seed, strict=True)
        q0, pose0 = core.world.arm.positions().copy(), core.world.base_pose()
        for k in range(1200):
            kind = COMMAND_KINDS[k % len(COMMAND_KINDS)]
            CALLBACKS[kind](rx, fz.message(kind, core.world.time_s))
            if k % 5 == 0:
                rx.report(core.advance(float(k), lambda t: None))
        assert core.world.time_s > 1.0
        assert float(np.max(np.abs(core.world.arm.positions() - q0))) < 1e-3, "a strict fuzz command moved the arm"
        assert np.allclose(np.asarray(core.world.base_pose()), np.asarray(pose0), atol=1e-3)
        assert core.audit.unsafe_commands == 0
    finally:
        core.world.close()


def test_strict_fruits_and_arm_reports_are_all_dropped() -> None:
    mgr = HarvestManager(cruise_legs(aisles_from_layout([0.0], -1.2, 3.6)), HarvestConfig())
    fz, t = Fuzzer(3, strict=True), 0.0
    mgr.on_odom(t, Pose2D(-1.2, 0.0, 0.0))
    mgr.start(t)
    for _ in range(400):
        arr, arm = fz.message("fruits", t), fz.message("servo_state", t)
        assert arr.fruits, "an empty array is a valid report, not a malformed one"
        try:
            mgr.on_fruits(t, "stereo", m.stamp_s(arr.header.stamp), False, *m.fruit_fields(arr))
        except PlanningError:
            pass
        with pytest.raises(PlanningError):
            mgr.on_arm_phase(t, str(arm.phase), str(arm.fruit_id))
        t += 0.05
    assert not mgr.fruit_map.tracks()


def test_strict_images_and_camera_models_are_unusable() -> None:
    fz = Fuzzer(5, strict=True)
    bpp = {"rgb8": 3, "bgr8": 3, "mono8": 1, "32FC1": 4}
    for _ in range(500):
        img = fz.message("hand_image", 1.0)
        whole = img.encoding in bpp and img.step == img.width * bpp[img.encoding] and img.width * img.height > 0
        assert not (whole and len(img.data) == img.step * img.height), img.encoding
        info = fz.message("stereo_info", 1.0)
        assert not all(math.isfinite(v) for v in info.p)
        with pytest.raises(ValueError, match="camera_info"):
            camera_from_info(info)
    assert set(fz.sent) == {"hand_image", "stereo_info"} and all(kind in KINDS for kind in fz.sent)


def test_the_robots_own_camera_models_still_pass() -> None:
    from builtin_interfaces.msg import Time
    from picker_common.images import camera_info_from
    from picker_core.camera import PinholeCamera

    for d in ((), (0.01, -0.02, 0.0, 0.0, 0.001)):
        cam = PinholeCamera(1280, 720, 900.0, 900.0, 640.0, 360.0, -45.0, d)
        back = camera_from_info(camera_info_from(cam, "stereo_left_optical", Time()))
        assert (back.width, back.fx, back.tx, back.d) == (1280, 900.0, -45.0, d)
