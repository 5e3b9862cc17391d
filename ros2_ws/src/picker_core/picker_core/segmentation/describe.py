"""One outer contour of a candidate region -> fruit blobs: pixel statistics, outline, fit and the gates.

`describe_part` gives none (gated), one blob, or one blob per fruit when cluster splitting finds several
(`cluster_blobs`). Unripe (green) blobs, closest to foliage, must also be round, sharp-edged and mostly
arc-outlined (UnripeGateParams). Visibility = visible area / fitted ellipse area.

Cost: every array of a part is cut to its bounding box (plus a pixel for the outside of its outline); the
gates that need no fit are decided before any fit, and only blobs that could be clusters are split
(split.could_be_cluster).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.edges import crack_points, edge_contrast, hull_edge_tests
from picker_core.segmentation.fits import ellipse_inset_px, fit_ellipse, fit_trimmed
from picker_core.segmentation.model import UNRIPE, Blob
from picker_core.segmentation.params import SegmentationParams
from picker_core.segmentation.roi import Window, id_tables, window_stats
from picker_core.segmentation.split import (
    could_be_cluster,
    split_circles,
    suspicious_fit,
    thick,
)
from picker_core.silhouette import Ellipse


@dataclass(frozen=True)
class Frame:
    """What every part of one image shares."""

    rgb: NDArray[np.uint8]  # the unfiltered image
    params: SegmentationParams
    lut: NDArray[np.float64]  # ripeness score per hue
    # Band ids of an image window (x0, y0, x1, y1): the cluster splitting's view of other groups' pixels.
    window: Callable[[int, int, int, int], Window]

    @property
    def shape_hw(self) -> tuple[int, int]:
        return self.rgb.shape[0], self.rgb.shape[1]


def _part_box(outer: NDArray[np.int32], win: Window) -> tuple[int, int, int, int]:
    """Image box (x0, y0, x1, y1) of an outer contour (window coordinates) plus one pixel, in the window."""
    x, y, w, h = cv2.boundingRect(outer)
    ox, oy = win.origin
    hh, ww = win.ids.shape
    return ox + max(x - 1, 0), oy + max(y - 1, 0), ox + min(x + w + 1, ww), oy + min(y + h + 1, hh)


def describe_part(
    outer: NDArray[np.int32], win: Window, group: frozenset[int], frame: Frame
) -> list[Blob]:
    """The fruit blob of one outer contour (pixel coordinates of `win`) of the colour group `group` (band
    ids): none (gated), one, or one per fruit of a split cluster."""
    params = frame.params
    if cv2.contourArea(outer) + 0.5 * len(outer) < params.min_area_px:
        return []
    x0, y0, x1, y1 = _part_box(outer, win)
    part = win.sub(x0, y0, x1, y1)
    local = outer - np.array([x0 - win.origin[0], y0 - win.origin[1]], dtype=np.int32)
    filled = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    cv2.drawContours(filled, [local], -1, 1, thickness=cv2.FILLED)
    inside = filled.astype(bool)
    area = int(np.count_nonzero(filled))
    if area < params.min_area_px:
        return []
    stats = window_stats(inside, part, params.bands, group, frame.lut)
    if stats is None:
        return []
    stage, fractions, ripeness, mean_hue = stats
    hull_area = float(cv2.contourArea(cv2.convexHull(local)))
    solidity = float(area / hull_area) if hull_area > 0 else 0.0
    unripe = stage == UNRIPE
    may_split = params.split_clusters and (params.split_unripe or not unripe) and \
        could_be_cluster(local, area, solidity, params)
    if unripe and solidity < params.unripe_min_solidity and not may_split:
        return []  # the unripe solidity gate below, decided before any fit
    all_edges = crack_points(inside, (x0, y0))
    radius_px = float(np.sqrt(max(hull_area, area) / np.pi))
    tests = hull_edge_tests(all_edges, radius_px, params)
    edges = all_edges if tests is None else all_edges[tests[0] & ~tests[1]]
    n_selected = len(edges)
    if unripe and not may_split and n_selected < params.unripe_min_outline_fraction * len(all_edges):
        return []  # the unripe outline gate below, decided before the fit: foliage (straight hull edges)
    ell: Ellipse | None = None
    if not (unripe and solidity < params.unripe_min_solidity):  # else only a split can give a blob
        edges, ell = fit_trimmed(edges, params)
        if ell is None:  # too little clean arc: fall back to every edge point
            edges = all_edges
            ell = fit_ellipse(edges, params.min_fit_points)
    chords = all_edges if tests is None else all_edges[~(tests[0] & tests[1])]
    inner = occluding_edges(frame.rgb, (x0, y0, x1, y1), radius_px, inside, part, group, params) if may_split \
        else None
    if inner is not None and len(inner) >= _inner_arc_points(radius_px, params):
        chords = np.concatenate([chords, inner])  # a fruit in front of another of its colour: its edge
    else:
        inner = None
    if may_split and (inner is not None or suspicious_fit(ell, edges, n_selected, solidity, params)) and \
            thick(filled, params):
        hidden, hidden_origin, image_hw = None, None, None
        if params.split_hidden_other_groups:
            hidden, hidden_origin = _other_groups(frame, group, (x0, y0, x1, y1))
            image_hw = frame.shape_hw
        # With an occluding edge the fruit may overlap deeply: the edge, not the separation, tells them apart.
        sp = params if inner is None else replace(params, split_min_separation=params.split_min_separation_edge)
        circles = split_circles(chords, inside, (x0, y0), sp, hidden, image_hw, hidden_origin)
        if len(circles) > 1:
            return cluster_blobs(circles, all_edges, inside, part, group, frame)
        if len(circles) == 1 and params.split_single_outline:
            ell, edges = circles[0]  # one fruit, whose outline passed the fruit tests the ellipse fit failed
    if unripe:  # foliage-like green shapes; the cheap tests first
        if ell is None or len(edges) < params.unripe_min_outline_fraction * len(all_edges) or \
                solidity < params.unripe_min_solidity or ell.semi_major > params.unripe_max_axis_ratio * ell.semi_minor:
            return []
        rms = float(np.sqrt(np.mean(ellipse_inset_px(ell, edges) ** 2))) / np.sqrt(ell.semi_major * ell.semi_minor)
        if rms > params.unripe_max_fit_rms:
            return []
    contrast = edge_contrast(frame.rgb, edges)
    if unripe and contrast < params.unripe_min_edge_contrast:
        return []
    visibility = float(min(1.0, area / ell.area)) if ell is not None and ell.area > 0 else float("nan")
    return [_blob(filled, local, (x0, y0), stats, edges, len(all_edges), ell, visibility, solidity, contrast,
                  frame.shape_hw)]


def _blob(
    filled: NDArray[np.uint8],
    outer: NDArray[np.int32],
    origin: tuple[int, int],
    stats: tuple[int, NDArray[np.float64], float, float],
    edges: NDArray[np.float64],
    n_edge_total: int,
    ell: Ellipse | None,
    visibility: float,
    solidity: float,
    contrast: float,
    shape_hw: tuple[int, int],
    cluster_size: int = 1,
) -> Blob:
    height, width = shape_hw
    x0, y0 = origin
    stage, fractions, ripeness, mean_hue = stats
    mom = cv2.moments(filled, binaryImage=True)
    bx, by, bw, bh = cv2.boundingRect(outer)
    x, y = bx + x0, by + y0
    return Blob(
        label=0,  # set by segment() to the blob's index
        stage=stage,
        ripeness=ripeness,
        mean_hue=mean_hue,
        area_px=int(mom["m00"]),
        centroid_uv=(mom["m10"] / mom["m00"] + x0, mom["m01"] / mom["m00"] + y0),
        bbox=(x, y, bw, bh),
        contour=(outer.reshape(-1, 2) + np.array([x0, y0])).astype(np.int32),
        edge_uv=edges,
        n_edge_total=n_edge_total,
        ellipse=ell,
        visibility=visibility,
        solidity=solidity,
        edge_contrast=contrast,
        touches_border=bool(x == 0 or y == 0 or x + bw >= width or y + bh >= height),
        mask=filled.astype(bool),
        mask_origin=(x0, y0),
        stage_fractions=(float(fractions[0]), float(fractions[1]), float(fractions[2])),
        cluster_size=cluster_size,
    )


def occluding_edges(
    rgb: NDArray[np.uint8],
    box: tuple[int, int, int, int],
    radius_px: float,
    inside: NDArray[np.bool_],
    part: Window,
    group: frozenset[int],
    params: SegmentationParams,
) -> NDArray[np.float64] | None:
    """Pixel centres (M, 2) inside a blob where the grey level steps (3x3 Sobel magnitude above
    split_edge_step): within one fruit the shading is smooth, where a fruit hides another of its colour it
    is not (tests/unit/test_segmentation_fast.py). Only pixels at least two pixels inside the blob's own
    colour count (not the outline, nor the rim of a stem across it), in 8-connected pieces at least
    split_edge_min_extent blob radii long (not the rim of a highlight). None when off."""
    if params.split_edge_step <= 0:
        return None
    x0, y0, x1, y1 = box
    grey = cv2.cvtColor(np.ascontiguousarray(rgb[y0:y1, x0:x1]), cv2.COLOR_RGB2GRAY)
    mag = cv2.magnitude(cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3))
    member, _ = id_tables(params.bands, group)
    core = cv2.erode((member[part.ids] & inside).astype(np.uint8), _CORE_KERNEL)
    edge = ((mag > params.split_edge_step) & (core > 0)).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(edge, connectivity=8)
    # An occluding edge is an arc across the blob; the rim of a highlight is a small ring.
    extent = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
    arcs = np.nonzero(extent[1:] >= params.split_edge_min_extent * radius_px)[0] + 1
    if len(arcs) == 0:
        return np.zeros((0, 2))
    vv, uu = np.nonzero(np.isin(labels, arcs))
    return np.stack([uu + x0, vv + y0], axis=1).astype(float)


_CORE_KERNEL = np.ones((5, 5), dtype=np.uint8)


def _inner_arc_points(radius_px: float, params: SegmentationParams) -> float:
    """Occluding-edge pixels that make a blob a cluster candidate: the arc (split_min_arc_deg at
    split_min_density) of the smallest second fruit split_max_radius_ratio allows."""
    r = max(params.split_min_radius_px, radius_px / params.split_max_radius_ratio)
    return params.split_min_density * 8.0 * r * params.split_min_arc_deg / 360.0


def _other_groups(
    frame: Frame, group: frozenset[int], box: tuple[int, int, int, int]
) -> tuple[NDArray[np.bool_] | None, tuple[int, int] | None]:
    """Pixels of another colour group around a part's box (one box size each way): where a fruit of a
    cluster may run under another group's fruit (mask, origin); (None, None) without other groups."""
    if len(group) == len(frame.params.bands):
        return None, None
    x0, y0, x1, y1 = box
    h, w = frame.shape_hw
    mx, my = x1 - x0, y1 - y0
    win = frame.window(max(x0 - mx, 0), max(y0 - my, 0), min(x1 + mx, w), min(y1 + my, h))
    member, _ = id_tables(frame.params.bands, group)
    return (win.ids > 0) & ~member[win.ids], win.origin


def cluster_blobs(
    fruit: list[tuple[Ellipse, NDArray[np.float64]]],
    outline: NDArray[np.float64],
    inside: NDArray[np.bool_],
    part: Window,
    group: frozenset[int],
    frame: Frame,
) -> list[Blob]:
    """One Blob per fruit outline (in the given order): the blob pixels inside it (overlaps: see
    split_front_area_ratio)."""
    params = frame.params
    x0, y0 = part.origin
    vv, uu = np.nonzero(inside)
    pix = np.stack([uu + x0, vv + y0], axis=1).astype(float)
    order: list[int] = []
    for k in range(len(fruit)):  # in detection order, but behind any fruit clearly smaller than itself
        r = fruit[k][0].area
        pos = next((i for i, j in enumerate(order) if r > params.split_front_area_ratio * fruit[j][0].area), len(order))
        order.insert(pos, k)
    owner = np.full(len(pix), -1)
    for k in order:
        owner[(owner < 0) & (ellipse_inset_px(fruit[k][0], pix) >= -0.5)] = k
    out: list[Blob] = []
    for k, (ell, edges) in enumerate(fruit):
        sel = owner == k
        own = np.zeros_like(inside)
        own[vv[sel], uu[sel]] = True
        if int(sel.sum()) < params.min_area_px:
            continue
        stats = window_stats(own, part, params.bands, group, frame.lut)
        if stats is None:
            continue
        contrast = edge_contrast(frame.rgb, edges)
        if stats[0] == UNRIPE and contrast < params.unripe_min_edge_contrast:
            continue
        own_u8 = own.astype(np.uint8)
        contours, _ = cv2.findContours(own_u8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        outer = np.asarray(max(contours, key=cv2.contourArea), dtype=np.int32)
        hull_area = float(cv2.contourArea(cv2.convexHull(outer)))
        n_near = int(np.count_nonzero(ellipse_inset_px(ell, outline) >= -params.split_inlier_px))
        area = int(sel.sum())
        # The bounding box is the owned pixels' (a fruit may own pixels of several pieces).
        b = _blob(own_u8, outer, (x0, y0), stats, edges, max(n_near, len(edges)), ell,
                  float(min(1.0, area / ell.area)), float(area / hull_area) if hull_area > 0 else 0.0, contrast,
                  frame.shape_hw, cluster_size=len(fruit))
        bx, by, bw, bh = cv2.boundingRect(own_u8)
        h, w = frame.shape_hw
        out.append(_with_box(b, (bx + x0, by + y0, bw, bh), h, w))
    return out


def _with_box(b: Blob, box: tuple[int, int, int, int], height: int, width: int) -> Blob:
    x, y, bw, bh = box
    return replace(b, bbox=box, touches_border=bool(x == 0 or y == 0 or x + bw >= width or y + bh >= height))
