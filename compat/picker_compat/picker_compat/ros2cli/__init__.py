"""A fallback `ros2` command for pip-only installs (no ros2cli on PyPI), with the genuine verbs' syntax and
output format for the verbs this project needs. `scripts/env.sh` puts it on PATH only when no genuine
`ros2` is installed; a stock Jazzy install keeps its own.
"""
