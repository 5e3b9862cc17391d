"""Colour segmentation of fruit, shared by the stereo, fixed and hand cameras (Shi 2020 §3.3).

    seg = segment(image_rgb, SegmentationParams())      # -> Segmentation(blobs, fruit_mask, n_candidates)

Each Blob carries its stage (majority band), ripeness score (mean of a per-pixel hue score), area,
contour, the sub-pixel outline points kept for fitting, the ellipse fitted to them (its centre, not the
raw centroid, is the fruit centre) and the visibility (visible area / fitted ellipse area).

Modules, in pipeline order: model (Blob, stages, errors), params (one dataclass per stage), bands (hue
bands, ripeness score), pipeline (segment(): candidate regions), describe (one region -> blobs), edges
(outline points, occlusion), fits (ellipse and circle fits), split (clusters of overlapping fruit), merge
(fragments of one fruit), draw (annotated images). Images are RGB uint8 (H, W, 3); hue is OpenCV's
0..179 scale. No rclpy import.
"""

from picker_core.segmentation.bands import TOMATO_BANDS, HueBand, classify_bands
from picker_core.segmentation.draw import draw_blobs
from picker_core.segmentation.edges import crack_points, drop_chord_edges, edge_contrast, select_fruit_edges
from picker_core.segmentation.fits import ellipse_inset_px, fit_circle, fit_ellipse
from picker_core.segmentation.model import (
    RIPE,
    STAGE_NAMES,
    TURNING,
    UNRIPE,
    Blob,
    Segmentation,
    SegmentationError,
    SegmentationParamError,
)
from picker_core.segmentation.params import (
    PARAM_GROUPS,
    STAGE_GROUPS,
    ColourParams,
    DetectParams,
    EdgeParams,
    FitParams,
    HueBandLists,
    MergeParams,
    SegmentationParams,
    SplitParams,
    UnripeGateParams,
    from_groups,
)
from picker_core.segmentation.pipeline import segment
from picker_core.segmentation.split import split_circles
from picker_core.silhouette import Ellipse

__all__ = [
    "PARAM_GROUPS",
    "RIPE",
    "STAGE_GROUPS",
    "STAGE_NAMES",
    "TOMATO_BANDS",
    "TURNING",
    "UNRIPE",
    "Blob",
    "ColourParams",
    "DetectParams",
    "EdgeParams",
    "Ellipse",
    "FitParams",
    "HueBand",
    "HueBandLists",
    "MergeParams",
    "Segmentation",
    "SegmentationError",
    "SegmentationParamError",
    "SegmentationParams",
    "SplitParams",
    "UnripeGateParams",
    "classify_bands",
    "crack_points",
    "draw_blobs",
    "drop_chord_edges",
    "edge_contrast",
    "ellipse_inset_px",
    "fit_circle",
    "fit_ellipse",
    "from_groups",
    "segment",
    "select_fruit_edges",
    "split_circles",
]
