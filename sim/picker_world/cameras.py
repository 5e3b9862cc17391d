"""The robot's four cameras: pinhole models from robot.yaml, their mounts, and rendering their images.

CAMERAS = stereo_left, stereo_right (Shi's pair on the lift platform), fixed_camera (a chassis mast),
hand_camera (at the palm, looking along the approach axis). A rendered image's pixel (u, v) (OpenCV
centres, row 0 = top) is exactly where the camera model projects (tests/unit/test_world_camera.py).

Renderers (on a machine without a GPU): EGL (Mesa llvmpipe) is the default when it loads. It renders in
one projective-texture pass: PyBullet's default EGL path first draws a 4096 x 4096 shadow map, a fixed
~35 ms per image even at 8 x 8 px; without it images keep their colours and lighting, not cast shadows
(as TinyRenderer with shadow=0). EGL caches a mesh by file name ignoring meshScale (fruit.py writes one
OBJ per fruit size) and resamples images wider than ~1100 px (wide images are rendered in strips).
TinyRenderer (fallback) samples half a pixel off (compensated) and, with geometry whose vertices come
within millimetres of the camera plane (the hand camera inside foliage or next to the fixed camera's
mast), one image can take seconds or practically forever: prefer EGL for the hand camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pybullet
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera
from picker_core.robot_config import RobotConfig
from picker_core.transforms import BODY_R_OPTICAL, invert, make_transform, rpy_to_matrix

from picker_world.engine import Engine, quiet_stdout
from picker_world.errors import WorldCommandError
from picker_world.realism import CameraDials
from picker_world.scenarios import Lighting
from picker_world.sensor import CameraSensor

Twist = tuple[NDArray[np.float64], NDArray[np.float64]]  # (v, w) of a camera in its optical frame
SHADOW_MAP_RESOLUTION = 2048  # px of EGL's shadow map (PyBullet's default 4096 costs ~35 ms per image)

CAMERAS: tuple[str, ...] = ("stereo_left", "stereo_right", "fixed_camera", "hand_camera")
OPTICAL_FRAMES: dict[str, str] = {c: f"{c}_optical_frame" for c in CAMERAS}
# The link each camera rides on (its motion: motion blur).
CAMERA_PARENT_LINKS = {
    "stereo_left": "arm_base_link",
    "stereo_right": "arm_base_link",
    "fixed_camera": "base_link",
    "hand_camera": "tool_link",
}
# Hand camera optical frame in tool_link: z_opt = approach (x4), x_opt = finger axis (z4), y_opt = -y4.
TOOL_R_HAND_OPTICAL = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
# Clip planes (m). Farther geometry costs raster time and no consumer needs it: the global cameras range
# fruit to ~2.2 m, the hand camera servos within ~0.6 m (background colour beyond).
NEAR_FAR_M = {
    "stereo_left": (0.05, 6.0),
    "stereo_right": (0.05, 6.0),
    "fixed_camera": (0.05, 6.0),
    "hand_camera": (0.005, 2.0),
}
EGL_MAX_STRIP_WIDTH = 1024  # px; wider EGL renders come back resampled
# OpenGL eye frame: x right, y up, looking down -z = the optical frame rotated pi about x.
OPTICAL_T_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class CameraFrame:
    camera: str
    rgb: NDArray[np.uint8]  # (H, W, 3), row 0 = top, column 0 = left (ROS optical convention)
    model: PinholeCamera
    world_T_optical: NDArray[np.float64]
    time_s: float


def unknown_camera(name: str) -> WorldCommandError:
    return WorldCommandError(f"unknown camera {name!r} (known: {CAMERAS})")


def camera_models(cfg: RobotConfig) -> dict[str, PinholeCamera]:
    """The pinhole model of each camera (camera_info is made from it)."""
    st, fc, hc = cfg.stereo, cfg.fixed_camera, cfg.hand_camera
    cx, cy = _centre(st.cx, st.width), _centre(st.cy, st.height)
    left = PinholeCamera(st.width, st.height, st.fx, st.fy, cx, cy)
    right = PinholeCamera(st.width, st.height, st.fx, st.fy, cx, cy, tx=-st.fx * st.baseline)
    fixed = PinholeCamera(fc.width, fc.height, fc.fx, fc.fy, _centre(fc.cx, fc.width), _centre(fc.cy, fc.height))
    hand = PinholeCamera.from_fov(hc.width, hc.height, math.radians(hc.hfov_deg))
    return {"stereo_left": left, "stereo_right": right, "fixed_camera": fixed, "hand_camera": hand}


def _centre(c: float, size: int) -> float:
    """A principal point from robot.yaml: the image centre when not given (NaN)."""
    return float(c) if math.isfinite(c) else (size - 1) / 2.0


def camera_mount(cfg: RobotConfig, name: str) -> tuple[str, NDArray[np.float64]]:
    """(parent frame, parent_T_optical) of a camera; static, for /tf_static."""
    if name in ("stereo_left", "stereo_right"):
        side = 0.5 if name == "stereo_left" else -0.5
        # Shi: the pair's centre is the camera origin, 0.20 m ahead of the arm base, axes aligned with it
        # (rpy_from_arm_base: a calibrated rig's rotation about that centre); the right camera sits +B along
        # the left optical x (= -y of the arm base).
        rig = rpy_to_matrix(*cfg.stereo.rpy_from_arm_base)
        off = np.asarray(cfg.stereo.offset_from_arm_base_xyz) + rig @ np.array([0.0, side * cfg.stereo.baseline, 0.0])
        return "arm_base_link", make_transform(off, rig @ BODY_R_OPTICAL)
    if name == "fixed_camera":
        fc = cfg.fixed_camera
        return "base_link", make_transform(fc.xyz_in_base_link, rpy_to_matrix(*fc.rpy_in_base_link) @ BODY_R_OPTICAL)
    if name == "hand_camera":
        return "tool_link", make_transform((0.0, 0.0, 0.0), TOOL_R_HAND_OPTICAL)
    raise unknown_camera(name)


class Renderer:
    """Rasterises a camera's view with the engine's renderer so that its pixels follow the camera model.

    `models` are the cameras as robot.yaml describes them, or as the robot's calibration (`belief`) does
    (camera_info is made from them, with the lens distortion of the realism dials); `true_models` the
    cameras as built (rig.py), which the pixels follow.
    With the ideal camera dials the image is the renderer's output untouched.
    """

    def __init__(
        self,
        engine: Engine,
        cfg: RobotConfig,
        lighting: Lighting,
        dials: CameraDials | None = None,
        seed: int = 0,
        true_models: dict[str, PinholeCamera] | None = None,
        belief: RobotConfig | None = None,
    ) -> None:
        self.engine, self.lighting = engine, lighting
        dials = dials or CameraDials()
        # camera_info's models: the robot's calibration (`belief`, a calibration overlay) or robot.yaml's.
        self.models = camera_models(belief or cfg)
        if any(dials.distortion):
            self.models = {k: replace(m, d=tuple(dials.distortion)) for k, m in self.models.items()}
        self.true_models = dict(true_models) if true_models is not None else dict(self.models)
        self.sensor = CameraSensor(dials, seed) if dials != CameraDials() else None
        self.shadows = dials.shadows
        self._rendered = False
        # EGL: single projective-texture pass (no cast shadows, ~2x faster); False = PyBullet's default
        # two-pass shadow-mapped render (kept for comparison in the sim benchmark; the shadows dial).
        self.egl_single_pass = not dials.shadows
        if dials.shadows and engine.render_flag != pybullet.ER_TINY_RENDERER:
            engine.p.configureDebugVisualizer(shadowMapResolution=SHADOW_MAP_RESOLUTION)

    @property
    def needs_twist(self) -> bool:
        """The camera effects need each camera's twist (motion blur)."""
        return self.sensor is not None and self.sensor.dials.exposure_time_s > 0.0

    def model(self, name: str) -> PinholeCamera:
        try:
            return self.models[name]
        except KeyError:
            raise unknown_camera(name) from None

    def render(
        self, name: str, world_T_optical: NDArray[np.float64], time_s: float, twist: Twist | None = None
    ) -> CameraFrame:
        """Render a camera at world_T_optical: rgb (H, W, 3) uint8 whose pixels follow the true model's K
        (model(name)'s with the ideal rig), through the camera effects of the dials (sensor.py)."""
        cam = self.model(name)
        true = self.true_models[name]
        sensor = self.sensor
        margin = 0 if sensor is None else sensor.render_margin(true)
        canvas = true
        if margin:
            canvas = replace(true, width=true.width + 2 * margin, height=true.height + 2 * margin,
                             cx=true.cx + margin, cy=true.cy + margin, tx=0.0, d=())
        moving = twist is not None and float(np.abs(twist[0]).max() + np.abs(twist[1]).max()) > 1e-4
        want_depth = sensor is not None and moving and sensor.dials.exposure_time_s > 0.0
        if not want_depth:
            twist = None
        view = invert(world_T_optical @ OPTICAL_T_GL)
        near, far = NEAR_FAR_M[name]
        if self._rendered:
            rgb, depth, _ = self._pixels(canvas, view, near, far, want_depth)
        else:
            with quiet_stdout():  # the EGL plugin prints its GL vendor on the first image
                rgb, depth, _ = self._pixels(canvas, view, near, far, want_depth)
            self._rendered = True
        if sensor is not None:
            rgb = sensor.blur(rgb, depth, true, twist, margin)
            rgb = sensor.distort(name, true, rgb, margin)
            rgb = sensor.expose(name, rgb, time_s)
        return CameraFrame(name, rgb, cam, world_T_optical, time_s)

    def segmentation(self, name: str, world_T_optical: NDArray[np.float64]) -> NDArray[np.int32]:
        """PyBullet body id per pixel of the true camera at world_T_optical (-1 where none): ground truth
        for evaluation, without the camera effects of the dials."""
        self.model(name)
        near, far = NEAR_FAR_M[name]
        with quiet_stdout():
            _, _, seg = self._pixels(self.true_models[name], invert(world_T_optical @ OPTICAL_T_GL), near, far,
                                     want_seg=True)
        if seg is None:
            raise WorldCommandError("the renderer returned no segmentation mask")
        return seg

    def _pixels(
        self,
        cam: PinholeCamera,
        view: NDArray[np.float64],
        near: float,
        far: float,
        want_depth: bool = False,
        want_seg: bool = False,
    ) -> tuple[NDArray[np.uint8], NDArray[np.float64] | None, NDArray[np.int32] | None]:
        """Rasterise so that pixel (u, v) (OpenCV centres) is exactly where `cam` projects; with want_depth
        the depth (m) and with want_seg PyBullet's segmentation mask (body id, -1 for none) too.

        TinyRenderer samples half a pixel off (+0.5 in u, -0.5 in v), compensated in the principal point;
        the EGL plugin resamples images wider than ~1100 px, so wide images are rendered as vertical
        strips and stitched.
        """
        lt = self.lighting
        flag = self.engine.render_flag
        kwargs: dict[str, Any] = {}
        du, dv = 0.0, 0.0
        max_w = cam.width
        if flag == pybullet.ER_TINY_RENDERER:
            du, dv = -0.5, 0.5
            kwargs = {
                "shadow": 1 if self.shadows else 0,
                "lightDirection": list(lt.direction),
                "lightAmbientCoeff": lt.ambient,
                "lightDiffuseCoeff": lt.diffuse,
                "lightSpecularCoeff": lt.specular,
            }
        else:
            max_w = EGL_MAX_STRIP_WIDTH
            if self.shadows:
                kwargs = {"lightDirection": list(lt.direction)}  # the sun: the shadow pass casts from it
        flags = 0 if want_seg else pybullet.ER_NO_SEGMENTATION_MASK
        if flag != pybullet.ER_TINY_RENDERER and self.egl_single_pass:
            # The projective-texture pass is a single pass without the 4096^2 shadow map: half the time of
            # the default EGL path (scripts/bench.sh sim reports both), the same colours and lighting minus
            # cast shadows (TinyRenderer runs with shadow=0 too). Untextured bodies sample the default white
            # texture.
            flags |= pybullet.ER_USE_PROJECTIVE_TEXTURE
        n_strips = -(-cam.width // max_w)
        edges = [round(k * cam.width / n_strips) for k in range(n_strips + 1)]
        out = np.empty((cam.height, cam.width, 3), dtype=np.uint8)
        depth = np.empty((cam.height, cam.width), dtype=np.float64) if want_depth else None
        seg_out = np.full((cam.height, cam.width), -1, dtype=np.int32) if want_seg else None
        view_l = view.T.reshape(-1).tolist()
        for u0, u1 in zip(edges[:-1], edges[1:]):
            strip = PinholeCamera(u1 - u0, cam.height, cam.fx, cam.fy, cam.cx - u0 + du, cam.cy + dv)
            proj = strip.gl_projection_matrix(near, far).T.reshape(-1).tolist()
            if flags & pybullet.ER_USE_PROJECTIVE_TEXTURE:
                kwargs["projectiveTextureView"] = view_l
                kwargs["projectiveTextureProj"] = proj
            _, _, px, zbuf, seg = self.engine.p.getCameraImage(
                strip.width,
                strip.height,
                viewMatrix=view_l,
                projectionMatrix=proj,
                renderer=flag,
                flags=flags,
                **kwargs,
            )
            out[:, u0:u1] = np.reshape(np.asarray(px, dtype=np.uint8), (strip.height, strip.width, 4))[:, :, :3]
            if depth is not None:
                zb = np.reshape(np.asarray(zbuf, dtype=np.float64), (strip.height, strip.width))
                depth[:, u0:u1] = far * near / (far - (far - near) * zb)  # OpenGL depth buffer -> metres
            if seg_out is not None:
                seg_out[:, u0:u1] = np.reshape(np.asarray(seg, dtype=np.int32), (strip.height, strip.width))
        return out, depth, seg_out
