"""The benchmarks: one module per `scripts/bench.sh NAME` (sim, stereo, depth, servo, servo_paper, grasp,
harvest, record, all), each printing one JSON line with --json and writing results/NAME/ (`common`).
`perception_scenes` and `load_publisher` are shared scene set-up and synthetic load, not benchmarks."""
