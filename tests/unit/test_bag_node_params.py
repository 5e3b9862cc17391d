"""The recorder's and player's command lines become the same parameter overrides as `-p NAME:=VALUE`, and
every override names a declared parameter whose checks accept it (picker_bag.node_params, no rclpy)."""

from __future__ import annotations

import pytest
from picker_bag.node_params import (
    PlayerParams,
    RecorderParams,
    player_overrides,
    recorder_overrides,
    split_list,
)
from picker_core.params import ParameterError, validate


def test_recorder_command_line() -> None:
    over = recorder_overrides(["/a", "b", "-o", "bags/x", "--exclude", "^/rosout$", "--overwrite",
                               "--max-bag-size-mb", "4.5", "--use-sim-time"])
    assert over == [("output", "bags/x"), ("all_topics", False), ("topics", "/a,b"), ("exclude", "^/rosout$"),
                    ("overwrite", True), ("max_bag_mb", 4.5), ("use_sim_time", True)]
    assert recorder_overrides(["--all", "/a"]) == []  # --all wins over a topic list
    cfg = validate(RecorderParams, {k: v for k, v in over if k != "use_sim_time"})  # rclpy's own parameter
    assert cfg.max_bag_mb == 4.5 and not cfg.all_topics


def test_player_command_line() -> None:
    over = player_overrides(["bags/x", "-r", "2", "--loop", "--topics", "/a", "/b", "--start", "1.5",
                             "--wait-for", "/a", "--wait-timeout", "5", "--step", "--no-clock", "--clock-rate", "50"])
    assert dict(over) == {"bag": "bags/x", "rate": 2.0, "loop": True, "topics": "/a,/b", "start_s": 1.5,
                          "wait_for": "/a", "wait_timeout_s": 5.0, "step": True, "clock": False,
                          "clock_rate_hz": 50.0}
    cfg = validate(PlayerParams, dict(over))
    assert split_list(cfg.topics) == ("/a", "/b")
    with pytest.raises(ParameterError, match="rate"):
        validate(PlayerParams, dict(player_overrides(["bags/x", "-r", "500"])))


def test_split_list_drops_blanks() -> None:
    assert split_list(" /a, ,/b ,") == ("/a", "/b")
    assert split_list("") == ()
