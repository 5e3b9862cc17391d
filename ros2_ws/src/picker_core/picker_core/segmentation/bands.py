"""Colour classes: hue bands per ripeness stage, per-pixel band classification and the ripeness score.

A band is a hue interval (wrapping through 180 for red) with saturation and value limits; the first band
that matches a pixel gives its stage. The ripeness score of a pixel is 1 on the red side, falling linearly
through orange and yellow to 0 at green (SegmentationParams.red_hue_start/red_hue_end/green_hue).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.model import RIPE, STAGE_NAMES, TURNING, UNRIPE, SegmentationError, u8


@dataclass(frozen=True)
class HueBand:
    """Pixels with hue in [hue_lo, hue_hi] (wrapping through 180 if hue_lo > hue_hi), S and V in limits."""

    stage: int
    hue_lo: int
    hue_hi: int
    sat_min: int = 90
    val_min: int = 40
    sat_max: int = 255
    val_max: int = 255

    def __post_init__(self) -> None:
        if self.stage not in STAGE_NAMES:
            raise SegmentationError(f"band stage must be one of {sorted(STAGE_NAMES)}, got {self.stage}")
        for name in ("hue_lo", "hue_hi"):
            if not 0 <= getattr(self, name) <= 179:
                raise SegmentationError(f"band {name} must be in 0..179, got {getattr(self, name)}")
        if not (0 <= self.sat_min <= self.sat_max <= 255 and 0 <= self.val_min <= self.val_max <= 255):
            raise SegmentationError(f"band saturation/value limits are inconsistent: {self}")

    def hues(self) -> NDArray[np.int64]:
        """The OpenCV hues (0..179) this band covers."""
        if self.hue_lo <= self.hue_hi:
            return np.arange(self.hue_lo, self.hue_hi + 1)
        return np.concatenate([np.arange(self.hue_lo, 180), np.arange(0, self.hue_hi + 1)])

    def mask(self, hsv: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """255 where an HSV pixel is in the band, else 0."""
        lo_sv = (self.sat_min, self.val_min)
        hi_sv = (self.sat_max, self.val_max)
        if self.hue_lo <= self.hue_hi:
            return u8(cv2.inRange(hsv, (self.hue_lo, *lo_sv), (self.hue_hi, *hi_sv)))
        a = cv2.inRange(hsv, (self.hue_lo, *lo_sv), (179, *hi_sv))
        b = cv2.inRange(hsv, (0, *lo_sv), (self.hue_hi, *hi_sv))
        return u8(cv2.bitwise_or(a, b))


# Tomato defaults: ripe = Shi's 160-180 widened to 155 and wrapped to 3 (the simulator's turning colours
# start at OpenCV hue 7, so the near-0 ripe band stops short of it); turning = orange to yellow; unripe =
# green fruit (foliage shares its hue in the simulator: green blobs are segmented apart from red ones and
# must pass the shape, edge-contrast and outline gates of describe.py).
TOMATO_BANDS: tuple[HueBand, ...] = (
    HueBand(RIPE, 155, 3, sat_min=90, val_min=30),
    HueBand(TURNING, 4, 28, sat_min=100, val_min=40),
    HueBand(UNRIPE, 33, 56, sat_min=100, val_min=60),
)


@functools.lru_cache(maxsize=32)
def _band_tables(bands: tuple[HueBand, ...]) -> tuple[NDArray[np.uint8], ...]:
    """cv2.LUT tables: hue -> band index + 1 (0 = no band), and band index + 1 -> S/V limits."""
    hue_id = np.zeros(256, dtype=np.uint8)
    s_lo = np.full(256, 255, dtype=np.uint8)
    v_lo = np.full(256, 255, dtype=np.uint8)
    s_hi = np.zeros(256, dtype=np.uint8)
    v_hi = np.zeros(256, dtype=np.uint8)
    for i, b in enumerate(bands):
        hue_id[b.hues()] = i + 1
        s_lo[i + 1], v_lo[i + 1], s_hi[i + 1], v_hi[i + 1] = b.sat_min, b.val_min, b.sat_max, b.val_max
    return hue_id, s_lo, v_lo, s_hi, v_hi


def classify_bands(hsv: NDArray[np.uint8], bands: tuple[HueBand, ...]) -> NDArray[np.uint8]:
    """Per pixel: index + 1 of its band, 0 for none (LUT passes instead of one inRange per band)."""
    hue_id, s_lo, v_lo, s_hi, v_hi = _band_tables(bands)
    h, s, v = cv2.split(hsv)
    bid = u8(cv2.LUT(h, hue_id))
    ok = cv2.compare(s, cv2.LUT(bid, s_lo), cv2.CMP_GE)
    cv2.bitwise_and(ok, cv2.compare(v, cv2.LUT(bid, v_lo), cv2.CMP_GE), dst=ok)
    if any(b.sat_max < 255 or b.val_max < 255 for b in bands):
        cv2.bitwise_and(ok, cv2.compare(s, cv2.LUT(bid, s_hi), cv2.CMP_LE), dst=ok)
        cv2.bitwise_and(ok, cv2.compare(v, cv2.LUT(bid, v_hi), cv2.CMP_LE), dst=ok)
    return u8(cv2.bitwise_and(bid, ok))


@functools.lru_cache(maxsize=32)
def member_lut(ids: frozenset[int]) -> NDArray[np.uint8]:
    """cv2.LUT table: 255 for the band ids (index + 1) in `ids`, 0 for every other value."""
    lut = np.zeros(256, dtype=np.uint8)
    lut[list(ids)] = 255
    return lut


@functools.lru_cache(maxsize=32)
def score_table(red_hue_start: float, red_hue_end: float, green_hue: float) -> NDArray[np.float64]:
    """Ripeness score per OpenCV hue (180 entries): 1 from red_hue_start through 180 to red_hue_end, falling
    linearly to 0 at green_hue and beyond."""
    h = np.arange(180, dtype=float)
    ramp = 1.0 - (h - red_hue_end) / (green_hue - red_hue_end)
    return np.where(h >= red_hue_start, 1.0, np.clip(ramp, 0.0, 1.0))


_HUE_ANGLE = np.arange(180) * (np.pi / 90.0)


def circular_mean_hue(hist: NDArray[np.float64]) -> float:
    """Circular mean (OpenCV hue units, 0..180) of a 180-bin hue histogram."""
    m = float(np.arctan2(hist @ np.sin(_HUE_ANGLE), hist @ np.cos(_HUE_ANGLE)))
    return float(np.mod(m * 90.0 / np.pi, 180.0))
