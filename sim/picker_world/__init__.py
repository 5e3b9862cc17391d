"""PyBullet greenhouse world, robot description and scenarios (pure Python, no rclpy).

Modules: world (World: the simulator API, a facade over engine, robot, gripper, fruit, fruit_bin, lod,
scenery, cameras, frames, view_placement and state; see its docstring), scenarios (package: seeded YAML
scenarios), robot_config (config/robot.yaml), urdf (the robot's URDF), meshes (OBJ writers), the
sim_bridge node's pure side: bridge_params (its parameters), bridge_core (commands, pacing, what to
publish), bridge (watchdogs, command checks, trajectories, rate gates, pacer); errors.
"""
