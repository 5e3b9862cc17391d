"""Evaluation and run control, over recorded bags and the running graph (never part of the robot's graph).

- `analysis`: offline metrics of a recorded run (reads bags, no ROS graph); `evaluate`: the report
  (scripts/evaluate.sh).
- `bench`: the benchmarks (scripts/bench.sh NAME), each writing results/NAME/.
- `harvest_run`: drives one harvest from the terminal (scripts/harvest.sh); `scenario_map`: the aisle map
  a planner is given; `calibrate_stereo_range`: fits the stereo range correction.
- `paths`: where outputs go (bags/, log/, results/ under the run root); `domain`: claiming a private
  ROS_DOMAIN_ID for a run's lifetime.
"""
