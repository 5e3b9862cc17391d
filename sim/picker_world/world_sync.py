"""One world across several simulators of it (a fleet, each robot its own simulator of the same seeded
scenario): what a simulator does when another one reports that a fruit left its plant there. Pure (the
sim_bridge carries the messages: picker_sim.world_sync). Simulation only: real robots share the world."""

from __future__ import annotations

from picker_world.fruit import GRASPED
from picker_world.world import World

REMOVED, CONFLICT, ABSENT = "removed", "conflict", "absent"


def take_elsewhere(world: World, fruit_id: str) -> str:
    """Another simulator's robot took `fruit_id` off its plant: remove this world's copy (REMOVED) unless this
    robot holds it in its gripper or has taken it too (CONFLICT: two robots on one fruit, left as it is);
    ABSENT when this world has no such fruit (removed before)."""
    fruit = next((f for f in world.fruits() if f.id == fruit_id), None)
    if fruit is None:
        return ABSENT
    if fruit.on_plant and fruit.state != GRASPED:
        world.remove_fruit(fruit_id)
        return REMOVED
    return CONFLICT
