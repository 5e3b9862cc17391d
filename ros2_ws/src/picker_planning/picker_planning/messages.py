"""Message conversion for chassis_planner: ROS messages to the manager's plain values and back."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped, Quaternion, TwistStamped
from nav_msgs.msg import Path as PathMsg
from numpy.typing import NDArray
from picker_core.planning.cruise import Leg, Pose2D, path_poses
from picker_core.planning.harvest import PickRequest
from picker_interfaces.action import Pick
from picker_interfaces.msg import Fruit, FruitArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

# A lift or waist move takes its distance at the joint's speed limit, with this margin (the controller
# must not fall behind the trajectory), and at least MIN_MOVE_S.
MOVE_TIME_MARGIN = 1.1
MIN_MOVE_S = 0.1


def stamp_s(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def yaw_of(q: Quaternion) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def fruit_fields(msg: FruitArray) -> tuple[NDArray[np.float64], list[int], list[float], list[float], list[float]]:
    """(positions N x 3, stages, ripeness, confidence, diameter) of a FruitArray."""
    f = msg.fruits
    pos = np.array([[x.position.x, x.position.y, x.position.z] for x in f], dtype=float).reshape(-1, 3)
    return (pos, [int(x.stage) for x in f], [float(x.ripeness) for x in f], [float(x.confidence) for x in f],
            [float(x.diameter) for x in f])


def pose_stamped(pose: Pose2D, frame: str, stamp: Time) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y = pose.x, pose.y
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(pose.yaw / 2), math.cos(pose.yaw / 2)
    return msg


def path_msg(legs: Sequence[Leg], frame: str, stamp: Time) -> PathMsg:
    msg = PathMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.poses = [pose_stamped(p, frame, stamp) for p in path_poses(legs)]
    return msg


def twist(v: float, w: float, frame: str, stamp: Time) -> TwistStamped:
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.twist.linear.x = float(v)
    msg.twist.angular.z = float(w)
    return msg


def lift_trajectory(target: float, waist: float | None, lift_now: float | None, waist_now: float | None,
                    max_speed: Sequence[float], stamp: Time) -> JointTrajectory:
    """Lift (m) alone, or lift and waist (rad) of the folded arm (a pre-move), timed by the joints' speed
    limits (`max_speed`: lift, waist, ...); a joint whose position is unknown is timed for a long move."""
    travel = abs(target - lift_now) if lift_now is not None else 1.0
    duration = max(MIN_MOVE_S, MOVE_TIME_MARGIN * travel / max_speed[0])
    names, positions = ["lift_joint"], [float(target)]
    if waist is not None:
        turn = abs(waist - waist_now) if waist_now is not None else math.pi
        duration = max(duration, MOVE_TIME_MARGIN * turn / max_speed[1])
        names.append("waist_joint")
        positions.append(float(waist))
    point = JointTrajectoryPoint(positions=positions,
                                 time_from_start=Duration(sec=int(duration), nanosec=int((duration % 1.0) * 1e9)))
    msg = JointTrajectory(joint_names=names, points=[point])
    msg.header.stamp = stamp
    return msg


def pick_goal(req: PickRequest, frame: str, stamp: Time) -> Pick.Goal:
    goal = Pick.Goal()
    goal.header.stamp = stamp
    goal.header.frame_id = frame
    goal.target = Fruit(id=req.fruit_id, diameter=float(req.diameter), ripeness=float(req.ripeness),
                        stage=Fruit.RIPE, confidence=float(req.confidence), source=req.source)
    goal.target.position.x, goal.target.position.y, goal.target.position.z = req.position_base
    return goal
