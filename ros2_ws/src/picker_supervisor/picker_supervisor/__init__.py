"""Process supervision of the picker graph (see supervisor_node)."""
