"""Left<->right blob association: every plausible pair with its cost, and a one-to-one greedy matching.

A pair is plausible on the epipolar line within tolerance, with the disparity in range and alike radii
and hues; a fruit split from a cluster never pairs with the cluster left whole in the other view.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation import Blob
from picker_core.stereo.params import StereoMatchParams


def _hue_diff(a: float, b: float) -> float:
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


def _whole_cluster(b: Blob, params: StereoMatchParams) -> bool:
    """An unsplit blob elongated like several fruit side by side."""
    e = b.ellipse
    return b.cluster_size == 1 and e is not None and e.semi_major > params.cluster_max_axis_ratio * e.semi_minor


def match_candidates(
    left: Sequence[Blob], right: Sequence[Blob], params: StereoMatchParams
) -> list[tuple[float, int, int]]:
    """Every plausible (cost, left index, right index) pair, by increasing cost (ties by index): on the
    epipolar line within tolerance, disparity in range, radii and hues alike. A split fruit and a cluster
    left whole in the other view are never paired. All pairs are tested at once (match_candidates_reference
    one by one)."""
    if not left or not right:
        return []
    ul, vl, rl, hl, sl, wl = _columns(left, params)
    ur, vr, rr, hr, sr, wr = _columns(right, params)
    rmax = np.maximum(rl[:, None], rr[None, :])
    rmin = np.maximum(np.minimum(rl[:, None], rr[None, :]), 1e-9)
    tol = np.maximum(params.epipolar_tol_px, params.epipolar_tol_frac * rmax)
    dv = np.abs(vl[:, None] - vr[None, :])
    d = ul[:, None] - ur[None, :]
    ratio = rmax / rmin
    dh = np.abs(hl[:, None] - hr[None, :]) % 180.0
    dh = np.minimum(dh, 180.0 - dh)
    ok = ~((sl[:, None] & wr[None, :]) | (sr[None, :] & wl[:, None]))
    ok &= (dv <= tol) & (d >= params.min_disparity_px) & (d <= params.max_disparity_px)
    ok &= (ratio <= params.max_radius_ratio) & (dh <= params.max_hue_diff)
    i, j = np.nonzero(ok)
    cost = dv[i, j] / tol[i, j] + np.log(ratio[i, j]) / np.log(params.max_radius_ratio) + dh[i, j] / params.max_hue_diff
    order = np.lexsort((j, i, cost))
    return [(float(cost[k]), int(i[k]), int(j[k])) for k in order]


def _columns(blobs: Sequence[Blob], params: StereoMatchParams) -> tuple[NDArray[Any], ...]:
    """u, v (centre), radius, mean hue, split (bool), whole cluster (bool) of each blob."""
    c = np.array([b.center_uv for b in blobs], dtype=float).reshape(-1, 2)
    r = np.array([b.radius_px for b in blobs], dtype=float)
    h = np.array([b.mean_hue for b in blobs], dtype=float)
    split = np.array([b.cluster_size > 1 for b in blobs])
    whole = np.array([_whole_cluster(b, params) for b in blobs])
    return c[:, 0], c[:, 1], r, h, split, whole


def match_candidates_reference(
    left: Sequence[Blob], right: Sequence[Blob], params: StereoMatchParams
) -> list[tuple[float, int, int]]:
    """The reference of match_candidates: the same pairs and costs, one pair at a time (slower)."""
    cands: list[tuple[float, int, int]] = []
    for i, bl in enumerate(left):
        ul, vl = bl.center_uv
        rl = bl.radius_px
        for j, br in enumerate(right):
            if (bl.cluster_size > 1 and _whole_cluster(br, params)) or (
                br.cluster_size > 1 and _whole_cluster(bl, params)
            ):
                continue
            ur, vr = br.center_uv
            rr = br.radius_px
            tol = max(params.epipolar_tol_px, params.epipolar_tol_frac * max(rl, rr))
            dv = abs(vl - vr)
            d = ul - ur
            if dv > tol or not params.min_disparity_px <= d <= params.max_disparity_px:
                continue
            ratio = max(rl, rr) / max(min(rl, rr), 1e-9)
            dh = _hue_diff(bl.mean_hue, br.mean_hue)
            if ratio > params.max_radius_ratio or dh > params.max_hue_diff:
                continue
            cost = dv / tol + np.log(ratio) / np.log(params.max_radius_ratio) + dh / params.max_hue_diff
            cands.append((float(cost), i, j))
    cands.sort()
    return cands


def match_blobs(
    left: Sequence[Blob], right: Sequence[Blob], params: StereoMatchParams
) -> list[tuple[int, int, float]]:
    """One-to-one (left index, right index, cost) pairs, greedy on increasing cost (match_candidates).

    Every blob is matched on its own, split cluster fruit too (each has its own centre, radius and hue)."""
    used_l: set[int] = set()
    used_r: set[int] = set()
    out: list[tuple[int, int, float]] = []
    for cost, i, j in match_candidates(left, right, params):
        if i in used_l or j in used_r:
            continue
        used_l.add(i)
        used_r.add(j)
        out.append((i, j, cost))
    return out
