"""Chassis planner and harvest manager."""
