"""The arm/pick action client of chassis_planner: one goal at a time, its result as a code name.

Results go to `deliver(fruit_id, code, message, goal_id)`: a Pick result code name (picker_interfaces/Pick),
or REJECTED (an inconsistent result: never counted as picked), REFUSED (the server would not take the goal),
CANCELED (no result), SERVER_UNAVAILABLE (not sent: no server) or ARM_LOST (the server does not know a goal
a restarted planner asks about). `goal_id` is the goal's UUID in hex: the planner saves it before sending,
and a restarted planner asks the server for that goal's result (`resume`, the action's get_result service,
which answers when the goal ends). `accepted(fruit_id)` is called when the server accepts a goal. A cancel
asked before the server accepted the goal is sent on acceptance. Results of goals other than the latest
are still delivered (the manager decides whether a late one counts).
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from typing import Any

from action_msgs.msg import GoalStatus
from picker_core.planning.harvest import PICK_CODES
from picker_interfaces.action import Pick
from rclpy.action import ActionClient
from rclpy.node import Node
from unique_identifier_msgs.msg import UUID

CODE_NAMES = {int(getattr(Pick.Goal, name)): name for name in PICK_CODES}

Deliver = Callable[[str, str, str, str], None]


def new_goal_id() -> str:
    return uuid.uuid4().hex


def _uuid_msg(goal_id: str) -> UUID:
    return UUID(uuid=list(bytes.fromhex(goal_id)))


class PickClient:
    def __init__(self, node: Node, deliver: Deliver, accepted: Callable[[str], None], name: str = "arm/pick") -> None:
        self._client = ActionClient(node, Pick, name)
        self._result = node.create_client(Pick.Impl.GetResultService, f"{name}/_action/get_result")
        self._deliver = deliver
        self._accepted = accepted
        self._handle: Any = None
        self._goal_id: str | None = None  # the latest goal
        self._cancel_on_accept = False
        self._resume: tuple[str, str] | None = None  # (fruit, goal id) to ask the server about
        self._asked = False

    def server_is_ready(self) -> bool:
        return bool(self._client.server_is_ready())

    def send(self, fruit_id: str, goal: Pick.Goal, goal_id: str) -> bool:
        """Send `goal` for `fruit_id` under `goal_id`; False (and SERVER_UNAVAILABLE delivered) without a server."""
        if not self._client.server_is_ready():
            self._deliver(fruit_id, "SERVER_UNAVAILABLE", "arm/pick not available", goal_id)
            return False
        self._goal_id, self._handle, self._cancel_on_accept, self._resume = goal_id, None, False, None
        fut = self._client.send_goal_async(goal, goal_uuid=_uuid_msg(goal_id))
        fut.add_done_callback(lambda f, fid=fruit_id, gid=goal_id: self._on_goal_response(fid, gid, f))
        return True

    def resume(self, fruit_id: str, goal_id: str) -> None:
        """Ask the server for the result of a goal sent by a previous planner process (see `poll`)."""
        self._goal_id, self._handle, self._resume, self._asked = goal_id, None, (fruit_id, goal_id), False

    def poll(self) -> None:
        """Called every control step: sends the pending result request once the server offers it."""
        if self._resume is None or self._asked or not self._result.service_is_ready():
            return
        fruit_id, goal_id = self._resume
        self._asked = True
        req = Pick.Impl.GetResultService.Request(goal_id=_uuid_msg(goal_id))
        self._result.call_async(req).add_done_callback(lambda f: self._on_resumed(fruit_id, goal_id, f))

    def cancel(self) -> None:
        if self._handle is not None:
            self._handle.cancel_goal_async()
        elif self._goal_id is not None:
            self._cancel_on_accept = True

    def _on_goal_response(self, fruit_id: str, goal_id: str, fut: Any) -> None:
        handle = fut.result()
        if handle is None or not handle.accepted:
            self._deliver(fruit_id, "REFUSED", "goal refused by arm/pick (busy)", goal_id)
            return
        if goal_id == self._goal_id:
            self._handle = handle
            self._accepted(fruit_id)
            if self._cancel_on_accept:
                handle.cancel_goal_async()
        handle.get_result_async().add_done_callback(lambda f: self._on_result(fruit_id, goal_id, f))

    def _on_result(self, fruit_id: str, goal_id: str, fut: Any) -> None:
        res = fut.result()
        if goal_id == self._goal_id:
            self._handle = None
        if res is None:
            self._deliver(fruit_id, "CANCELED", "no result", goal_id)
            return
        self._deliver(fruit_id, *self._code(res.result), goal_id)

    def _on_resumed(self, fruit_id: str, goal_id: str, fut: Any) -> None:
        res = fut.result()
        if self._resume == (fruit_id, goal_id):
            self._resume = None
        if res is None or res.status == GoalStatus.STATUS_UNKNOWN:
            self._deliver(fruit_id, "ARM_LOST", "the arm does not know the goal of the previous planner", goal_id)
            return
        self._deliver(fruit_id, *self._code(res.result), goal_id)

    @staticmethod
    def _code(result: Any) -> tuple[str, str]:
        code = CODE_NAMES.get(int(result.code), "REJECTED")
        if code == "OK" and not result.success:
            code = "REJECTED"  # inconsistent result: never count it as picked
        return code, str(result.message)
