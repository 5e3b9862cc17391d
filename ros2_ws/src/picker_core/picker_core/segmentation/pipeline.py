"""The segment() entry point: image -> candidate regions -> described, merged fruit blobs (Shi 2020 §3.3).

Pipeline: (optional downsampling) -> median filter -> HSV -> hue bands per ripeness stage (bands.py) ->
per colour group: morphology -> outer contours with a minimum area -> per region, at full resolution
from the unfiltered pixels: parts (describe.py: stage, ripeness, outline, ellipse fit, gates, cluster
splitting) -> fragment merging (merge.py). Images are RGB uint8 (H, W, 3).

`want`, if given, says which image boxes (x, y, w, h) of which stages (the stages of the box's colour group)
are worth describing: regions and parts it refuses are skipped before any per-pixel work (the stereo
pair's second view: only where a first-view blob can match, picker_core.stereo.ranging).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.bands import classify_bands, member_lut, score_table
from picker_core.segmentation.describe import Frame, describe_part
from picker_core.segmentation.merge import merge_split_blobs
from picker_core.segmentation.model import UNRIPE, Blob, Segmentation, SegmentationError, u8
from picker_core.segmentation.params import SegmentationParams
from picker_core.segmentation.roi import Window, classify_window

BoxFilter = Callable[[tuple[int, int, int, int], frozenset[int]], bool]


def _kernel(size: int) -> NDArray[np.uint8]:
    """Elliptic structuring element of size x size px."""
    return u8(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))


def segment(image_rgb: NDArray[np.uint8], params: SegmentationParams, want: BoxFilter | None = None) -> Segmentation:
    """Find fruit blobs in an RGB image. Deterministic: ordered by decreasing area, then position."""
    img = np.asarray(image_rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise SegmentationError(f"expected an (H, W, 3) uint8 RGB image, got shape {img.shape} {img.dtype}")
    height, width = img.shape[:2]
    sc = params.detect_scale
    small = (
        img if sc == 1 else u8(cv2.resize(img, (width // sc, height // sc), interpolation=cv2.INTER_NEAREST))
    )
    med = u8(cv2.medianBlur(small, params.median_ksize)) if params.median_ksize > 1 else small
    hsv = u8(cv2.cvtColor(med, cv2.COLOR_RGB2HSV))
    bid = classify_bands(hsv, params.bands)
    green = [i for i, b in enumerate(params.bands) if b.stage == UNRIPE]
    other = [i for i, b in enumerate(params.bands) if b.stage != UNRIPE]
    groups = [frozenset(i + 1 for i in g) for g in ((other, green) if params.separate_green else (other + green,)) if g]
    raw = params.raw_edge_margin_px > 0
    if raw:
        # Classification is per pixel: the whole image once (on the first request) gives every window the
        # classes a conversion of its own pixels would, without converting overlapping windows again.
        whole: list[Window] = []

        def window(x0: int, y0: int, x1: int, y1: int) -> Window:
            if not whole:
                whole.append(classify_window(img, 0, 0, width, height, params.bands))
            return whole[0].sub(x0, y0, x1, y1)
    else:  # detect_scale 1 (checked by SegmentationParams): the filtered classes are full resolution
        filtered = Window((0, 0), bid, np.ascontiguousarray(hsv[:, :, 0]))

        def window(x0: int, y0: int, x1: int, y1: int) -> Window:
            return filtered.sub(x0, y0, x1, y1)
    frame = Frame(img, params, score_table(params.red_hue_start, params.red_hue_end, params.green_hue), window)
    fruit = np.zeros(hsv.shape[:2], dtype=np.uint8)
    cand: list[tuple[float, int, int, int, NDArray[np.int32]]] = []
    n_contours = 0
    for gi, group in enumerate(groups):
        mask = u8(cv2.LUT(bid, member_lut(group)))
        if params.open_px > 1:
            mask = u8(cv2.morphologyEx(mask, cv2.MORPH_OPEN, _kernel(params.open_px)))
        if params.close_px > 1:
            mask = u8(cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _kernel(params.close_px)))
        cv2.bitwise_or(fruit, mask, dst=fruit)
        # Outer contours = 8-connected components with their holes filled (cheaper than labelling).
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        n_contours += len(contours)
        for c in contours:
            area = cv2.contourArea(c)  # polygon through boundary pixel centres: below the pixel count
            if (area + 0.5 * len(c)) * sc * sc >= params.min_area_px:
                x, y, _, _ = cv2.boundingRect(c)
                cand.append((-area, y, x, gi, np.asarray(c, dtype=np.int32) * sc))
    cand.sort(key=lambda t: t[:4])
    blobs: list[Blob] = []
    seen: set[tuple[tuple[int, int], int, tuple[float, float]]] = set()
    for _, _, _, gi, contour in cand:
        if len(blobs) >= params.max_blobs:
            break
        for blob in _describe_region(contour, groups[gi], frame, want):
            key = (blob.bbox[:2], blob.area_px, blob.centroid_uv)
            # The same pixels found twice: neighbouring low-resolution regions share a full-resolution part.
            if len(blobs) < params.max_blobs and key not in seen:
                seen.add(key)
                blobs.append(blob)
    # Stable: only the fruit of split clusters move (they are smaller than the region they came from).
    blobs.sort(key=lambda b: -b.area_px)
    blobs = [replace(b, label=i) for i, b in enumerate(blobs)]
    blobs = merge_split_blobs(blobs, img, params)
    return Segmentation(blobs=tuple(blobs), fruit_mask=fruit, n_candidates=n_contours)


def _describe_region(
    contour: NDArray[np.int32], group: frozenset[int], frame: Frame, want: BoxFilter | None
) -> list[Blob]:
    """The blobs of one candidate region (a contour of the possibly downsampled mask, in full-resolution px):
    its window re-thresholded from the unfiltered pixels (raw_edge_margin_px > 0), then one describe_part per
    outer contour found there, largest first."""
    params = frame.params
    height, width = frame.shape_hw
    x, y, w, h = cv2.boundingRect(contour)
    stages = frozenset(params.bands[i - 1].stage for i in group)
    if want is not None and not want((x, y, w, h), stages):
        return []
    # A window larger than the bbox where the image allows, so that every visible edge has a crack.
    sc = params.detect_scale
    mg = 1 + params.raw_edge_margin_px + sc
    x0, y0 = max(x - mg, 0), max(y - mg, 0)
    x1, y1 = min(x + w + mg, width), min(y + h + mg, height)
    comp = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    cv2.drawContours(comp, [contour], -1, 1, thickness=cv2.FILLED, offset=(-x0, -y0))
    win = frame.window(x0, y0, x1, y1)
    if params.raw_edge_margin_px > 0:
        # The median filter and the opening round the corners where an occluder meets the outline; take
        # the outline from the unfiltered pixels near the filtered blob instead.
        near = u8(cv2.dilate(comp, _kernel(2 * (params.raw_edge_margin_px + sc) + 1)))
        shape = u8(cv2.LUT(win.ids, member_lut(group)))
        cv2.bitwise_and(shape, near, dst=shape)
    else:
        shape = comp
    contours, _ = cv2.findContours(shape, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out: list[Blob] = []
    # Several full-resolution parts (a stem splits what the low-resolution mask joined): one blob each.
    for outer in sorted(contours, key=cv2.contourArea, reverse=True):
        if want is not None:
            bx, by, bw, bh = cv2.boundingRect(outer)
            if not want((bx + x0, by + y0, bw, bh), stages):
                continue
        out.extend(describe_part(np.asarray(outer, dtype=np.int32), win, group, frame))
    return out
