"""Recorder, player and ros2 CLI fallback for pip-only installs."""
