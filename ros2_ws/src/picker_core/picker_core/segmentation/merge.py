"""Fragment merging: one blob from the parts of a fruit that a thin occluder (stem) cut apart.

Two parts of one stage merge when their own fitted ellipses coincide (`mergeable`), or when their
outlines together fit one round, tight outline (`mergeable_by_fit`: a fragment's fit from a short arc can
be far off). A blob merged by the joint fit keeps its parts (Blob.parts) for a consumer that finds the other
view does not confirm the joint outline (stereo ranging).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.edges import edge_contrast
from picker_core.segmentation.fits import ellipse_inset_px, fit_trimmed, mean_radius
from picker_core.segmentation.model import Blob
from picker_core.segmentation.params import MergeParams, SegmentationParams


def mergeable(a: Blob, b: Blob, params: MergeParams) -> bool:
    """Unsplit parts of one stage whose fitted ellipses coincide (centre and radius within the limits)."""
    if a.stage != b.stage or a.ellipse is None or b.ellipse is None or a.cluster_size > 1 or b.cluster_size > 1:
        return False
    ra, rb = a.radius_px, b.radius_px
    r = max(ra, rb)
    d = float(np.hypot(a.ellipse.cx - b.ellipse.cx, a.ellipse.cy - b.ellipse.cy))
    return d < params.merge_centre_frac * r and abs(ra - rb) < params.merge_radius_frac * r


def mergeable_by_fit(a: Blob, b: Blob, params: SegmentationParams) -> bool:
    """Parts of one outline that their own fits do not reveal: near, and one round, tight joint fit."""
    if a.stage != b.stage or a.ellipse is None or b.ellipse is None or a.cluster_size > 1 or b.cluster_size > 1:
        return False
    (ax, ay, aw, ah), (bx, by, bw, bh) = a.bbox, b.bbox
    gap = max(bx - (ax + aw), ax - (bx + bw), by - (ay + ah), ay - (by + bh), 0)
    if gap > params.merge_gap_frac * max(a.radius_px, b.radius_px):
        return False
    points = np.concatenate([a.edge_uv, b.edge_uv])
    kept, ell = fit_trimmed(points, params)
    if ell is None or len(kept) < params.merge_fit_min_kept * len(points):
        return False
    if ell.semi_major > params.merge_fit_max_axis_ratio * ell.semi_minor:
        return False
    radius = mean_radius(ell)
    rms = float(np.sqrt(np.mean(ellipse_inset_px(ell, kept) ** 2)))
    return rms <= params.merge_fit_max_rms * radius


def merge_pair(a: Blob, b: Blob, rgb: NDArray[np.uint8], params: SegmentationParams) -> Blob | None:
    """One blob from two parts of the same outline (split by a thin occluder), refitted."""
    edges, ell = fit_trimmed(np.concatenate([a.edge_uv, b.edge_uv]), params)
    if ell is None:
        return None
    x0 = min(a.mask_origin[0], b.mask_origin[0])
    y0 = min(a.mask_origin[1], b.mask_origin[1])
    x1 = max(a.mask_origin[0] + a.mask.shape[1], b.mask_origin[0] + b.mask.shape[1])
    y1 = max(a.mask_origin[1] + a.mask.shape[0], b.mask_origin[1] + b.mask.shape[0])
    mask = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    for p in (a, b):
        ox, oy = p.mask_origin[0] - x0, p.mask_origin[1] - y0
        mask[oy : oy + p.mask.shape[0], ox : ox + p.mask.shape[1]] |= p.mask
    area = a.area_px + b.area_px
    wa, wb = a.area_px / area, b.area_px / area
    hue_vec = wa * np.exp(1j * np.deg2rad(2 * a.mean_hue)) + wb * np.exp(1j * np.deg2rad(2 * b.mean_hue))
    bx0, by0 = min(a.bbox[0], b.bbox[0]), min(a.bbox[1], b.bbox[1])
    bx1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2])
    by1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3])
    return Blob(
        label=min(a.label, b.label),
        stage=a.stage,
        ripeness=wa * a.ripeness + wb * b.ripeness,
        mean_hue=float(np.mod(np.rad2deg(np.angle(hue_vec)) / 2.0, 180.0)),
        area_px=area,
        centroid_uv=(
            wa * a.centroid_uv[0] + wb * b.centroid_uv[0],
            wa * a.centroid_uv[1] + wb * b.centroid_uv[1],
        ),
        bbox=(bx0, by0, bx1 - bx0, by1 - by0),
        contour=np.concatenate([a.contour, b.contour]),
        edge_uv=edges,
        n_edge_total=a.n_edge_total + b.n_edge_total,
        ellipse=ell,
        visibility=float(min(1.0, area / ell.area)),
        solidity=min(a.solidity, b.solidity),
        edge_contrast=edge_contrast(rgb, edges),
        touches_border=a.touches_border or b.touches_border,
        mask=mask,
        mask_origin=(x0, y0),
        stage_fractions=tuple(  # type: ignore[arg-type]
            float(wa * fa + wb * fb) for fa, fb in zip(a.stage_fractions, b.stage_fractions)
        ),
    )


def _pair_tables(blobs: list[Blob], params: MergeParams) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(mergeable, joint-fit candidate) for every pair i < j at once: the cheap tests of mergeable and of
    mergeable_by_fit (same stage, fitted, unsplit, and the centre/radius or the bounding-box gap limit)."""
    n = len(blobs)
    ok = np.array([b.ellipse is not None and b.cluster_size <= 1 for b in blobs])
    stage = np.array([b.stage for b in blobs])
    e = [b.ellipse for b in blobs]
    cx = np.array([x.cx if x is not None else 0.0 for x in e])
    cy = np.array([x.cy if x is not None else 0.0 for x in e])
    r = np.array([b.radius_px for b in blobs])
    box = np.array([b.bbox for b in blobs], dtype=float).reshape(n, 4)
    upper = np.triu(np.ones((n, n), dtype=bool), 1)
    base = upper & ok[:, None] & ok[None, :] & (stage[:, None] == stage[None, :])
    rmax = np.maximum(r[:, None], r[None, :])
    d = np.hypot(cx[:, None] - cx[None, :], cy[:, None] - cy[None, :])
    near = base & (d < params.merge_centre_frac * rmax)
    near &= np.abs(r[:, None] - r[None, :]) < params.merge_radius_frac * rmax
    x0, y0, x1, y1 = box[:, 0], box[:, 1], box[:, 0] + box[:, 2], box[:, 1] + box[:, 3]
    gap = np.maximum.reduce([x0[None, :] - x1[:, None], x0[:, None] - x1[None, :], y0[None, :] - y1[:, None],
                             y0[:, None] - y1[None, :], np.zeros((n, n))])
    joint = base & (gap <= params.merge_gap_frac * rmax)
    return near, joint


def merge_split_blobs(blobs: list[Blob], rgb: NDArray[np.uint8], params: SegmentationParams) -> list[Blob]:
    """Merge pairs of blobs that are parts of one fruit outline; at most len(blobs) merges. The first pair in
    (i, j) order that is mergeable, or else passes the joint fit, merges first (the pair tests of all pairs
    at once, the joint fit only where they pass: tests/unit/test_segmentation_fast.py)."""
    def firstmergeable(out: list[Blob]) -> tuple[int, int, bool] | None:
        """(i, j, merged by the joint fit) of the first mergeable pair, or None."""
        near, joint = _pair_tables(out, params)
        if not params.merge_by_fit:
            joint = np.zeros_like(joint)
        for i, j in zip(*np.nonzero(near | joint)):
            if near[i, j]:
                return int(i), int(j), False
            if mergeable_by_fit(out[i], out[j], params):
                return int(i), int(j), True
        return None

    out = list(blobs)
    for _ in range(len(blobs)):
        if len(out) < 2:
            break
        found = firstmergeable(out)
        if found is None:
            break
        i, j, by_fit = found
        a, b = out[i], out[j]
        merged = merge_pair(a, b, rgb, params)
        if merged is None:
            break
        if by_fit or a.parts or b.parts:
            merged = replace(merged, parts=(a.parts or (a,)) + (b.parts or (b,)))
        out[i] = merged
        del out[j]
    return out


def merge_split_blobs_reference(
    blobs: list[Blob], rgb: NDArray[np.uint8], params: SegmentationParams
) -> list[Blob]:
    """The reference of merge_split_blobs: every pair tested in turn (slower)."""
    def firstmergeable(out: list[Blob]) -> tuple[int, int, bool] | None:
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                if mergeable(out[i], out[j], params):
                    return i, j, False
                if params.merge_by_fit and mergeable_by_fit(out[i], out[j], params):
                    return i, j, True
        return None

    out = list(blobs)
    for _ in range(len(blobs)):
        found = firstmergeable(out)
        if found is None:
            break
        i, j, by_fit = found
        a, b = out[i], out[j]
        merged = merge_pair(a, b, rgb, params)
        if merged is None:
            break
        if by_fit or a.parts or b.parts:
            merged = replace(merged, parts=(a.parts or (a,)) + (b.parts or (b,)))
        out[i] = merged
        del out[j]
    return out
