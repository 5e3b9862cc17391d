"""Shared pieces of the perception nodes: segmentation parameters as ROS parameters, message building.

The colour bands are flat parallel lists (one entry per band) so that they fit ROS parameter types:
band_stages[i], band_hue_lo[i], band_hue_hi[i], band_sat_min[i], band_val_min[i].
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from picker_common.params import ParameterError, param
from picker_core.segmentation import HueBand, SegmentationError, SegmentationParams
from picker_interfaces.msg import Fruit, FruitArray
from std_msgs.msg import Header


@dataclass(frozen=True)
class SegmentationNodeParams:
    median_ksize: int = field(
        default=3, metadata=param("median filter kernel (px, odd; 1 = off)", range=(1, 9))
    )
    open_px: int = field(default=3, metadata=param("opening kernel (px; 1 = off)", range=(1, 15)))
    close_px: int = field(default=5, metadata=param("closing kernel (px; 1 = off)", range=(1, 21)))
    min_area_px: int = field(default=60, metadata=param("smallest blob (px)", range=(5, 100000)))
    max_blobs: int = field(default=64, metadata=param("largest blobs kept per image", range=(1, 512)))
    band_stages: list[int] = field(
        default_factory=lambda: [2, 1, 0],
        metadata=param("stage of each colour band (0 unripe, 1 turning, 2 ripe)"),
    )
    band_hue_lo: list[int] = field(
        default_factory=lambda: [155, 4, 33], metadata=param("lowest hue of each band (OpenCV 0..179)")
    )
    band_hue_hi: list[int] = field(
        default_factory=lambda: [3, 28, 56],
        metadata=param("highest hue of each band (wraps if < band_hue_lo)"),
    )
    band_sat_min: list[int] = field(
        default_factory=lambda: [90, 100, 100], metadata=param("least saturation of each band (0..255)")
    )
    band_val_min: list[int] = field(
        default_factory=lambda: [30, 40, 60], metadata=param("least value (brightness) of each band (0..255)")
    )
    split_hidden_other_groups: bool = field(
        default=True,
        metadata=param("cluster splitting: a fruit's disc may lie under another colour group or off the image"),
    )
    split_single_outline: bool = field(
        default=False,
        metadata=param("cluster splitting: a blob in which one fruit is found takes that fruit's outline"),
    )
    split_max_radius_frac: float = field(
        default=1.05,
        metadata=param(
            "cluster splitting: largest fruit radius / the blob's enclosing-circle radius (0 = the old "
            "visible-area bound)",
            range=(0.0, 3.0),
        ),
    )


def segmentation_params(cfg: SegmentationNodeParams) -> SegmentationParams:
    """Build the core parameters; inconsistent band lists raise ParameterError naming the parameter."""
    lists = {
        "band_stages": cfg.band_stages,
        "band_hue_lo": cfg.band_hue_lo,
        "band_hue_hi": cfg.band_hue_hi,
        "band_sat_min": cfg.band_sat_min,
        "band_val_min": cfg.band_val_min,
    }
    n = len(cfg.band_stages)
    for name, values in lists.items():
        if len(values) != n or n == 0:
            raise ParameterError(
                f"parameter '{name}': {len(values)} entries, band_stages has {n} (need >= 1)"
            )
    try:
        bands = tuple(
            HueBand(int(s), int(lo), int(hi), sat_min=int(sm), val_min=int(vm))
            for s, lo, hi, sm, vm in zip(
                cfg.band_stages, cfg.band_hue_lo, cfg.band_hue_hi, cfg.band_sat_min, cfg.band_val_min
            )
        )
        if cfg.median_ksize % 2 == 0:
            raise SegmentationError(f"median_ksize must be odd, got {cfg.median_ksize}")
        return SegmentationParams(
            median_ksize=cfg.median_ksize,
            bands=bands,
            open_px=cfg.open_px,
            close_px=cfg.close_px,
            min_area_px=cfg.min_area_px,
            max_blobs=cfg.max_blobs,
            split_hidden_other_groups=cfg.split_hidden_other_groups,
            split_max_radius_frac=cfg.split_max_radius_frac,
            split_single_outline=cfg.split_single_outline,
        )
    except SegmentationError as exc:
        name = "median_ksize" if "median" in str(exc) else "band_*"
        raise ParameterError(f"parameter '{name}': {exc}") from exc


def resolve_config_path(path: str) -> Path:
    """Absolute paths as given; relative ones against $PICKER_ROOT/config, then the working directory."""
    p = Path(path)
    if p.is_absolute():
        return p
    root = os.environ.get("PICKER_ROOT")
    if root and (Path(root) / "config" / p).is_file():
        return Path(root) / "config" / p
    return Path.cwd() / p


def fruit_array(
    header: Header,
    source: str,
    positions: Sequence[np.ndarray],
    diameters: Sequence[float],
    stages: Sequence[int],
    ripeness: Sequence[float],
    confidence: Sequence[float],
) -> FruitArray:
    """A FruitArray with ids `<source>_<k>` (k in the order given; no tracking across frames)."""
    msg = FruitArray(header=header)
    for k, (p, d, s, r, c) in enumerate(zip(positions, diameters, stages, ripeness, confidence)):
        f = Fruit()
        f.id = f"{source}_{k}"
        f.position.x, f.position.y, f.position.z = (float(v) for v in p)
        f.diameter = float(d)
        f.stage = int(s)
        f.ripeness = float(np.clip(r, 0.0, 1.0))
        f.confidence = float(np.clip(c, 0.0, 1.0))
        f.source = source
        f.state = Fruit.STATE_UNKNOWN
        msg.fruits.append(f)
    return msg
