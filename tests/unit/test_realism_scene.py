"""Scene and plant dials: trusses, colour and size spread, leaf meshes, occluders, greenhouse structure;
detachment force and grip slip measured in the simulator, fruit that swing on their pedicel."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_world.realism import resolve
from picker_world.robot_config import default_config_dir, load_robot_config
from picker_world.scenarios import RIPE, load_scenario
from picker_world.world import World

GH = {"params": {"aisle_length": 3.0}}


def _scenario(real: dict, name: str = "greenhouse_tomato", seed: int = 2):
    cfg = default_config_dir()
    return load_scenario(
        name, seed, cfg, load_robot_config(cfg), {**(GH if name.startswith("green") else {}), "realism": real}
    )


def test_trusses_of_three_to_seven_with_mixed_stages() -> None:
    sc = _scenario({"plants": {"trusses": True}})
    pos = np.array([f.position for f in sc.fruits])
    # Link fruit closer than 10 cm: the clusters are the trusses.
    n = len(pos)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            if np.linalg.norm(pos[i] - pos[j]) < 0.10:
                parent[root(i)] = root(j)
    sizes: dict[int, list[int]] = {}
    for i in range(n):
        sizes.setdefault(root(i), []).append(sc.fruits[i].stage)
    big = [s for s in sizes.values() if len(s) >= 3]
    assert len(big) >= 0.6 * len(sizes)
    assert max(len(s) for s in sizes.values()) <= 14  # at most two trusses touching
    assert any(len(set(s)) > 1 for s in big)  # stages mixed within a truss
    ideal = _scenario({})
    assert abs(len(sc.fruits) - len(ideal.fruits)) <= 0.35 * len(ideal.fruits)  # about the row's fruit count


def test_fruit_colour_and_size_spread() -> None:
    def hue_size(real: dict) -> tuple[float, float]:
        sc = _scenario(real, seed=5)
        ripe = [f for f in sc.fruits if f.stage == RIPE]
        hue = np.array([((f.hsv[0] + 180.0) % 360.0) - 180.0 for f in ripe])
        d = np.array([f.diameter_m for f in sc.fruits])
        return float(hue.std()), float(d.std() / d.mean())

    h0, s0 = hue_size({})
    h1, s1 = hue_size({"scene": {"fruit_colour_sd": 0.2, "fruit_size_sd_rel": 0.15}})
    assert h1 > h0 + 2.0  # 0.2 x 30 deg = 6 deg more spread
    assert s1 > s0 + 0.05


def test_leaf_meshes_occluders_and_greenhouse() -> None:
    sc = _scenario(
        {
            "scene": {"leaf_shape": True, "greenhouse": True, "background_rows": 2},
            "plants": {"occluding_fraction": 0.5, "stem_occluders": 0.5, "leaf_density": 2.0},
        }
    )
    ideal = _scenario({})
    kinds = [p.kind for p in sc.props]
    assert "leaf_tomato" in kinds and "box" in kinds  # leaves meshed; posts and roof stay boxes
    leaves = sum(k == "leaf_tomato" for k in kinds)
    ideal_leaves = sum(1 for p in ideal.props if p.kind == "box" and p.size[2] == 0.002)
    assert leaves >= 1.8 * ideal_leaves  # leaf_density 2 (the background rows keep box leaves)
    occ = [p for p in sc.props if p.group.startswith("occluders")]
    assert len(occ) > 0.6 * len(sc.fruits)  # a leaf and/or a stem in front of most fruit
    assert any(p.kind == "cylinder" and abs(p.size[0] - 0.0255) < 1e-9 for p in sc.props)  # heating pipes
    assert any(p.position[2] > 4.0 for p in sc.props)  # the roof
    assert any(p.kind == "sphere" for p in sc.props)  # fruit of the next rows
    with World("greenhouse_tomato", 2, overrides={**GH, "realism": "lab"}) as w:
        w.teleport_base(1.0, 0.0, 0.0)
        assert w.render("stereo_left").rgb.std() > 10


def _pull(w: World, fid: str, force: float, steps: int = 240) -> float:
    """Pull a hanging fruit sideways with a constant force (N); how far its stem stretched (m): the
    distance of its stem point from the pivot."""
    p = w.engine.p
    fr = w.fruit_set.get(fid)
    for _ in range(steps):
        pos = p.getBasePositionAndOrientation(fr.body)[0]
        p.applyExternalForce(fr.body, -1, [force, 0.0, 0.0], pos, p.WORLD_FRAME)
        w.step()
    pos, quat = p.getBasePositionAndOrientation(fr.body)
    rot = np.array(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
    anchor = np.array(pos) + rot @ np.array([0.0, 0.0, w.fruit_set.stem_reach(fr)])
    return float(np.linalg.norm(anchor - np.array(fr.stem_pivot)))


def test_detachment_force_needed_measured_in_the_simulator() -> None:
    real = {"plants": {"detach_force_n": [20.0, 0.0]}}
    with World("lab_box", 0, overrides={"realism": real}) as w:
        fid = w.fruits()[0].id
        held = w.fruit_set.get(fid).stem_force_n
        assert held == pytest.approx(20.0)
        state = w.save_state()
        assert _pull(w, fid, 0.8 * held) < 0.005  # the stem holds below its force
        w.restore_state(state)
        assert _pull(w, fid, 1.3 * held, 60) > 0.02  # and gives above it
    with World("lab_box", 0) as w:  # the ideal stem holds 12 N
        fid = w.fruits()[0].id
        assert _pull(w, fid, 15.0, 60) > 0.02


def _grasp_and_pull(grip: float, detach: float) -> list[str]:
    real = {"plants": {"detach_force_n": [detach, 0.0], "grip_force_n": grip}}
    with World("lab_box", 0, overrides={"realism": real}) as w:
        tool = w.link_transform("tool_link")
        # A fruit hanging between the open fingers (tool +x is the approach axis).
        w.place_fruit(tool[:3, 3] + 0.045 * tool[:3, 0], (0.07, 0.07, 0.07), fruit_id="held")
        w.command_gripper(1.0)
        w.step(240)
        q = w.joint_positions().copy()
        q[2] += 0.4  # swing the arm away: the fruit is pulled off its stem, or out of the fingers
        w.command_joint_positions(q)
        w.step(480)
        return [e.kind for e in w.events() if e.fruit_id == "held"]


def test_a_grasp_weaker_than_the_stem_slips() -> None:
    strong = _grasp_and_pull(grip=40.0, detach=15.0)
    assert "fruit_grasped" in strong and "fruit_detached" in strong and "fruit_slipped" not in strong
    weak = _grasp_and_pull(grip=10.0, detach=25.0)
    assert "fruit_grasped" in weak and "fruit_slipped" in weak and "fruit_detached" not in weak


def _swing(pedicel: float, damping: float) -> tuple[float, float]:
    """Knock a hanging fruit; (oscillation period s, amplitude left after 2 s / first amplitude)."""
    real = {"plants": {"pedicel_length_m": pedicel, "swing_damping": damping}}
    with World("lab_box", 0, overrides={"realism": real}) as w:
        p = w.engine.p
        fr = w.fruit_set.get(w.fruits()[0].id)
        p.resetBaseVelocity(fr.body, [0.3, 0.0, 0.0], [0.0, 0.0, 0.0])
        xs = []
        for _ in range(720):
            w.step()
            xs.append(p.getBasePositionAndOrientation(fr.body)[0][0])
    x = np.array(xs) - np.mean(xs[-240:])
    crossings = np.nonzero(np.diff(np.sign(x)) != 0)[0]
    period = 2.0 * float(np.mean(np.diff(crossings))) / 240.0 if len(crossings) > 3 else math.nan
    return period, float(np.abs(x[480:]).max() / max(np.abs(x[:120]).max(), 1e-9))


def test_fruit_swing_on_their_pedicel() -> None:
    short, _ = _swing(0.0, 0.05)
    long_p, kept = _swing(0.05, 0.02)
    assert long_p > short * 1.2  # a longer pendulum swings slower
    assert kept > 0.05  # and still swings 2 s later


def test_profiles_scene_dials_resolve() -> None:
    lab = resolve("lab", default_config_dir())
    assert lab.plants.trusses and lab.scene.leaf_shape
