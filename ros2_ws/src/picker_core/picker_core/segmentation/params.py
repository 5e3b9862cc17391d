"""Segmentation parameters, one dataclass per stage, each field defined once with its ROS metadata.

Units: pixels, OpenCV hue 0..179, saturation/value 0..255; fractions are of a fruit radius unless said.
`SegmentationParams` is all stages in one flat dataclass (the stages are its bases), so a field keeps one
name in Python, in parameter files and on the nodes. The colour bands are a tuple of HueBand in Python
and five parallel lists as ROS parameters (`HueBandLists`); a node declares `PARAM_GROUPS` and builds
the whole with `from_groups` (picker_perception.perception_common.declare_segmentation).
The thresholds a node may change at run time are `dynamic`: blob size and count, the ripeness hues, the
unripe gates and the bands' saturation/value floors (each checked within its own group, and none can make
the whole inconsistent); kernels, scales, splitting and the bands' hues are read once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from picker_core.params import param
from picker_core.segmentation.bands import TOMATO_BANDS, HueBand
from picker_core.segmentation.model import SegmentationError, SegmentationParamError


def _fail(name: str, message: str) -> SegmentationParamError:
    return SegmentationParamError(f"parameter '{name}': {message}")


@dataclass(frozen=True)
class DetectParams:
    """Candidate regions: filtering, morphology and the size limits of a connected component."""

    median_ksize: int = field(default=3, metadata=param(
        "median filter kernel (px, odd; 1 = off; 5 costs about 8x more than 3)", range=(1, 9)))
    open_px: int = field(default=3, metadata=param(
        "opening kernel that removes specks (px; 1 = off)", range=(1, 15)))
    close_px: int = field(default=5, metadata=param(
        "closing kernel that fills highlights and thin gaps (px; 1 = off)", range=(1, 21)))
    min_area_px: int = field(default=60, metadata=param("smallest blob (px)", range=(5, 100000), dynamic=True))
    max_blobs: int = field(default=64, metadata=param(
        "largest blobs kept per image (largest first)", range=(1, 512), dynamic=True))
    detect_scale: int = field(default=2, metadata=param(
        "blobs are found on the image downsampled by this factor, then described at full resolution from "
        "the unfiltered pixels of their region (> 1 needs raw_edge_margin_px > 0; 1 = full resolution)",
        range=(1, 8)))

    def __post_init__(self) -> None:
        if self.median_ksize < 1 or self.median_ksize % 2 == 0:
            raise _fail("median_ksize", f"must be odd and >= 1, got {self.median_ksize}")
        if self.min_area_px < 5:
            raise _fail("min_area_px", f"must be >= 5, got {self.min_area_px}")
        if self.max_blobs < 1:
            raise _fail("max_blobs", f"must be >= 1, got {self.max_blobs}")
        if self.detect_scale < 1:
            raise _fail("detect_scale", f"must be >= 1, got {self.detect_scale}")


@dataclass(frozen=True)
class ColourParams:
    """Colour grouping and the per-pixel ripeness score (the bands themselves: SegmentationParams.bands)."""

    # Score 1 on the red side (hue >= red_hue_start or <= red_hue_end, wrapping through 180), falling
    # linearly through orange and yellow to 0 at green_hue and beyond.
    red_hue_start: float = field(default=155.0, metadata=param(
        "ripeness score 1 from this hue up through 180 (OpenCV hue)", range=(0.0, 180.0), dynamic=True))
    red_hue_end: float = field(default=3.0, metadata=param(
        "... and up to this hue past 0 (OpenCV hue)", range=(0.0, 180.0), dynamic=True))
    green_hue: float = field(default=40.0, metadata=param(
        "ripeness score 0 from this hue on (OpenCV hue)", range=(0.0, 180.0), dynamic=True))
    separate_green: bool = field(default=True, metadata=param(
        "unripe (green) bands form their own blobs: a leaf that touches a red fruit does not join it"))

    def __post_init__(self) -> None:
        if not 0 <= self.red_hue_end < self.green_hue < self.red_hue_start <= 180:
            raise _fail("green_hue", "need 0 <= red_hue_end < green_hue < red_hue_start <= 180, got "
                        f"{self.red_hue_end}, {self.green_hue}, {self.red_hue_start}")


@dataclass(frozen=True)
class EdgeParams:
    """Outline points kept for fitting (occlusion handling: edges.py)."""

    hull_tol_px: float = field(default=1.0, metadata=param(
        "edge points farther than this inside the convex hull are occlusion edges (px)", range=(0.0, 10.0)))
    # A hull edge of length L over a circle of radius r has sagitta L^2 / (8 r). On a digitised outline the
    # hull edges stay within about a pixel of the arc they span; longer edges are chords or bridges over a
    # dent (occlusion): hull edges longer than sqrt(8 r chord_sagitta_px) lose their points.
    chord_sagitta_px: float = field(default=1.5, metadata=param(
        "hull edges longer than sqrt(8 r chord_sagitta_px) are chords over an occlusion (px)",
        range=(0.0, 20.0)))
    chord_min_px: float = field(default=6.0, metadata=param(
        "that chord length is never shorter than this (px)", range=(0.0, 100.0)))
    raw_edge_margin_px: int = field(default=2, metadata=param(
        "> 0: outlines come from the unfiltered pixels within this many px of the filtered blob; "
        "0: from the filtered blob", range=(0, 10)))


@dataclass(frozen=True)
class FitParams:
    """Ellipse fits to the kept outline and their trimming (fits.py)."""

    min_fit_points: int = field(default=12, metadata=param(
        "fewest outline points an ellipse or circle is fitted to", range=(5, 10000)))
    # After the hull test, edge points more than trim_px inside the fitted ellipse (what remains of an
    # occluder's edge) are dropped and the ellipse refitted, at most trim_iterations times.
    trim_px: float = field(default=1.0, metadata=param(
        "outline points this far inside the fitted ellipse are dropped and the ellipse refitted (px)",
        range=(0.0, 20.0)))
    trim_outside_px: float = field(default=2.0, metadata=param(
        "... and points this far outside it: a stem or a leaf tip on the outline (px)", range=(0.0, 20.0)))
    trim_iterations: int = field(default=3, metadata=param("most trim-and-refit rounds", range=(0, 20)))


@dataclass(frozen=True)
class UnripeGateParams:
    """Shape and edge gates of the unripe (green) stage, the one closest to foliage (describe.py)."""

    unripe_min_solidity: float = field(default=0.85, metadata=param(
        "least area / convex hull area of an unripe blob", range=(0.0, 1.0), dynamic=True))
    unripe_max_axis_ratio: float = field(default=1.6, metadata=param(
        "largest major / minor axis of an unripe blob's ellipse", range=(1.0, 10.0), dynamic=True))
    unripe_max_fit_rms: float = field(default=0.06, metadata=param(
        "largest RMS distance of the kept edge points to the ellipse / its radius", range=(0.0, 1.0), dynamic=True))
    # A fruit's outline is a sharp colour edge; a highlight on a leaf fades out.
    unripe_min_edge_contrast: float = field(default=30.0, metadata=param(
        "least mean RGB L1 difference across the kept edge points (0..765)", range=(0.0, 765.0), dynamic=True))
    unripe_min_outline_fraction: float = field(default=0.3, metadata=param(
        "least fraction of the outline that is fruit-like arc (kept edge points / all edge points)",
        range=(0.0, 1.0), dynamic=True))


@dataclass(frozen=True)
class MergeParams:
    """Joining the parts of one fruit that a thin occluder (stem) cut into several blobs (merge.py)."""

    # Parts of one stage whose fitted ellipses coincide: centres closer than merge_centre_frac x the larger
    # radius and radii within merge_radius_frac of it.
    merge_centre_frac: float = field(default=0.35, metadata=param(
        "parts merge when their centres are closer than this x the larger radius", range=(0.0, 2.0)))
    merge_radius_frac: float = field(default=0.3, metadata=param(
        "... and their radii differ by less than this x the larger radius", range=(0.0, 2.0)))
    # Or whose outlines together fit one round outline: a fragment's own fit from a short arc can be far
    # off. Parts at most merge_gap_frac x the larger radius apart (bounding boxes), at least
    # merge_fit_min_kept of their edge points on the joint fit, which must be round and tight
    # (tests/unit/test_segmentation_clusters.py).
    merge_by_fit: bool = field(default=True, metadata=param(
        "also merge parts whose outlines together fit one round outline"))
    merge_gap_frac: float = field(default=0.6, metadata=param(
        "joint fit: largest bounding-box gap between the parts / the larger radius", range=(0.0, 2.0)))
    merge_fit_min_kept: float = field(default=0.6, metadata=param(
        "joint fit: least fraction of the parts' edge points kept by the fit", range=(0.0, 1.0)))
    merge_fit_max_axis_ratio: float = field(default=1.3, metadata=param(
        "joint fit: largest major / minor axis", range=(1.0, 5.0)))
    merge_fit_max_rms: float = field(default=0.05, metadata=param(
        "joint fit: largest RMS distance of the kept points / radius", range=(0.0, 1.0)))

    def __post_init__(self) -> None:
        checks = (
            ("merge_gap_frac", 0.0 <= self.merge_gap_frac <= 2.0, "in [0, 2]"),
            ("merge_fit_min_kept", 0.0 < self.merge_fit_min_kept <= 1.0, "in (0, 1]"),
            ("merge_fit_max_axis_ratio", self.merge_fit_max_axis_ratio >= 1.0, ">= 1"),
            ("merge_fit_max_rms", self.merge_fit_max_rms > 0.0, "> 0"),
        )
        for name, ok, need in checks:
            if not ok:
                raise _fail(name, f"must be {need}, got {getattr(self, name)}")


@dataclass(frozen=True)
class SplitParams:
    """Cluster splitting: a blob whose one-ellipse fit is implausible for one fruit is tested for
    overlapping fruit by RANSAC circle fits on its outline (split.py)."""

    split_clusters: bool = field(default=True, metadata=param("split blobs of overlapping fruit"))
    split_unripe: bool = field(default=True, metadata=param(
        "... of the unripe (green) stage too (false: a cluster of green fruit is one blob, gated as one)"))
    # When one ellipse is implausible (any of these): the blob is tested for several fruit.
    split_min_axis_ratio: float = field(default=1.25, metadata=param(
        "a blob's ellipse more elongated than this (major / minor) is tested", range=(1.0, 5.0)))
    split_min_fit_rms: float = field(default=0.05, metadata=param(
        "... or its fit RMS / radius is above this", range=(0.0, 1.0)))
    split_max_solidity: float = field(default=0.9, metadata=param(
        "... or its solidity is below this", range=(0.0, 1.0)))
    split_min_kept_frac: float = field(default=0.94, metadata=param(
        "... or the ellipse trimming kept less than this of the hull outline", range=(0.0, 1.0)))
    # A chain of split_max_fruit (4) equal discs fills 1/4 of its enclosing circle, two touching discs 1/2
    # and are 0.88 solid: stem and leaf networks of the green group are far less (tests/unit/
    # test_segmentation_fast.py, the clusters of the benchmark views).
    split_min_solidity: float = field(default=0.5, metadata=param(
        "blobs less solid than this (area / convex hull area) are never tested", range=(0.0, 1.0)))
    split_min_fill: float = field(default=0.2, metadata=param(
        "... nor blobs that fill less than this of their enclosing circle", range=(0.0, 1.0)))
    split_max_fruit: int = field(default=4, metadata=param("most fruit found in one blob", range=(1, 16)))
    # A step of 15 levels across the edge gives 60; the smooth shading of one fruit stays far below.
    split_edge_step: float = field(default=60.0, metadata=param(
        "grey-level gradient (3x3 Sobel magnitude) inside a blob that marks where one fruit "
        "hides another of its colour: those pixels join its outline for cluster splitting (0 = off)",
        range=(0.0, 2000.0)))
    split_samples: int = field(default=128, metadata=param(
        "RANSAC point triples per fruit (seeded: results are reproducible)", range=(1, 100000)))
    split_seed: int = field(default=0, metadata=param("RANSAC seed", range=(0, 2**31 - 1)))
    split_inlier_px: float = field(default=1.5, metadata=param(
        "outline points this close to a circle are its inliers (px)", range=(0.01, 20.0)))
    split_hypothesis_frac: float = field(default=0.08, metadata=param(
        "hypotheses score points within this x radius (slack for perspective)", range=(0.0, 1.0)))
    split_refine: int = field(default=4, metadata=param(
        "distinct best hypotheses refined and tested per fruit", range=(1, 64)))
    split_ellipse_arc_deg: float = field(default=250.0, metadata=param(
        "fruit outlines are refined to free ellipses on this much arc (deg)", range=(0.0, 360.0)))
    split_max_axis_ratio: float = field(default=1.3, metadata=param(
        "... that stay near-circular (largest major / minor)", range=(1.0, 5.0)))
    split_ellipse_gain: float = field(default=1.0, metadata=param(
        "... and have this factor more inliers than the circle", range=(0.0, 10.0)))
    split_min_arc_deg: float = field(default=100.0, metadata=param(
        "least outline arc of each fruit (10 degree bins with inliers, deg)", range=(0.0, 360.0)))
    split_min_density: float = field(default=0.6, metadata=param(
        "least inliers / crack points expected along the covered arc", range=(0.0, 2.0)))
    split_min_inside_first: float = field(default=0.85, metadata=param(
        "least fraction of the first fruit's disc inside the blob", range=(0.0, 1.0)))
    split_min_inside: float = field(default=0.45, metadata=param(
        "... of a further fruit's disc (another group's fruit or a leaf may hide it)", range=(0.0, 1.0)))
    split_min_own: float = field(default=0.1, metadata=param(
        "... and not inside an earlier fruit (not a second fit of the same one)", range=(0.0, 1.0)))
    split_min_cover: float = field(default=0.85, metadata=param(
        "the fruit found must cover this fraction of the blob's pixels", range=(0.0, 1.0)))
    split_min_separation: float = field(default=0.7, metadata=param(
        "least centre distance of two fruit / the larger radius", range=(0.0, 2.0)))
    split_edge_min_extent: float = field(default=0.6, metadata=param(
        "... in pieces at least this many blob radii long", range=(0.0, 4.0)))
    split_min_separation_edge: float = field(default=0.3, metadata=param(
        "... in a blob with an occluding edge inside it (split_edge_step)", range=(0.0, 2.0)))
    split_min_radius_px: float = field(default=6.0, metadata=param(
        "smallest fruit radius; thinner blobs (stems) never split (px)", range=(1.0, 1000.0)))
    # Without this the true outline of a fruit partly behind a green one is rejected and RANSAC splits it
    # into smaller circles.
    split_hidden_other_groups: bool = field(default=True, metadata=param(
        "cluster splitting: a fruit's disc may lie under another colour group or off the image"))
    # A fruit half hidden is larger than a disc of the blob's visible area (the bound at 0).
    split_max_radius_frac: float = field(default=1.05, metadata=param(
        "cluster splitting: largest fruit radius / the blob's enclosing-circle radius (0 = the "
        "visible-area bound)", range=(0.0, 3.0)))
    # On for the fixed camera, whose depth comes from the outline's size (tests/unit/
    # test_segmentation_rendered_occlusion.py); off for the stereo pair, which ranges fewer fruit with it.
    split_single_outline: bool = field(default=False, metadata=param(
        "cluster splitting: a blob in which one fruit is found takes that fruit's outline"))
    split_max_radius_ratio: float = field(default=1.8, metadata=param(
        "radius of every further fruit within this factor of the first's", range=(1.0, 10.0)))
    # Where fruit outlines overlap the pixels go to the first found (the least occluded), unless a later one
    # is larger by this area factor (then it is taken to be nearer: fruit of one size).
    split_front_area_ratio: float = field(default=1.1, metadata=param(
        "overlapping pixels go to a later fruit larger than the first by this area factor",
        range=(1.0, 10.0)))

    def __post_init__(self) -> None:
        if not 0.0 <= self.split_max_radius_frac <= 3.0:
            raise _fail("split_max_radius_frac", f"must be in [0, 3], got {self.split_max_radius_frac}")
        for name, least in (("split_max_fruit", 1), ("split_samples", 1), ("split_max_radius_ratio", 1.0)):
            if getattr(self, name) < least:
                raise _fail(name, f"must be >= {least}, got {getattr(self, name)}")


@dataclass(frozen=True)
class HueBandLists:
    """The colour bands as ROS parameters: parallel lists, entry i of each describes band i; first match
    wins. Saturation and value have no upper limit here (HueBand's 255)."""

    band_stages: tuple[int, ...] = field(
        default_factory=lambda: tuple(b.stage for b in TOMATO_BANDS),
        metadata=param("stage of each colour band (0 unripe, 1 turning, 2 ripe)", range=(0, 2)))
    band_hue_lo: tuple[int, ...] = field(
        default_factory=lambda: tuple(b.hue_lo for b in TOMATO_BANDS),
        metadata=param("lowest hue of each band (OpenCV 0..179)", range=(0, 179)))
    band_hue_hi: tuple[int, ...] = field(
        default_factory=lambda: tuple(b.hue_hi for b in TOMATO_BANDS),
        metadata=param("highest hue of each band (wraps if < band_hue_lo)", range=(0, 179)))
    band_sat_min: tuple[int, ...] = field(
        default_factory=lambda: tuple(b.sat_min for b in TOMATO_BANDS),
        metadata=param("least saturation of each band (0..255)", range=(0, 255), dynamic=True))
    band_val_min: tuple[int, ...] = field(
        default_factory=lambda: tuple(b.val_min for b in TOMATO_BANDS),
        metadata=param("least value (brightness) of each band (0..255)", range=(0, 255), dynamic=True))

    def __post_init__(self) -> None:
        n = len(self.band_stages)
        for f in dataclasses.fields(self):
            values = getattr(self, f.name)
            if len(values) != n or n == 0:
                raise _fail(f.name, f"{len(values)} entries, band_stages has {n} (need >= 1)")

    def bands(self) -> tuple[HueBand, ...]:
        """The HueBand of each entry; SegmentationParamError naming the list of a bad entry."""
        out = []
        for i, (s, lo, hi, sm, vm) in enumerate(zip(self.band_stages, self.band_hue_lo, self.band_hue_hi,
                                                     self.band_sat_min, self.band_val_min)):
            try:
                out.append(HueBand(int(s), int(lo), int(hi), sat_min=int(sm), val_min=int(vm)))
            except SegmentationError as exc:
                name = "band_stages" if "stage" in str(exc) else "band_hue_lo" if "hue" in str(exc) else \
                    "band_sat_min"
                raise _fail(name, f"band {i}: {exc}") from exc
        return tuple(out)


# The stage groups in pipeline order; SegmentationParams is their union plus `bands`.
STAGE_GROUPS: tuple[type, ...] = (
    DetectParams, ColourParams, EdgeParams, FitParams, UnripeGateParams, MergeParams, SplitParams,
)
# What a node declares: every group, the bands as HueBandLists.
PARAM_GROUPS: tuple[type, ...] = (HueBandLists, *STAGE_GROUPS)


# Bases in reverse pipeline order: a dataclass lists its bases' fields from the last base to the first.
@dataclass(frozen=True)
class SegmentationParams(
    SplitParams, MergeParams, UnripeGateParams, FitParams, EdgeParams, ColourParams, DetectParams
):
    """All segmentation parameters (see the stage groups for each field's meaning)."""

    bands: tuple[HueBand, ...] = field(default=TOMATO_BANDS, metadata=param(
        "colour bands, first match wins (as ROS parameters: HueBandLists)"))

    def __post_init__(self) -> None:
        for group in STAGE_GROUPS:
            check = getattr(group, "__post_init__", None)
            if check is not None:
                check(self)
        if not self.bands:
            raise _fail("band_stages", "at least one hue band is required")
        if len(self.bands) > 250:
            raise _fail("band_stages", f"at most 250 hue bands, got {len(self.bands)}")
        seen = np.zeros(180, dtype=int)
        for b in self.bands:
            seen[b.hues()] += 1
        if np.any(seen > 1):
            raise _fail("band_hue_lo", f"hue bands overlap at OpenCV hues {np.nonzero(seen > 1)[0].tolist()}")
        if self.detect_scale > 1 and self.raw_edge_margin_px <= 0:
            raise _fail("detect_scale", f"detect_scale > 1 needs raw_edge_margin_px > 0, got {self.detect_scale} "
                        f"with raw_edge_margin_px {self.raw_edge_margin_px}")


def from_groups(groups: Iterable[Any]) -> SegmentationParams:
    """SegmentationParams from instances of PARAM_GROUPS (as a node declared them); every field of
    SegmentationParams that no group gives keeps its default."""
    values: dict[str, Any] = {}
    for g in groups:
        if isinstance(g, HueBandLists):
            values["bands"] = g.bands()
        else:
            values.update({f.name: getattr(g, f.name) for f in dataclasses.fields(g)})
    return SegmentationParams(**values)

