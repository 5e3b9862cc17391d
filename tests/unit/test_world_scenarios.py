"""Seeded scenarios from config/scenarios/*.yaml; strict keys; the papers' rigs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_world.errors import WorldConfigError
from picker_world.robot_config import default_config_dir, load_robot_config
from picker_world.scenarios import RIPE, TURNING, UNRIPE, arm_base_height, available_scenarios, load_scenario
from picker_world.world import World

CONFIG = default_config_dir()
ROBOT = load_robot_config(CONFIG)


def scenario(name: str, seed: int = 0, **overrides):
    return load_scenario(name, seed, CONFIG, ROBOT, overrides or None)


def test_all_five_scenarios_exist() -> None:
    assert set(available_scenarios(CONFIG)) >= {
        "greenhouse_tomato",
        "citrus_tree",
        "lab_hanger",
        "lab_box",
        "depth_sweep",
    }


def test_same_seed_same_world_other_seed_other_world() -> None:
    a, b, c = (
        scenario("greenhouse_tomato", 7),
        scenario("greenhouse_tomato", 7),
        scenario("greenhouse_tomato", 8),
    )
    assert a == b
    assert a.fruits != c.fruits
    assert a.lighting != c.lighting, "lighting varies per seed"


def test_same_seed_same_pixels() -> None:
    imgs = []
    for _ in range(2):
        with World("greenhouse_tomato", seed=3, renderer="tiny") as w:
            w.step(24)
            imgs.append(w.render("fixed_camera").rgb)
    assert np.array_equal(imgs[0], imgs[1])


def test_greenhouse_geometry_matches_shi() -> None:
    sc = scenario("greenhouse_tomato", 1)
    p = sc.params
    assert p["inter_ridge"] == pytest.approx(0.80) and p["plant_thickness"] == pytest.approx(0.15)
    assert len(sc.fruits) >= 0.8 * p["fruit_density"] * p["aisle_length"] * 2
    for f in sc.fruits:
        x, y, z = f.position
        r = f.diameter_m / 2
        assert 0.30 <= z <= 1.60
        assert 0.057 <= f.diameter_m <= 0.085
        row = -0.40 if y < 0 else 0.40
        assert abs(y - row) <= 0.075 + 0.02, f"{f.id} is outside the 15 cm canopy"
        assert 0.0 < x < p["aisle_length"]
        assert r > 0
    stages = {f.stage for f in sc.fruits}
    assert stages == {UNRIPE, TURNING, RIPE}
    for f in sc.fruits:
        hue_cv = f.hsv[0] / 2.0  # OpenCV hue scale
        if f.stage == RIPE:
            assert 160 <= hue_cv <= 180, "ripe hue inside Shi's 160-180 band"
        else:
            assert not 160 <= hue_cv <= 180


def test_greenhouse_aisles_parameter() -> None:
    sc = scenario("greenhouse_tomato", 1, params={"aisles": 2})
    assert sc.aisle_centres_y == (0.0, 0.8)
    rows = sorted({round(f.position[1] / 0.4) for f in sc.fruits})
    assert rows == [-1, 1, 3], "three plant rows (y = -0.4, 0.4, 1.2 m) for two aisles"


def test_citrus_oranges() -> None:
    sc = scenario("citrus_tree", 2)
    assert sc.fruits
    for f in sc.fruits:
        assert f.axes_m == pytest.approx((0.07499, 0.07499, 0.07731))
    assert {f.stage for f in sc.fruits} == {UNRIPE, RIPE}


@pytest.mark.parametrize("arrangement", range(5))
def test_lab_hanger_five_fruit_one_green(arrangement: int) -> None:
    sc = scenario("lab_hanger", 4, params={"arrangement": arrangement})
    assert len(sc.fruits) == 5
    assert sum(f.stage == UNRIPE for f in sc.fruits) == 1
    z0 = arm_base_height(ROBOT, sc.robot.lift)
    for f in sc.fruits:
        x, y, z = f.position
        assert -0.20 <= x <= 0.20 and 0.30 <= -y <= 0.50 and 0.15 <= z - z0 <= 0.45, "inside the pick box"


def test_lab_box_vertices_are_the_pick_box_corners() -> None:
    sc = scenario("lab_box", 0)
    z0 = arm_base_height(ROBOT, sc.robot.lift)
    got = sorted(
        (round(f.position[0], 3), round(f.position[1], 3), round(f.position[2] - z0, 3)) for f in sc.fruits
    )
    want = sorted((x, -y, z) for x in (-0.2, 0.2) for y in (0.3, 0.5) for z in (0.15, 0.45))
    assert np.allclose(np.array(got), np.array(want), atol=1e-9)
    one = scenario("lab_box", 0, params={"vertex": 5, "side": "left"})
    assert len(one.fruits) == 1 and one.fruits[0].position[1] > 0


def test_depth_sweep_places_the_fruit_at_the_commanded_distance() -> None:
    with World("depth_sweep", seed=0, renderer="tiny", overrides={"params": {"distance": 0.9}}) as w:
        f = next(f for f in w.fruits() if f.id == "sweep_0")
        cam = w.link_transform("stereo_left_optical_frame")
        c = np.linalg.inv(cam) @ np.array([*f.position, 1.0])
        assert c[:3] == pytest.approx([0.0, 0.0, 0.9], abs=1e-9)
        w.place_fruit_in_view("fixed_camera", 0.6, (0.05, 0.0))
        cam = w.link_transform("fixed_camera_optical_frame")
        f = next(f for f in w.fruits() if f.id == "sweep_0")
        c = np.linalg.inv(cam) @ np.array([*f.position, 1.0])
        assert c[:3] == pytest.approx([0.05, 0.0, 0.6], abs=1e-9)


@pytest.mark.parametrize("fraction", [0.25, 0.5])
def test_occluding_leaf_hides_the_asked_fraction(fraction: float) -> None:
    with World("depth_sweep", seed=0, renderer="tiny") as w:

        def red() -> int:
            img = w.render("fixed_camera").rgb.astype(int)
            return int(((img[:, :, 0] > img[:, :, 1] + 25) & (img[:, :, 0] > 30)).sum())

        w.place_fruit_in_view("fixed_camera", 0.7, occlusion=0.0)
        full = red()
        w.place_fruit_in_view("fixed_camera", 0.7, occlusion=fraction)
        assert 1.0 - red() / full == pytest.approx(fraction, abs=0.04)


@pytest.mark.parametrize(
    "overrides,key",
    [
        ({"params": {"aisle_lenght": 3}}, "greenhouse_tomato.params.aisle_lenght"),
        ({"params": {"aisles": "two"}}, "greenhouse_tomato.params.aisles"),
        ({"robots": {}}, "greenhouse_tomato.robots"),
        ({"robot": {"lift": 5.0}}, "greenhouse_tomato.robot.lift"),
        ({"params": {"aisles": 0}}, "greenhouse_tomato.params.aisles"),
    ],
)
def test_bad_scenario_keys_name_the_key(overrides, key: str) -> None:
    with pytest.raises(WorldConfigError) as err:
        scenario("greenhouse_tomato", 0, **overrides)
    assert err.value.key == key
    assert key in str(err.value)


def test_unknown_scenario_names_it() -> None:
    with pytest.raises(WorldConfigError, match="greenhouse_tomatoes"):
        World("greenhouse_tomatoes", seed=0, renderer="tiny")


def test_robot_start_pose_from_the_scenario() -> None:
    with World("greenhouse_tomato", seed=0, renderer="tiny") as w:
        sc = w.scenario
        assert w.base_pose() == pytest.approx((sc.robot.x, sc.robot.y, sc.robot.yaw))
        assert w.joint_positions() == pytest.approx([sc.robot.lift, *sc.robot.arm], abs=1e-9)
        assert math.isclose(w.time_s, 0.0)
