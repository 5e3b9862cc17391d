"""Scale: far hanging fruit are frozen out of the solver and thaw when the robot comes near;
a full bin is unloaded into a crate. Both keep save/restore exact."""

from __future__ import annotations

import numpy as np
import pytest
from picker_world.world import ATTACHED, FREEZE_PERIOD_STEPS, FREEZE_RADIUS_M, IN_BIN, World
from test_world_fruit import into_bin, run, state


def positions(world: World) -> dict[str, np.ndarray]:
    return {f.id: np.asarray(f.position) for f in world.fruits()}


@pytest.fixture
def greenhouse():
    w = World("greenhouse_tomato", seed=0, renderer="tiny")
    yield w
    w.close()


def test_far_fruit_freeze_in_place_and_thaw_when_the_robot_comes(greenhouse: World) -> None:
    w = greenhouse
    p0 = positions(w)
    w.step(2 * FREEZE_PERIOD_STEPS)
    x, y, _ = w.base_pose()
    frozen = w.frozen_fruit_ids()
    far = {f.id for f in w.fruits() if np.hypot(f.position[0] - x, f.position[1] - y) > FREEZE_RADIUS_M + 0.4}
    near = {f.id for f in w.fruits() if np.hypot(f.position[0] - x, f.position[1] - y) < FREEZE_RADIUS_M - 0.1}
    assert far and near
    assert far <= frozen and not (near & frozen)
    run(w, 1.0)
    p1 = positions(w)
    assert max(np.linalg.norm(p1[k] - p0[k]) for k in p0) < 1e-3, "frozen or not, hanging fruit stay put"
    target = sorted(far)[0]
    tx, ty, _ = p0[target]
    w.teleport_base(tx - 0.3, 0.0, 0.0)
    w.step(2 * FREEZE_PERIOD_STEPS)
    assert target not in w.frozen_fruit_ids()
    run(w, 1.0)
    assert np.linalg.norm(positions(w)[target] - p0[target]) < 1e-3, "a thawed fruit hangs where it was"
    assert state(w, target).state == ATTACHED and state(w, target).on_plant


def test_save_restore_is_exact_across_freeze_and_thaw(greenhouse: World) -> None:
    w = greenhouse
    w.step(2 * FREEZE_PERIOD_STEPS)
    token = w.save_state()
    frozen0 = w.frozen_fruit_ids()

    def drive() -> dict[str, np.ndarray]:
        for _ in range(int(2.0 / w.time_step)):
            w.set_base_twist(1.0, 0.0)
            w.step()
        return positions(w)

    first = drive()
    assert w.frozen_fruit_ids() != frozen0, "driving 2 m thawed and froze fruit"
    w.restore_state(token)
    assert w.frozen_fruit_ids() == frozen0
    second = drive()
    assert first.keys() == second.keys()
    assert max(np.linalg.norm(first[k] - second[k]) for k in first) < 1e-9


def test_a_full_half_of_the_bin_is_unloaded_before_the_whole_bin_is_full() -> None:
    # A row on one side fills one half of the bin: the crate is exchanged when that half is full.
    with World("depth_sweep", seed=0, renderer="tiny") as w:
        w.remove_fruit("sweep_0")
        w.bin_capacity, w.bin_half_capacity = 12, 2
        assert [e.kind for e in into_bin(w, "f")] == ["fruit_released", "fruit_in_bin"]
        kinds = [e.kind for e in into_bin(w, "g")]  # the same drop point: the same half
        assert kinds == ["fruit_released", "fruit_in_bin", "fruit_unloaded", "fruit_unloaded"]
        assert w.crates_filled == 1


def test_a_full_bin_is_unloaded_into_a_crate_and_restore_brings_it_back() -> None:
    with World("depth_sweep", seed=0, renderer="tiny") as w:
        w.remove_fruit("sweep_0")
        w.bin_capacity = 2
        assert [e.kind for e in into_bin(w, "f")] == ["fruit_released", "fruit_in_bin"]
        token = w.save_state()
        bodies = w.engine.p.getNumBodies()
        kinds = [e.kind for e in into_bin(w, "g")]
        assert kinds == ["fruit_released", "fruit_in_bin", "fruit_unloaded", "fruit_unloaded"]
        assert w.crates_filled == 1
        assert w.engine.p.getNumBodies() == bodies - 1, "g was added, f and g left the simulation"
        assert {s.state for s in w.fruits() if s.id in ("f", "g")} == {IN_BIN}
        w.save_state()  # unloaded fruit have no body: the snapshot must not touch one
        w.restore_state(token)
        assert w.crates_filled == 0 and w.engine.p.getNumBodies() == bodies
        assert state(w, "f").state == IN_BIN and "g" not in {s.id for s in w.fruits()}
        # After the restore the bin works as before: one more fruit fills it again.
        assert [e.kind for e in into_bin(w, "g")][-2:] == ["fruit_unloaded", "fruit_unloaded"]
        assert w.crates_filled == 1
