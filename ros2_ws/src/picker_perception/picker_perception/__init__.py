"""Global perception nodes: stereo ripeness/ranging and fixed-camera depth."""
