"""Colour classes of an image window: the band id and hue of every pixel, and the pixel statistics of a blob.

A window is classified once (one HSV conversion and a few LUT passes, bands.classify_bands) and every part
found in it reads its stage counts and hue histogram from there; with non-overlapping bands (checked by
SegmentationParams) a pixel's band id is the one band that matches it, as the per-band masks gave.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.bands import HueBand, circular_mean_hue, classify_bands
from picker_core.segmentation.model import u8


@dataclass(frozen=True)
class Window:
    """Band id (index + 1 into the bands, 0 for none) and OpenCV hue of the pixels of an image window."""

    origin: tuple[int, int]  # (u, v) of pixel [0, 0]
    ids: NDArray[np.uint8]
    hue: NDArray[np.uint8]

    def sub(self, x0: int, y0: int, x1: int, y1: int) -> Window:
        """The part of this window between image columns x0..x1-1 and rows y0..y1-1 (a view)."""
        ox, oy = self.origin
        return Window((x0, y0), self.ids[y0 - oy : y1 - oy, x0 - ox : x1 - ox],
                      self.hue[y0 - oy : y1 - oy, x0 - ox : x1 - ox])


def classify_window(
    rgb: NDArray[np.uint8], x0: int, y0: int, x1: int, y1: int, bands: tuple[HueBand, ...]
) -> Window:
    """Classify the pixels of rgb[y0:y1, x0:x1] (unfiltered)."""
    hsv = u8(cv2.cvtColor(np.ascontiguousarray(rgb[y0:y1, x0:x1]), cv2.COLOR_RGB2HSV))
    return Window((x0, y0), classify_bands(hsv, bands), np.ascontiguousarray(hsv[:, :, 0]))


@functools.lru_cache(maxsize=64)
def id_tables(bands: tuple[HueBand, ...], group: frozenset[int]) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """(in group per band id, stage per band id with -1 outside the group) for ids 0..255."""
    member = np.zeros(256, dtype=bool)
    stage = np.full(256, -1, dtype=np.int64)
    for i in group:
        member[i] = True
        stage[i] = bands[i - 1].stage
    return member, stage


def window_stats(
    inside: NDArray[np.bool_],
    win: Window,
    bands: tuple[HueBand, ...],
    group: frozenset[int],
    lut: NDArray[np.float64],
) -> tuple[int, NDArray[np.float64], float, float] | None:
    """(stage, stage fractions, ripeness, mean hue) of the pixels in `inside` (same shape as the window)
    whose band is in `group`; None when none is. Ties go to the less ripe stage."""
    member, stage_of = id_tables(bands, group)
    ids = win.ids[inside]
    per_id = np.bincount(ids, minlength=256)
    counts = np.zeros(3)
    for i in group:
        counts[stage_of[i]] += per_id[i]
    total = counts.sum()
    if total <= 0:
        return None
    hist = np.bincount(win.hue[inside][member[ids]], minlength=180)[:180].astype(float)
    return int(np.argmax(counts)), counts / total, float(hist @ lut / hist.sum()), circular_mean_hue(hist)
