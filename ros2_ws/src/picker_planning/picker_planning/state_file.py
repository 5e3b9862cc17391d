"""chassis_planner's state file: the harvest saved (picker_core.planning.persist) so a restarted planner resumes.

Written atomically (a temporary file renamed) whenever it changed, at most every `min_period_s` unless forced
(a goal about to be sent, a pick result); read once at start-up. A file of another cruise path or version, or
an unreadable one, is reported and left alone (the planner then starts afresh).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from picker_core.planning import persist
from picker_core.planning.errors import PlanningError
from picker_core.planning.harvest import HarvestManager


class StateFile:
    def __init__(self, path: str, min_period_s: float = 0.5) -> None:
        self.path = Path(path) if path else None
        self.min_period_s = min_period_s
        self._last_text = ""
        self._t_written = -1e9
        self.read = self.path is None  # nothing is written before the file was read (or there is none)

    def resume(self, manager: HarvestManager, t_s: float, log: Any) -> tuple[str, str] | None:
        """Read the file into `manager` (once the clock runs); (fruit, goal id) of the outstanding goal whose
        result the new planner must ask for, else None. An unusable file is reported and left alone."""
        self.read = True
        try:
            resumed = self.load(manager, t_s)
        except PlanningError as exc:
            log.error(f"not resumed, starting afresh: {exc}")
            return None
        if resumed is None:
            return None
        log.warn(f"resumed from {self.path}: {resumed}")
        pend = manager.picks.pending
        return (pend.fruit_id, pend.goal_id) if pend is not None and pend.goal_id else None

    def load(self, manager: HarvestManager, t_s: float) -> str | None:
        """Restore `manager` from the file; what it resumes (for the log), None without a file. PlanningError
        when the file cannot be used."""
        if self.path is None or not self.path.is_file():
            return None
        try:
            doc: Any = json.loads(self.path.read_text())
        except (OSError, ValueError) as exc:
            raise PlanningError(f"{self.path}: unreadable planner state ({exc})") from exc
        if not isinstance(doc, dict):
            raise PlanningError(f"{self.path}: the planner state is a JSON object")
        return persist.restore(manager, doc, t_s)

    def save(self, manager: HarvestManager, force: bool = False) -> None:
        if self.path is None or not self.read:
            return
        now = time.monotonic()
        if not force and now - self._t_written < self.min_period_s:
            return
        text = json.dumps(persist.snapshot(manager), sort_keys=True)
        if text == self._last_text:
            return
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        tmp.write_text(text)
        os.replace(tmp, self.path)
        self._last_text, self._t_written = text, now
