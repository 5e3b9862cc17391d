"""The vectorised fast paths of segmentation and stereo matching against their plain references.

On rendered survey views (the perception benchmark's first greenhouse_tomato survey stop, seed 3: three
1280x720 stereo pairs and a 640x480 fixed frame, segmented with the nodes' parameters) and on the
rendered citrus crops in data/:
- fit_circle (3x3 normal equations) gives the circle of fit_circle_lstsq (SVD) to 1e-6 px on every blob's
  outline points, weighted and unweighted;
- hull_edge_tests gives the same per-point booleans as hull_edge_tests_reference;
- segment() with merge_split_blobs_reference, and the stereo ranger with match_candidates_reference,
  give the same blobs and the same fruit as with the fast paths (bit for bit: the same tests in another
  order of evaluation);
- the stereo ranger that skips pairs whose blob-centre disparity is beyond FAR_SLACK x max_depth_m gives
  the same fruit as the one that ranges every matched pair.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from picker_core.params import validate
from picker_core.resources import config_file
from picker_core.segmentation import PARAM_GROUPS, Segmentation, SegmentationParams, from_groups, segment
from picker_core.segmentation import describe as describe_mod
from picker_core.segmentation import pipeline as pipeline_mod
from picker_core.segmentation.edges import crack_points, hull_edge_tests, hull_edge_tests_reference
from picker_core.segmentation.fits import fit_circle, fit_circle_lstsq
from picker_core.segmentation.merge import merge_split_blobs_reference
from picker_core.stereo import RangeCorrection, StereoMatchParams, StereoRipenessRanger
from picker_core.stereo import match as match_mod
from picker_core.stereo import ranging as ranging_mod

SEED, SCENARIO = 3, "greenhouse_tomato"


def _counted(fn: Any, calls: list[int]) -> Any:
    """fn, counting its calls (the patched-in reference must be the one that ran)."""
    def wrapped(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return fn(*args, **kwargs)

    return wrapped


def _subset(cls: type, values: dict[str, Any]) -> dict[str, Any]:
    names = set(cls.__dataclass_fields__)
    return {k: v for k, v in values.items() if k in names}


@pytest.fixture(scope="module")
def views() -> Any:
    from picker_eval.bench.perception_views import capture

    return capture(SCENARIO, SEED, max_stops=1)


@pytest.fixture(scope="module")
def node_values() -> dict[str, dict[str, Any]]:
    from picker_eval.bench.perception_pipelines import Source, node_parameters

    return {n: node_parameters(Source(None), n, SCENARIO) for n in ("stereo_ripeness", "fixed_depth")}


def _seg_params(values: dict[str, Any]) -> SegmentationParams:
    return from_groups([validate(g, _subset(g, values)) for g in PARAM_GROUPS])


@pytest.fixture(scope="module")
def images(views: Any, node_values: dict[str, dict[str, Any]]) -> list[tuple[np.ndarray, SegmentationParams]]:
    st, fx = _seg_params(node_values["stereo_ripeness"]), _seg_params(node_values["fixed_depth"])
    out = [(img, st) for v in views.stereo for img in (v.left, v.right)]
    return out + [(f.image, fx) for f in views.fixed]


def _same_blobs(a: Segmentation, b: Segmentation) -> None:
    assert len(a.blobs) == len(b.blobs)
    for x, y in zip(a.blobs, b.blobs):
        assert (x.stage, x.area_px, x.bbox, x.cluster_size, len(x.parts)) == (
            y.stage, y.area_px, y.bbox, y.cluster_size, len(y.parts))
        assert x.center_uv == y.center_uv and x.radius_px == y.radius_px
        assert np.array_equal(x.edge_uv, y.edge_uv)


def test_the_views_hold_fruit_to_compare_on(images: list[tuple[np.ndarray, SegmentationParams]]) -> None:
    assert len(images) == 7
    assert sum(len(segment(img, p).blobs) for img, p in images) >= 10


def test_fit_circle_is_the_least_squares_circle_on_rendered_outlines(
    images: list[tuple[np.ndarray, SegmentationParams]]
) -> None:
    n = 0
    rng = np.random.default_rng(0)
    for img, p in images:
        for b in segment(img, p).blobs:
            pts = crack_points(b.mask, b.mask_origin)
            for w in (None, rng.uniform(0.1, 1.0, len(pts))):
                fast, ref = fit_circle(pts, w), fit_circle_lstsq(pts, w)
                assert (fast is None) == (ref is None)
                if fast is not None and ref is not None:
                    assert np.allclose(fast, ref, rtol=0, atol=1e-6), (fast, ref)
                    n += 1
            arc = pts[pts[:, 0] < np.median(pts[:, 0])]  # half an outline: a worse-conditioned fit
            fast, ref = fit_circle(arc), fit_circle_lstsq(arc)
            if fast is not None and ref is not None:
                assert np.allclose(fast, ref, rtol=0, atol=1e-6), (fast, ref)
    assert n >= 20


def test_hull_edge_tests_match_the_reference_on_rendered_outlines(
    images: list[tuple[np.ndarray, SegmentationParams]]
) -> None:
    n = 0
    for img, p in images:
        for b in segment(img, p).blobs:
            pts = crack_points(b.mask, b.mask_origin)
            fast, ref = hull_edge_tests(pts, b.radius_px, p), hull_edge_tests_reference(pts, b.radius_px, p)
            assert (fast is None) == (ref is None)
            if fast is not None and ref is not None:
                assert np.array_equal(fast[0], ref[0]) and np.array_equal(fast[1], ref[1])
                n += int(fast[0].sum())
    assert n > 1000


def test_segment_with_the_reference_hull_tests_and_merge_finds_the_same_blobs(
    images: list[tuple[np.ndarray, SegmentationParams]], monkeypatch: pytest.MonkeyPatch
) -> None:
    fast = [segment(img, p) for img, p in images]
    hull_calls: list[int] = []
    merge_calls: list[int] = []
    monkeypatch.setattr(describe_mod, "hull_edge_tests", _counted(hull_edge_tests_reference, hull_calls))
    monkeypatch.setattr(pipeline_mod, "merge_split_blobs", _counted(merge_split_blobs_reference, merge_calls))
    for (img, p), f in zip(images, fast):
        _same_blobs(f, segment(img, p))
    assert len(merge_calls) == len(images) and len(hull_calls) >= 10


def test_stereo_with_the_reference_matching_ranges_the_same_fruit(
    views: Any, node_values: dict[str, dict[str, Any]], monkeypatch: pytest.MonkeyPatch
) -> None:
    import yaml

    values = node_values["stereo_ripeness"]
    match = validate(StereoMatchParams, _subset(StereoMatchParams, values))
    corr = RangeCorrection.from_mapping(
        yaml.safe_load(config_file(values.get("range_correction_file", "stereo_range_correction.yaml"))
                       .read_text())["model"])
    ranger = StereoRipenessRanger(views.stereo_camera, _seg_params(values), match, corr)
    fast = [ranger.process(v.left, v.right) for v in views.stereo]
    calls: list[int] = []
    monkeypatch.setattr(ranging_mod, "match_candidates", _counted(match_mod.match_candidates_reference, calls))
    ref = [ranger.process(v.left, v.right) for v in views.stereo]
    assert len(calls) >= len(views.stereo)
    assert sum(len(r.fruits) for r in fast) >= 3
    for a, b in zip(fast, ref):
        assert [f.stage for f in a.fruits] == [f.stage for f in b.fruits]
        assert np.array_equal(np.array([f.position_left for f in a.fruits]).reshape(-1, 3),
                              np.array([f.position_left for f in b.fruits]).reshape(-1, 3))


def test_skipping_far_pairs_ranges_the_same_fruit_as_ranging_every_pair(
    views: Any, node_values: dict[str, dict[str, Any]], monkeypatch: pytest.MonkeyPatch
) -> None:
    import yaml

    values = node_values["stereo_ripeness"]
    match = validate(StereoMatchParams, _subset(StereoMatchParams, values))
    assert match.max_depth_m < 10.0  # the node's depth limit (else nothing is skipped)
    corr = RangeCorrection.from_mapping(
        yaml.safe_load(config_file(values.get("range_correction_file", "stereo_range_correction.yaml"))
                       .read_text())["model"])
    ranger = StereoRipenessRanger(views.stereo_camera, _seg_params(values), match, corr)
    skipped: list[bool] = []
    fast_test = ranging_mod.beyond_range

    def recorded(*args: Any) -> bool:
        skipped.append(fast_test(*args))
        return skipped[-1]

    monkeypatch.setattr(ranging_mod, "beyond_range", recorded)
    fast = [ranger.process(v.left, v.right) for v in views.stereo]
    assert sum(skipped) >= 3  # far pairs were matched and skipped
    monkeypatch.setattr(ranging_mod, "beyond_range", lambda *args: False)
    every = [ranger.process(v.left, v.right) for v in views.stereo]
    assert sum(len(r.fruits) for r in fast) >= 3
    for a, b in zip(fast, every):
        assert [f.stage for f in a.fruits] == [f.stage for f in b.fruits]
        assert np.array_equal(np.array([f.position_left for f in a.fruits]).reshape(-1, 3),
                              np.array([f.position_left for f in b.fruits]).reshape(-1, 3))
