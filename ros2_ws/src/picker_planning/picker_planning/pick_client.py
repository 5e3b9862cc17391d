"""The arm/pick action client of chassis_planner: one goal at a time, its result as a code name.

Results go to `deliver(fruit_id, code, message)`: a Pick result code name (picker_interfaces/Pick), or
REJECTED (refused, or an inconsistent result: never counted as picked), CANCELED (no result), or
SERVER_UNAVAILABLE (not sent: no server). A cancel asked before the server accepted the goal is sent on
acceptance.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from picker_core.planning.harvest import PICK_CODES
from picker_interfaces.action import Pick
from rclpy.action import ActionClient
from rclpy.node import Node

CODE_NAMES = {int(getattr(Pick.Goal, name)): name for name in PICK_CODES}

Deliver = Callable[[str, str, str], None]


class PickClient:
    def __init__(self, node: Node, deliver: Deliver, name: str = "arm/pick") -> None:
        self._client = ActionClient(node, Pick, name)
        self._deliver = deliver
        self._handle: Any = None
        self._fruit: str | None = None
        self._cancel_on_accept = False

    def server_is_ready(self) -> bool:
        return bool(self._client.server_is_ready())

    def send(self, fruit_id: str, goal: Pick.Goal) -> bool:
        """Send `goal` for `fruit_id`; False (and SERVER_UNAVAILABLE delivered) without a server."""
        if not self._client.server_is_ready():
            self._deliver(fruit_id, "SERVER_UNAVAILABLE", "arm/pick not available")
            return False
        self._fruit = fruit_id
        self._handle = None
        self._cancel_on_accept = False
        fut = self._client.send_goal_async(goal)
        fut.add_done_callback(lambda f, fid=fruit_id: self._on_goal_response(fid, f))
        return True

    def cancel(self) -> None:
        if self._handle is not None:
            self._handle.cancel_goal_async()
        elif self._fruit is not None:
            self._cancel_on_accept = True

    def _on_goal_response(self, fruit_id: str, fut: Any) -> None:
        handle = fut.result()
        if handle is None or not handle.accepted:
            self._fruit = None
            self._deliver(fruit_id, "REJECTED", "goal rejected by arm/pick")
            return
        self._handle = handle
        if self._cancel_on_accept:
            handle.cancel_goal_async()
        handle.get_result_async().add_done_callback(lambda f, fid=fruit_id: self._on_result(fid, f))

    def _on_result(self, fruit_id: str, fut: Any) -> None:
        res = fut.result()
        self._handle = None
        self._fruit = None
        if res is None:
            self._deliver(fruit_id, "CANCELED", "no result")
            return
        code = CODE_NAMES.get(int(res.result.code), "REJECTED")
        if code == "OK" and not res.result.success:
            code = "REJECTED"  # inconsistent result: never count it as picked
        self._deliver(fruit_id, code, res.result.message)
