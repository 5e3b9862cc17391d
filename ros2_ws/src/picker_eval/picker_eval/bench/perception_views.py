"""The survey views the planner takes, rendered in-process, with the ground truth that scores them.

For each seeded scenario (greenhouse_tomato, citrus_tree) the chassis stands at the planner's survey stops
along each aisle (the grower's map of picker_eval.scenario_map: from the aisle start, one stop every
survey spacing of config/chassis_planner.yaml, serpentine), the lift at every survey height; at each stop
and height the stereo pair is rendered, and the fixed camera once per stop (it rides on the chassis).

Ground truth (evaluation only; the estimators see the pixels and the camera models): fruit centres in
each camera's optical frame, and from PyBullet's segmentation mask (World.render_fruit_labels) the pixels
of each fruit that the camera really sees, hence per fruit and view: visible fraction of its silhouette,
cut by an image border, several visible pieces (a stem or leaf across it), touching another fruit.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from typing import Any

import cv2
import numpy as np
import yaml
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera, StereoCamera
from picker_core.params import ParameterError, validate
from picker_core.planning.config import HarvestParams
from picker_core.resources import ResourceError, config_dir, config_file
from picker_core.silhouette import SilhouetteFitError, sphere_image_ellipse
from picker_core.transforms import apply, invert

from picker_eval.bench.common import BenchError
from picker_eval.bench.perception_scenes import world_module

SCENARIOS = ("greenhouse_tomato", "citrus_tree")
SETTLE_STEPS = 48  # physics steps after placing the chassis: far fruit freeze / near ones thaw as in a run
PIECE_MIN_FRAC = 0.03  # a visible piece of a fruit smaller than this share of its pixels is not counted
BORDER_MARGIN_PX = 1.0


@dataclass(frozen=True)
class FruitView:
    """One fruit as one camera sees it (truth)."""

    centre: NDArray[np.float64]  # optical frame (m)
    visible_px: int
    silhouette_px: float  # area of the fruit's whole image outline (px^2)
    in_image: bool  # the whole outline lies inside the image
    pieces: int  # visible connected pieces (0: hidden)
    touches_fruit: bool  # its visible pixels touch another fruit's

    @property
    def visible_frac(self) -> float:
        return float(min(1.0, self.visible_px / self.silhouette_px)) if self.silhouette_px > 0 else 0.0


@dataclass(frozen=True)
class TruthFruit:
    id: str
    stage: int
    diameter_m: float
    ahead_m: float  # base_link x minus the arm base x (the planner's range rule)


@dataclass
class StereoView:
    scenario: str
    stop: int
    lift_m: float
    left: NDArray[np.uint8]
    right: NDArray[np.uint8]
    base_T_left: NDArray[np.float64]
    fruit: list[TruthFruit]
    in_left: list[FruitView]  # same order as fruit
    in_right: list[FruitView]


@dataclass
class FixedView:
    scenario: str
    stop: int
    image: NDArray[np.uint8]
    base_T_cam: NDArray[np.float64]
    fruit: list[TruthFruit]
    seen: list[FruitView]


@dataclass(frozen=True)
class ScenarioViews:
    scenario: str
    seed: int
    stereo_camera: StereoCamera
    fixed_camera: PinholeCamera
    stereo: list[StereoView]
    fixed: list[FixedView]
    stops: list[tuple[float, float, float]]
    arm_x: float  # arm base x in base_link (m): "ahead" = base x - arm_x


def planner_config() -> HarvestParams:
    """The chassis planner's harvest parameters: HarvestParams' defaults with config/chassis_planner.yaml."""
    try:
        doc = yaml.safe_load(config_file("chassis_planner.yaml").read_text()) or {}
        values = dict(doc.get("/**", {}).get("ros__parameters", {}) or {})
    except (OSError, AttributeError, yaml.YAMLError, ResourceError) as exc:
        raise BenchError(f"cannot read the chassis planner's parameters: {exc}") from exc
    names = {f.name for f in fields(HarvestParams)}
    try:
        return validate(HarvestParams, {k: v for k, v in values.items() if k in names})
    except ParameterError as exc:
        raise BenchError(f"chassis_planner.yaml: {exc}") from exc


def survey_stops(scenario: str, spacing_m: float) -> list[tuple[float, float, float]]:
    """(x, y, yaw) of the survey stops: every spacing_m from each aisle's start, serpentine."""
    from picker_eval.scenario_map import aisle_map  # noqa: PLC0415 - needs picker_world on the path

    world_module()
    centres, (x0, x1) = aisle_map(scenario, None)
    stops: list[tuple[float, float, float]] = []
    n = int(np.floor((x1 - x0) / spacing_m + 1e-9)) + 1
    for k, y in enumerate(centres):
        xs = [x0 + i * spacing_m for i in range(n)]
        yaw = 0.0
        if k % 2 == 1:
            xs, yaw = [x1 - i * spacing_m for i in range(n)], float(np.pi)
        stops += [(float(x), float(y), yaw) for x in xs]
    return stops


def _view_stats(
    labels: NDArray[np.int32], camera: PinholeCamera, centres: NDArray[np.float64], radii: NDArray[np.float64]
) -> list[FruitView]:
    """Per fruit k (label k + 1): what the camera sees of it (see FruitView)."""
    out: list[FruitView] = []
    counts = np.bincount(labels.reshape(-1), minlength=len(centres) + 1)
    h, w = labels.shape
    kernel = np.ones((5, 5), np.uint8)
    for k, (c, r) in enumerate(zip(centres, radii)):
        n_vis = int(counts[k + 1])
        area, in_image, bbox = 0.0, False, None
        if c[2] > r:
            try:
                e = sphere_image_ellipse(c, float(r), camera)
            except SilhouetteFitError:
                e = None
            if e is not None:
                area = e.area
                a = e.semi_major + BORDER_MARGIN_PX
                in_image = bool(e.cx - a >= 0 and e.cy - a >= 0 and e.cx + a <= w - 1 and e.cy + a <= h - 1)
                bbox = (int(np.floor(e.cx - a)) - 3, int(np.floor(e.cy - a)) - 3,
                        int(np.ceil(e.cx + a)) + 4, int(np.ceil(e.cy + a)) + 4)
        pieces, touches = 0, False
        if n_vis > 0 and bbox is not None:
            u0, v0 = max(bbox[0], 0), max(bbox[1], 0)
            u1, v1 = min(bbox[2], w), min(bbox[3], h)
            crop = labels[v0:v1, u0:u1]
            own = (crop == k + 1).astype(np.uint8)
            if int(own.sum()) < n_vis:  # pixels outside the expected outline: take the whole image
                crop, own = labels, (labels == k + 1).astype(np.uint8)
            n, _, stats, _ = cv2.connectedComponentsWithStats(own, connectivity=8)
            pieces = int(np.count_nonzero(stats[1:, cv2.CC_STAT_AREA] >= PIECE_MIN_FRAC * n_vis))
            ring = cv2.dilate(own, kernel) > 0
            touches = bool(np.any(ring & (crop > 0) & (crop != k + 1)))
        out.append(FruitView(np.asarray(c, dtype=float), n_vis, area, in_image, pieces, touches))
    return out


def arm_base_x(world: Any) -> float:
    """x of the arm base in base_link (m)."""
    return float((invert(world.link_transform("base_link")) @ world.link_transform("arm_base_link"))[0, 3])


def _truth(world: Any, optical_frames: tuple[str, ...]) -> tuple[list[TruthFruit], list[NDArray[np.float64]],
                                                                  NDArray[np.float64]]:
    """Hanging fruit, their centres in each optical frame, radii (m)."""
    fruits = [f for f in world.fruits() if f.on_plant]
    base_T_world = invert(world.link_transform("base_link"))
    arm_x = arm_base_x(world)
    pos = np.array([f.position for f in fruits], dtype=float).reshape(-1, 3)
    in_base = apply(base_T_world, pos) if len(pos) else pos
    truth = [TruthFruit(f.id, int(f.stage), float(f.diameter_m), float(in_base[i, 0] - arm_x))
             for i, f in enumerate(fruits)]
    centres = [apply(invert(world.link_transform(fr)), pos) if len(pos) else pos for fr in optical_frames]
    return truth, centres, np.array([0.5 * f.diameter_m for f in fruits], dtype=float)


def _labels_for(world: Any, camera: str, ids: list[str]) -> NDArray[np.int32]:
    """The camera's fruit labels renumbered to 1 + index into ids (0: no fruit of ids)."""
    lab, all_ids = world.render_fruit_labels(camera)
    index = {fid: i for i, fid in enumerate(ids)}
    table = np.zeros(len(all_ids) + 1, dtype=np.int32)
    for j, fid in enumerate(all_ids):
        if fid in index:
            table[j + 1] = index[fid] + 1
    return np.asarray(table[lab], dtype=np.int32)


def capture(scenario: str, seed: int, max_stops: int | None = None) -> ScenarioViews:
    """Render every survey view of the seeded scenario (see the module docstring)."""
    cfg = planner_config()
    lifts = [float(h) for h in cfg.survey_lifts]
    spacing = min(cfg.survey_spacing_m, cfg.fixed_survey_spacing_m)  # both cameras' survey stops
    stops = survey_stops(scenario, spacing)[:max_stops]
    wm = world_module()
    try:
        world = wm.World(scenario, seed=seed, config_dir=config_dir())
    except Exception as exc:  # the world's own errors carry the reason
        raise BenchError(f"cannot build the {scenario} world (seed {seed}): {exc}") from exc
    try:
        st = StereoCamera(world.camera("stereo_left"), world.camera("stereo_right"))
        fixed_cam = world.camera("fixed_camera")
        stereo: list[StereoView] = []
        fixed: list[FixedView] = []
        for k, (x, y, yaw) in enumerate(stops):
            world.teleport_base(x, y, yaw)
            for j, lift in enumerate(lifts):
                q = world.joint_positions()
                q[0] = lift
                world.reset_joint_positions(q)
                world.step(SETTLE_STEPS)
                frames = ("stereo_left_optical_frame", "stereo_right_optical_frame", "fixed_camera_optical_frame")
                truth, centres, radii = _truth(world, frames)
                ids = [t.id for t in truth]
                base_T_world = invert(world.link_transform("base_link"))
                left, right = world.render("stereo_left").rgb, world.render("stereo_right").rgb
                stereo.append(StereoView(
                    scenario, k, lift, left, right, base_T_world @ world.link_transform(frames[0]), truth,
                    _view_stats(_labels_for(world, "stereo_left", ids), st.left, centres[0], radii),
                    _view_stats(_labels_for(world, "stereo_right", ids), st.right, centres[1], radii)))
                if j == 0:  # one capture of the chassis camera per survey
                    fixed.append(FixedView(
                        scenario, k, world.render("fixed_camera").rgb,
                        base_T_world @ world.link_transform(frames[2]), truth,
                        _view_stats(_labels_for(world, "fixed_camera", ids), fixed_cam, centres[2], radii)))
        return ScenarioViews(scenario, seed, st, fixed_cam, stereo, fixed, stops, arm_base_x(world))
    finally:
        world.close()


def iter_views(seeds: list[int], scenarios: tuple[str, ...] = SCENARIOS,
               max_stops: int | None = None) -> Iterator[ScenarioViews]:
    for seed in seeds:
        for sc in scenarios:
            yield capture(sc, seed, max_stops)
