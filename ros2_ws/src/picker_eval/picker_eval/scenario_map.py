"""The greenhouse map a planner is given for a scenario (aisle centre lines and x extent), as ROS args.

This is prior knowledge a grower has (the layout of the rows), read from the scenario's geometry
parameters only — never from the simulated fruit positions.
Usage: python -m picker_eval.scenario_map --scenario NAME [--overrides YAML]
prints:  -p aisle_centres_y:=[...] -p aisle_x_range:=[x0,x1]
"""

from __future__ import annotations

import argparse
import sys

import yaml

# The planner's first survey must see fruit from 1.05 m ahead of the arm base (chassis_planner.yaml).
SURVEY_LEAD_M = 1.1


def aisle_map(scenario: str, overrides: dict | None) -> tuple[list[float], tuple[float, float]]:
    from picker_core.resources import config_dir
    from picker_core.robot_config import load_robot_config
    from picker_world.scenarios import load_scenario

    cfg_dir = config_dir()
    sc = load_scenario(scenario, 0, cfg_dir, load_robot_config(cfg_dir), overrides)
    p = sc.params
    centres = list(sc.aisle_centres_y) or [float(sc.robot.y)]
    if sc.kind == "greenhouse_tomato":
        x_range = (-SURVEY_LEAD_M, float(p["aisle_length"]) + SURVEY_LEAD_M)
    elif sc.kind == "citrus_tree":
        extent = (int(p["trees"]) - 1) * float(p["tree_spacing"])
        radius = float(p["canopy_radii"][0]) if "canopy_radii" in p else 0.65
        x_range = (-radius - SURVEY_LEAD_M, extent + radius + SURVEY_LEAD_M)
    else:  # lab rigs: fruit within the pick box around the robot's start
        x_range = (float(sc.robot.x) - 0.25 - SURVEY_LEAD_M, float(sc.robot.x) + 0.25 + SURVEY_LEAD_M)
    return [round(c, 4) for c in centres], (round(x_range[0], 4), round(x_range[1], 4))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="scenario_map")
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--overrides", default="")
    a = ap.parse_args(argv)
    try:
        over = yaml.safe_load(a.overrides) if a.overrides.strip() else None
        centres, (x0, x1) = aisle_map(a.scenario, over)
    except Exception as exc:  # noqa: BLE001 - one readable line for the shell script
        print(f"scenario_map: {exc}", file=sys.stderr)
        return 2
    print(f"-p aisle_centres_y:=[{','.join(map(str, centres))}] -p aisle_x_range:=[{x0},{x1}]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
