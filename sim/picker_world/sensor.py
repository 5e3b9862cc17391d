"""What a real camera does to the image the renderer draws: lens distortion, motion blur, exposure, noise.

Applied to a rendered pinhole image in the order light meets them (realism.CameraDials):
1. lens distortion (plumb_bob k1, k2, p1, p2, k3): the output pixel (u, v) shows the scene ray that the
   distortion model maps onto it, sampled from a pinhole render with a margin (`margin_px`); the same D
   goes into camera_info, so undistorting with it (picker_core.camera) gives back the pinhole image;
2. motion blur: the mean of the image over the exposure time, from each pixel's image motion (the
   interaction matrix of the camera's twist at the pixel's depth);
3. auto-exposure and white balance: an exposure gain that drifts (log random walk) and, with a target,
   is steered by an auto-exposure loop measuring the previous frame (as a real AE lags by a frame);
   R/G and B/G gains that drift within bounds;
4. photon shot noise and read noise: pixel value v (0..255) = v/255 * full_well_e electrons, Poisson
   approximated by a normal with variance e + read_noise_e^2, then quantised to 8 bits.
Pixel values are treated as linear in light (no gamma). Each camera has its own random stream
(realism.stream); the stereo pair shares one exposure state (one AE for both sensors).
Held by tests/unit/test_realism_camera.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera

from picker_world.realism import CameraDials, stream

NOISE_POOL = 6_000_000  # standard normals drawn once; each frame takes a slice at a random offset (cost)
BLUR_MAX_SAMPLES = 9  # images averaged along the motion at most (a longer smear is sampled sparser)
BLUR_MIN_PX = 0.5  # image motion below this (px over the exposure) is not rendered
EXPOSURE_GROUPS = {"stereo_left": "stereo", "stereo_right": "stereo"}


def has_distortion(d: tuple[float, ...]) -> bool:
    return any(v != 0.0 for v in d)


def distort_normalised(
    x: NDArray[np.float64], y: NDArray[np.float64], d: tuple[float, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """plumb_bob (OpenCV) distortion of normalised image coordinates."""
    k1, k2, p1, p2, k3 = d
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return xd, yd


def margin_px(cam: PinholeCamera, d: tuple[float, ...]) -> int:
    """Extra pinhole border (px each side) that the distorted image's corners may look into."""
    if not has_distortion(d):
        return 0
    u = np.array([0.0, cam.width - 1.0, 0.0, cam.width - 1.0, (cam.width - 1) / 2.0, 0.0])
    v = np.array([0.0, 0.0, cam.height - 1.0, cam.height - 1.0, 0.0, (cam.height - 1) / 2.0])
    xs, ys = undistort_normalised((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, d)
    over_u = np.maximum(np.abs(xs * cam.fx + cam.cx - (cam.width - 1) / 2.0) - (cam.width - 1) / 2.0, 0.0)
    over_v = np.maximum(np.abs(ys * cam.fy + cam.cy - (cam.height - 1) / 2.0) - (cam.height - 1) / 2.0, 0.0)
    return int(math.ceil(float(max(over_u.max(), over_v.max())))) + 2


def undistort_normalised(
    xd: NDArray[np.float64], yd: NDArray[np.float64], d: tuple[float, ...], iters: int = 20
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Inverse of distort_normalised by fixed-point iteration (converges for the lenses of the profiles)."""
    x, y = xd.copy(), yd.copy()
    for _ in range(iters):
        xe, ye = distort_normalised(x, y, d)
        x, y = x - (xe - xd), y - (ye - yd)
    return x, y


@dataclass
class _Exposure:
    t_s: float | None = None
    log_gain: float = 0.0
    log_wb: tuple[float, float] = (0.0, 0.0)  # R/G, B/G


class CameraSensor:
    """The sensor and lens effects of one world's cameras (state: exposure, white balance, random streams)."""

    def __init__(self, dials: CameraDials, seed: int) -> None:
        self.dials = dials
        self.seed = seed
        self._maps: dict[str, tuple[NDArray[np.float32], NDArray[np.float32]]] = {}
        self._exposure: dict[str, _Exposure] = {}
        self._rngs: dict[str, np.random.Generator] = {}
        self._pool: NDArray[np.float32] | None = None

    @property
    def distortion(self) -> tuple[float, float, float, float, float]:
        return self.dials.distortion

    def render_margin(self, cam: PinholeCamera) -> int:
        return margin_px(cam, self.dials.distortion)

    def _rng(self, key: str) -> np.random.Generator:
        if key not in self._rngs:
            self._rngs[key] = stream(self.seed, f"camera:{key}")
        return self._rngs[key]

    def _normals(self, name: str, shape: tuple[int, ...]) -> NDArray[np.float32]:
        """Standard normals for one frame: a slice of a pool drawn once, at a random offset (a fresh draw
        per frame costs ~30 ms for a 1280 x 720 image on this machine)."""
        n = int(np.prod(shape))
        rng = self._rng(f"noise:{name}")
        if n > NOISE_POOL // 2:
            return rng.standard_normal(shape, dtype=np.float32)
        if self._pool is None:
            self._pool = self._rng("noise:pool").standard_normal(NOISE_POOL, dtype=np.float32)
        start = int(rng.integers(0, NOISE_POOL - n))
        return self._pool[start : start + n].reshape(shape)

    def distort(self, name: str, cam: PinholeCamera, canvas: NDArray[np.uint8], margin: int) -> NDArray[np.uint8]:
        """The distorted image of a pinhole canvas rendered with `margin` px more on every side."""
        if not has_distortion(self.dials.distortion):
            return canvas
        if name not in self._maps:
            u, v = np.meshgrid(np.arange(cam.width, dtype=float), np.arange(cam.height, dtype=float))
            x, y = undistort_normalised((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, self.dials.distortion)
            self._maps[name] = (
                (x * cam.fx + cam.cx + margin).astype(np.float32),
                (y * cam.fy + cam.cy + margin).astype(np.float32),
            )
        mx, my = self._maps[name]
        remapped = cv2.remap(canvas, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        out = np.asarray(remapped, dtype=np.uint8)
        return out

    def blur(
        self,
        rgb: NDArray[np.uint8],
        depth_m: NDArray[np.float64] | None,
        cam: PinholeCamera,
        twist: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
        margin: int,
    ) -> NDArray[np.uint8]:
        """Motion blur over exposure_time_s for a camera moving with `twist` = (v, w) in its optical frame."""
        t_e = self.dials.exposure_time_s
        if t_e <= 0.0 or twist is None or depth_m is None:
            return rgb
        v, w = twist
        h, wd = rgb.shape[:2]
        u, vv = np.meshgrid(np.arange(wd, dtype=np.float64), np.arange(h, dtype=np.float64))
        x = (u - cam.cx - margin) / cam.fx
        y = (vv - cam.cy - margin) / cam.fy
        inv_z = 1.0 / np.maximum(depth_m, 1e-3)
        xdot = (-v[0] + x * v[2]) * inv_z + x * y * w[0] - (1 + x * x) * w[1] + y * w[2]
        ydot = (-v[1] + y * v[2]) * inv_z + (1 + y * y) * w[0] - x * y * w[1] - x * w[2]
        du = (cam.fx * t_e * xdot).astype(np.float32)
        dv = (cam.fy * t_e * ydot).astype(np.float32)
        peak = float(np.sqrt(np.max(du * du + dv * dv)))
        if peak < BLUR_MIN_PX:
            return rgb
        n = min(BLUR_MAX_SAMPLES, int(math.ceil(peak)) + 1)
        acc = np.zeros(rgb.shape, dtype=np.float32)
        uf, vf = u.astype(np.float32), vv.astype(np.float32)
        for s in np.linspace(-0.5, 0.5, n, dtype=np.float32):
            acc += cv2.remap(rgb, uf + s * du, vf + s * dv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return np.clip(acc / n + 0.5, 0, 255).astype(np.uint8)

    def expose(self, name: str, rgb: NDArray[np.uint8], t_s: float) -> NDArray[np.uint8]:
        """Exposure and white-balance gains, then shot and read noise, quantised to 8 bits."""
        dl = self.dials
        drift = dl.exposure_drift > 0 or dl.auto_exposure_target > 0 or dl.white_balance_drift > 0
        if not drift and dl.full_well_e <= 0.0:
            return rgb
        img = rgb.astype(np.float32)
        gains = np.ones(3, dtype=np.float32)
        if drift:
            key = EXPOSURE_GROUPS.get(name, name)
            st = self._exposure.setdefault(key, _Exposure())
            rng = self._rng(f"exposure:{key}")
            dt = 0.0 if st.t_s is None else max(0.0, t_s - st.t_s)
            if dt > 0.0 or st.t_s is None:
                st.log_gain += dl.exposure_drift * math.sqrt(dt) * float(rng.standard_normal())
                lim = dl.white_balance_max
                wb = [
                    float(np.clip(g + dl.white_balance_drift * math.sqrt(dt) * rng.standard_normal(), -lim, lim))
                    for g in st.log_wb
                ]
                st.log_wb = (wb[0], wb[1])
                st.t_s = t_s
            gains = np.exp(np.array([st.log_gain + st.log_wb[0], st.log_gain, st.log_gain + st.log_wb[1]]))
            gains = gains.astype(np.float32)
            if dl.auto_exposure_target > 0.0 and name != "stereo_right":
                # The loop measures this frame and sets the next one's exposure (a one-frame lag).
                level = max(float(rgb[::4, ::4].mean()) * float(gains.mean()) / 255.0, 1e-3)
                alpha = 1.0 - math.exp(-max(dt, 1e-3) / dl.ae_time_constant_s)
                lg = st.log_gain + alpha * (math.log(dl.auto_exposure_target) - math.log(level))
                st.log_gain = float(np.clip(lg, -math.log(dl.ae_max_gain), math.log(dl.ae_max_gain)))
        img *= gains
        if dl.full_well_e > 0.0:
            # In 8-bit units: variance (v * fw / 255 + r^2) * (255 / fw)^2 = v * 255 / fw + (r * 255 / fw)^2.
            k = np.float32(255.0 / dl.full_well_e)
            np.clip(img, 0.0, 255.0, out=img)
            sd = np.sqrt(img * k + np.float32((dl.read_noise_e * 255.0 / dl.full_well_e) ** 2))
            sd *= self._normals(name, img.shape)
            img += sd
        img += np.float32(0.5)
        np.clip(img, 0, 255, out=img)
        return img.astype(np.uint8)
