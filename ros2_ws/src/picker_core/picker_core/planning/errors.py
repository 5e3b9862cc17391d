"""Exceptions of the planning package (pure, no rclpy)."""

from __future__ import annotations


class PlanningError(ValueError):
    """Invalid planning input or configuration; the message names the offending value."""


class PlanningConfigError(PlanningError):
    """A planning parameter is out of range or inconsistent with another one."""
