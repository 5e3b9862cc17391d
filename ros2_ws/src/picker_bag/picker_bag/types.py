"""Message types for bags: ros2msg definitions and RIHS01 type hashes of any interface type.

Starts from rosbags' Jazzy typestore (every standard Jazzy interface, tf2_msgs included) and registers
other types on demand from their interface files, looked up as `<dir>/<pkg>/msg/<Name>.msg` or
`<dir>/<pkg>/action/<Name>.action` in each `<prefix>/share` of AMENT_PREFIX_PATH (the colcon overlay
installs picker_interfaces there) and in any extra directories given (a source tree has the same layout).
Action types give the four topic-relevant structures `<Name>_Goal`, `_Result`, `_Feedback` and
`_FeedbackMessage` (what `<action>/_action/feedback` carries); their hashes equal rosidl's (tested).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSGDEF_SEPARATOR = "=" * 80
_TYPE_RE = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(msg|action|srv)/([A-Za-z][A-Za-z0-9_]*)$")
_ACTION_PARTS = ("Goal", "Result", "Feedback")
# A type graph deeper or wider than this is certainly a loop in our resolution, not a real interface.
_MAX_RESOLVE_STEPS = 2000


class UnknownMessageTypeError(LookupError):
    """No interface definition was found for a message type."""


class InvalidMessageTypeError(ValueError):
    """A message type name is not of the form `pkg/msg/Name` (or `pkg/action/Name_Part`)."""


def split_type_name(msgtype: str) -> tuple[str, str, str]:
    """`'std_msgs/msg/Header'` -> `('std_msgs', 'msg', 'Header')`; rejects malformed names."""
    m = _TYPE_RE.match(msgtype)
    if m is None:
        raise InvalidMessageTypeError(
            f"invalid message type {msgtype!r}: expected 'package/msg/Name' or 'package/action/Name_Part'"
        )
    return m.group(1), m.group(2), m.group(3)


def normalize_type_name(msgtype: str) -> str:
    """Accept the short ROS 1 style `'std_msgs/Header'` too (as `ros2 topic pub` does)."""
    parts = msgtype.strip().split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    split_type_name(msgtype)
    return msgtype


def default_share_dirs() -> list[Path]:
    """`<prefix>/share` for every prefix of AMENT_PREFIX_PATH, in order (overlays first)."""
    dirs: list[Path] = []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            share = Path(prefix) / "share"
            if share.is_dir() and share not in dirs:
                dirs.append(share)
    return dirs


def _short_name(msgtype: str) -> str:
    """Name as written inside ros2msg text: `pkg/Name` for messages, the full `pkg/action/Name_Part` for
    action structures (rosbags then recomputes the same RIHS01 from the schema; rosidl's .msg grammar, used
    by mcap_ros2, rejects action structure names whatever we write: their names contain `_`)."""
    pkg, kind, name = split_type_name(msgtype)
    return f"{pkg}/{name}" if kind == "msg" else msgtype


def _referenced_types(fields: Iterable[tuple[str, Any]]) -> list[str]:
    """Complex (non-primitive) type names referenced by a rosbags field list."""
    out: list[str] = []
    for _name, desc in fields:
        kind, arg = desc
        if kind == Nodetype.NAME:
            out.append(str(arg))
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            sub, _count = arg
            if sub[0] == Nodetype.NAME:
                out.append(str(sub[1]))
    return out


class TypeRegistry:
    """A rosbags typestore that learns interface types from their files when first asked about them."""

    def __init__(self, search_dirs: Sequence[Path] | None = None) -> None:
        self.store: Typestore = get_typestore(Stores.ROS2_JAZZY)
        self._dirs: list[Path] = list(search_dirs) if search_dirs is not None else default_share_dirs()

    @property
    def search_dirs(self) -> tuple[Path, ...]:
        return tuple(self._dirs)

    def knows(self, msgtype: str) -> bool:
        try:
            self.ensure(msgtype)
        except (UnknownMessageTypeError, InvalidMessageTypeError):
            return False
        return True

    def ensure(self, msgtype: str) -> None:
        """Register `msgtype` and every type it references; raises UnknownMessageTypeError naming the gap."""
        if msgtype in self.store.fielddefs:
            return
        pending = [msgtype]
        loaded: dict[str, tuple[list[object], list[tuple[str, tuple[object, object]]]]] = {}
        for _ in range(_MAX_RESOLVE_STEPS):
            if not pending:
                break
            typ = pending.pop()
            if typ in self.store.fielddefs or typ in loaded:
                continue
            try:
                defs = self._load(typ)
            except UnknownMessageTypeError as exc:
                if typ != msgtype:
                    raise UnknownMessageTypeError(
                        f"{msgtype}: needs {typ}, which is unknown ({exc})"
                    ) from None
                raise
            loaded.update(defs)  # type: ignore[arg-type]
            for fields in (d[1] for d in defs.values()):
                pending.extend(t for t in _referenced_types(fields) if t not in self.store.fielddefs)
        else:
            raise UnknownMessageTypeError(
                f"{msgtype}: type graph did not resolve in {_MAX_RESOLVE_STEPS} steps"
            )
        self.store.register(loaded)  # type: ignore[arg-type]

    def _find_file(self, pkg: str, kind: str, name: str) -> Path | None:
        for d in self._dirs:
            p = d / pkg / kind / f"{name}.{kind}"
            if p.is_file():
                return p
        return None

    def _load(self, msgtype: str) -> dict[str, Any]:
        pkg, kind, name = split_type_name(msgtype)
        if kind == "msg":
            path = self._find_file(pkg, "msg", name)
            if path is None:
                raise UnknownMessageTypeError(
                    f"no {pkg}/msg/{name}.msg under {[str(d) for d in self._dirs]} (is the package built "
                    f"and the environment sourced?)"
                )
            return dict(get_types_from_msg(path.read_text(encoding="utf-8"), msgtype))
        if kind == "action":
            return self._load_action(pkg, name)
        raise UnknownMessageTypeError(f"{msgtype}: service types are not recorded (no topic carries them)")

    def _load_action(self, pkg: str, part_name: str) -> dict[str, Any]:
        base, _, part = part_name.rpartition("_")
        if not base or part not in (*_ACTION_PARTS, "FeedbackMessage"):
            raise UnknownMessageTypeError(
                f"{pkg}/action/{part_name}: not one of the action's topic structures"
            )
        path = self._find_file(pkg, "action", base)
        if path is None:
            raise UnknownMessageTypeError(
                f"no {pkg}/action/{base}.action under {[str(d) for d in self._dirs]}"
            )
        sections = re.split(r"^---[ \t]*$", path.read_text(encoding="utf-8"), flags=re.MULTILINE)
        if len(sections) != 3:
            raise UnknownMessageTypeError(
                f"{path}: expected 3 sections separated by '---', found {len(sections)}"
            )
        out: dict[str, Any] = {}
        for section, sub in zip(sections, _ACTION_PARTS):
            # Parse as a msg of the same package so that bare names (e.g. `Fruit`) resolve to pkg/msg/.
            as_msg = f"{pkg}/msg/{base}_{sub}"
            out[f"{pkg}/action/{base}_{sub}"] = get_types_from_msg(section, as_msg)[as_msg]
        fb_msg = f"{pkg}/action/{base}_FeedbackMessage"
        out.update(
            get_types_from_msg(
                f"unique_identifier_msgs/UUID goal_id\n{pkg}/action/{base}_Feedback feedback\n", fb_msg
            )
        )
        return out

    def rihs01(self, msgtype: str) -> str:
        """RIHS01 type hash (what rclpy reports as `topic_type_hash`)."""
        self.ensure(msgtype)
        return str(self.store.hash_rihs01(msgtype))

    def msgdef(self, msgtype: str) -> str:
        """Self-contained ros2msg definition: the type, then `MSG: <dep>` sections (rosbag2's MCAP schema)."""
        self.ensure(msgtype)
        deps: list[str] = []
        stack = [msgtype]
        for _ in range(_MAX_RESOLVE_STEPS):
            if not stack:
                break
            typ = stack.pop(0)
            for ref in _referenced_types(self.store.fielddefs[typ][1]):
                if ref != msgtype and ref not in deps:
                    deps.append(ref)
                    stack.append(ref)
        parts = [self._definition_text(msgtype)]
        parts.extend(f"{MSGDEF_SEPARATOR}\nMSG: {_short_name(d)}\n{self._definition_text(d)}" for d in deps)
        return "".join(parts)

    def _definition_text(self, msgtype: str) -> str:
        consts, fields = self.store.fielddefs[msgtype]
        lines = [f"{typ} {name}={value}" for name, typ, value in consts]
        for name, desc in fields:
            if name == "structure_needs_at_least_one_member":
                continue
            lines.append(f"{_field_type_text(desc)} {name}")
        return "\n".join(lines) + "\n"


def _field_type_text(desc: Any) -> str:
    kind, arg = desc
    if kind == Nodetype.BASE:
        typ, bound = arg
        return f"string<={bound}" if typ == "string" and bound else str(typ)
    if kind == Nodetype.NAME:
        return _short_name(str(arg))
    sub, count = arg
    inner = _field_type_text(sub)
    if kind == Nodetype.ARRAY:
        return f"{inner}[{count}]"
    return f"{inner}[<={count}]" if count else f"{inner}[]"
