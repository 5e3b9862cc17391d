"""Perception parameters are defined once, on the core dataclasses, and the nodes' parameter files only
override: the stage groups make up SegmentationParams exactly, every field carries its metadata, bad values
are rejected naming the parameter, and the files in config/ hold parameters of the node they configure with
values that differ from its defaults."""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path

import pytest
import yaml
from picker_core.mono_depth import DepthMethod, FruitSizePrior, MonoDepthParams
from picker_core.params import ParameterError, meta_of, validate
from picker_core.segmentation import (
    PARAM_GROUPS,
    RIPE,
    STAGE_GROUPS,
    TOMATO_BANDS,
    UNRIPE,
    DetectParams,
    HueBand,
    HueBandLists,
    SegmentationError,
    SegmentationParams,
    from_groups,
)
from picker_core.stereo import StereoError, StereoMatchParams

CONFIG = Path(__file__).resolve().parents[2] / "config"
CITRUS_LISTS = {"band_stages": [2, 0], "band_hue_lo": [8, 33], "band_hue_hi": [22, 56],
                "band_sat_min": [170, 100], "band_val_min": [40, 60]}


def _names(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def test_the_stage_groups_are_segmentation_params_exactly() -> None:
    seen: set[str] = set()
    for group in STAGE_GROUPS:
        assert not seen & _names(group), (group.__name__, seen & _names(group))
        seen |= _names(group)
    assert seen | {"bands"} == _names(SegmentationParams)


@pytest.mark.parametrize("cls", [*PARAM_GROUPS, StereoMatchParams, MonoDepthParams])
def test_every_parameter_has_a_description_and_a_range_holding_its_default(cls: type) -> None:
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        meta = meta_of(f)
        assert f.metadata and len(meta["description"]) > 10, f.name
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        values = default if isinstance(default, tuple) else (default,)
        if hints[f.name] in (int, float) or isinstance(default, tuple):
            assert meta["range"] is not None, f.name
            lo, hi = meta["range"]
            assert all(lo <= v <= hi for v in values), (f.name, default, meta["range"])
        if meta["choices"]:
            assert default in meta["choices"], f.name


def test_groups_at_their_defaults_give_the_default_params() -> None:
    assert from_groups([validate(g) for g in PARAM_GROUPS]) == SegmentationParams()
    assert HueBandLists().bands() == TOMATO_BANDS


def test_band_lists_become_hue_bands() -> None:
    params = from_groups([validate(HueBandLists, CITRUS_LISTS), validate(DetectParams, {"median_ksize": 5})])
    assert params.bands == (HueBand(RIPE, 8, 22, sat_min=170, val_min=40), HueBand(UNRIPE, 33, 56, sat_min=100,
                                                                                   val_min=60))
    assert params.median_ksize == 5 and params.split_single_outline is False


@pytest.mark.parametrize(
    ("values", "name"),
    [
        ({"band_hue_lo": [155, 4]}, "band_hue_lo"),  # one entry short
        ({"band_hue_hi": [3, 28, 200]}, "band_hue_hi"),  # out of 0..179
        ({"band_stages": [2, 1, 3]}, "band_stages"),
        ({"band_hue_lo": [155, 4, 20]}, "band_hue_lo"),  # overlaps the turning band
    ],
)
def test_bad_band_lists_name_the_parameter(values: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=f"'{name}'"):
        from_groups([validate(HueBandLists, values)])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"median_ksize": 4}, "median_ksize"),
        ({"green_hue": 200.0}, "green_hue"),
        ({"merge_fit_min_kept": 0.0}, "merge_fit_min_kept"),
        ({"split_max_radius_ratio": 0.5}, "split_max_radius_ratio"),
        ({"detect_scale": 2, "raw_edge_margin_px": 0}, "detect_scale"),
    ],
)
def test_inconsistent_values_name_the_parameter(kwargs: dict, name: str) -> None:
    with pytest.raises(ParameterError, match=f"'{name}'") as err:
        SegmentationParams(**kwargs)
    assert isinstance(err.value, SegmentationError)


def test_out_of_range_values_are_rejected_before_construction() -> None:
    with pytest.raises(ParameterError, match="'open_px'"):
        validate(DetectParams, {"open_px": 99})
    with pytest.raises(ParameterError, match="'max_hue_diff'"):
        validate(StereoMatchParams, {"max_hue_diff": 200.0})
    with pytest.raises(ParameterError, match="'min_disparity_px'") as err:
        StereoMatchParams(min_disparity_px=900.0)
    assert isinstance(err.value, StereoError)


def test_mono_depth_params_take_a_prior_or_its_axes() -> None:
    citrus = FruitSizePrior(0.07499, 0.07731)
    p = MonoDepthParams(method=DepthMethod.ELLIPSE, prior=citrus, min_visibility=0.0)
    assert (p.d_ox_m, p.d_oy_m) == (0.07499, 0.07731) and p.size_prior == citrus
    assert p.method is DepthMethod.ELLIPSE
    assert validate(MonoDepthParams, {"method": "raw_area"}).method is DepthMethod.RAW_AREA
    q = dataclasses.replace(p, d_ox_m=0.07)
    assert q.size_prior == FruitSizePrior(0.07, 0.07731) and q.method is DepthMethod.ELLIPSE
    with pytest.raises(ParameterError, match="'method'"):
        MonoDepthParams(method="sonar")
    assert math.isclose(MonoDepthParams().size_prior.mean_diameter_m, FruitSizePrior().mean_diameter_m)


def _node_parameters(node: str) -> dict[str, object]:
    """Name -> default of every parameter the node declares."""
    from picker_perception import fixed_depth_node, stereo_ripeness_node

    groups = (
        (stereo_ripeness_node.StereoRipenessParams, stereo_ripeness_node.MATCH_PARAMS)
        if node == "stereo_ripeness"
        else (fixed_depth_node.FixedDepthParams, fixed_depth_node.DEPTH_PARAMS)
    )
    out: dict[str, object] = {}
    for cls in (*groups, *PARAM_GROUPS):
        for f in dataclasses.fields(cls):
            assert f.name not in out, f"{node} would declare {f.name} twice"
            d = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
            out[f.name] = list(d) if isinstance(d, tuple) else d
    return out


@pytest.mark.parametrize(
    ("file", "node"),
    [
        ("stereo_ripeness.yaml", "stereo_ripeness"),
        ("stereo_ripeness_citrus.yaml", "stereo_ripeness"),
        ("fixed_depth.yaml", "fixed_depth"),
        ("fixed_depth_citrus.yaml", "fixed_depth"),
    ],
)
def test_parameter_files_only_override_the_node_defaults(file: str, node: str) -> None:
    values = yaml.safe_load((CONFIG / file).read_text())["/**"]["ros__parameters"] or {}
    declared = _node_parameters(node)
    for name, value in values.items():
        assert name in declared, f"{file}: {name} is not a parameter of {node}"
        assert value != declared[name], f"{file}: {name} = {value!r} is the default"


def test_node_defaults_differ_from_the_core_only_where_named() -> None:
    from picker_perception import fixed_depth_node, stereo_ripeness_node

    match = stereo_ripeness_node.MATCH_PARAMS()
    assert isinstance(match, StereoMatchParams)
    assert dataclasses.replace(StereoMatchParams(), min_diameter_m=0.045, max_diameter_m=0.11, max_depth_m=2.8) == \
        StereoMatchParams(**{f.name: getattr(match, f.name) for f in dataclasses.fields(StereoMatchParams)})
    depth = validate(fixed_depth_node.DEPTH_PARAMS, {"min_visibility": 0.5})
    assert (depth.d_ox_m, depth.d_oy_m, depth.min_visibility) == (0.07, 0.07, 0.5)
    with pytest.raises(ParameterError, match="'d_ox_m'"):
        validate(fixed_depth_node.DEPTH_PARAMS, {"d_ox_m": 2.0})
