"""Scene set-up shared by the perception benchmarks and the stereo range calibration .

Everything here arranges the simulator (picker_world.World on the depth_sweep scenario) and reads its ground
truth for scoring; the estimators under test only ever see the rendered pixels and camera models.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera
from picker_core.resources import config_dir as installed_config_dir
from picker_core.transforms import apply, invert

from picker_eval.bench.common import BenchError

PARK = (0.0, 0.0, -20.0)  # unused fruit hang here, out of every view


def world_module() -> Any:
    """picker_world.world, imported on first use (PyBullet loads only for the benchmarks that render)."""
    from picker_world import world as world_mod  # noqa: PLC0415

    return world_mod


@dataclass
class SceneWorld:
    """A depth_sweep world whose own sweep fruit is parked, with a saved empty state to return to."""

    world: Any
    empty: Any
    tmp: tempfile.TemporaryDirectory | None

    def reset(self) -> None:
        self.world.restore_state(self.empty)

    def close(self) -> None:
        self.world.close()
        if self.tmp is not None:
            self.tmp.cleanup()

    def optical_T_world(self, camera: str) -> NDArray[np.float64]:
        return invert(self.world.link_transform(f"{camera}_optical_frame"))

    def truth_in(self, camera: str, fruit_id: str) -> NDArray[np.float64]:
        """Ground-truth centre of a fruit in a camera's optical frame (evaluation only)."""
        t = next(f for f in self.world.fruits() if f.id == fruit_id)
        return apply(self.optical_T_world(camera), np.array(t.position))

    def place_in(
        self,
        camera: str,
        centre_opt: NDArray[np.float64],
        axes_m: tuple[float, float, float],
        stage: int,
        fruit_id: str,
        seed: int,
        hsv: tuple[float, float, float] | None = None,
    ) -> str:
        w_T_o = self.world.link_transform(f"{camera}_optical_frame")
        centre = w_T_o[:3, :3] @ np.asarray(centre_opt, dtype=float) + w_T_o[:3, 3]
        return str(self.world.place_fruit(centre, axes_m, stage, fruit_id=fruit_id, seed=seed, hsv=hsv))


def make_world(
    seed: int, *, randomize_lighting: bool, stereo_size: tuple[int, int, float] | None = None
) -> SceneWorld:
    """depth_sweep world; stereo_size = (width, height, fx) re-renders the stereo pair at another resolution
    (a temporary copy of config/ with that stereo camera; everything else unchanged)."""
    wm = world_module()
    tmp: tempfile.TemporaryDirectory | None = None
    config_dir = installed_config_dir()
    if stereo_size is not None:
        tmp = tempfile.TemporaryDirectory(prefix="picker_bench_cfg_")
        source, config_dir = config_dir, Path(tmp.name) / "config"
        shutil.copytree(source, config_dir)
        robot = yaml.safe_load((config_dir / "robot.yaml").read_text())
        robot["stereo"].update(
            width=int(stereo_size[0]),
            height=int(stereo_size[1]),
            fx=float(stereo_size[2]),
            fy=float(stereo_size[2]),
        )
        (config_dir / "robot.yaml").write_text(yaml.safe_dump(robot, sort_keys=False))
    try:
        w = wm.World(
            "depth_sweep",
            seed=seed,
            config_dir=config_dir,
            overrides={"lighting": {"randomize": bool(randomize_lighting)}},
        )
    except Exception as exc:  # the world's own errors carry the reason
        if tmp is not None:
            tmp.cleanup()
        raise BenchError(f"cannot build the depth_sweep world: {exc}") from exc
    for f in w.fruits():
        w.move_fruit(f.id, PARK)
    return SceneWorld(w, w.save_state(), tmp)


def disc_px(
    camera: PinholeCamera, centre: NDArray[np.float64], radius_m: float
) -> tuple[float, float, float]:
    """Approximate image disc (u, v, radius px) of a sphere, for non-overlap checks while arranging scenes."""
    uv = camera.project(np.asarray(centre, dtype=float).reshape(1, 3))[0]
    z = float(centre[2])
    r = max(camera.fx, camera.fy) * radius_m / np.sqrt(max(z * z - radius_m * radius_m, 1e-9))
    return float(uv[0]), float(uv[1]), float(r)


def inside(camera: PinholeCamera, disc: tuple[float, float, float], margin_px: float) -> bool:
    u, v, r = disc
    return (
        u - r - margin_px >= 0
        and v - r - margin_px >= 0
        and u + r + margin_px <= camera.width - 1
        and v + r + margin_px <= camera.height - 1
    )


def overlaps(a: tuple[float, float, float], b: tuple[float, float, float], margin_px: float) -> bool:
    return float(np.hypot(a[0] - b[0], a[1] - b[1])) < a[2] + b[2] + margin_px
