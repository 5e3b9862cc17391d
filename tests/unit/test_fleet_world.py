"""The one seeded world of a fleet: every robot's simulator holds the same fruit whatever its start pose,
and a fruit taken in another simulator leaves this one (unless this robot holds or took it too)."""

from __future__ import annotations

from picker_core.resources import config_dir
from picker_core.robot_config import load_robot_config
from picker_world.scenarios import load_scenario
from picker_world.world import World
from picker_world.world_sync import ABSENT, CONFLICT, REMOVED, take_elsewhere
from test_world_fruit import fruit_ahead_of_palm, run


def test_the_fruit_of_a_seed_do_not_depend_on_the_robots_start() -> None:
    cfg = config_dir()
    robot = load_robot_config(cfg)
    base = {"params": {"aisles": 3, "aisle_length": 2.0}}
    a = load_scenario("greenhouse_tomato", 7, cfg, robot, {**base, "robot": {"x": -0.6, "y": 0.0, "yaw": 0.0}})
    b = load_scenario("greenhouse_tomato", 7, cfg, robot, {**base, "robot": {"x": -0.6, "y": 1.6, "yaw": 0.0}})
    assert (b.robot.x, b.robot.y) == (-0.6, 1.6) and (a.robot.y, len(a.fruits)) == (0.0, len(b.fruits))
    assert len(a.fruits) > 20
    assert [(f.id, f.position, f.axes_m, f.stage, f.hsv) for f in a.fruits] == \
        [(f.id, f.position, f.axes_m, f.stage, f.hsv) for f in b.fruits]
    other = load_scenario("greenhouse_tomato", 8, cfg, robot, base)
    assert [f.position for f in other.fruits] != [f.position for f in a.fruits]


def test_a_fruit_taken_elsewhere_leaves_this_world_unless_this_robot_has_it() -> None:
    w = World("depth_sweep", seed=0, renderer="tiny")
    try:
        w.remove_fruit("sweep_0")
        free = w.place_fruit((2.0, 1.0, 0.8), (0.07, 0.07, 0.07), fruit_id="free")
        held = fruit_ahead_of_palm(w, 0.004, fruit_id="held")
        w.command_gripper(1.0)
        assert [e.kind for e in run(w, 0.6)] == ["fruit_grasped"]
        assert take_elsewhere(w, free) == REMOVED
        assert free not in {f.id for f in w.fruits()}
        assert take_elsewhere(w, free) == ABSENT
        assert take_elsewhere(w, held) == CONFLICT  # in this gripper: left alone
        assert held in {f.id for f in w.fruits()}
    finally:
        w.close()
