"""URDF of the picker robot, generated from RobotConfig (config/robot.yaml).

Kinematic tree (URDF joint value == Shi's D-H joint variable, so sim FK equals D-H eq. 3 exactly):

    base_link (chassis centre on the ground, x forward, y left, z up; wheels are visuals only)
      lift_joint      prismatic +z, origin lift.origin_xyz                   -> lift_link
      arm_base_fixed  fixed, origin arm.base_offset_xyz (axes = base_link)  -> arm_base_link  (D-H frame 0)
      waist_joint     revolute about z0 (theta1, zero = +x)                  -> waist_link
      shoulder_joint  origin (0, 0, d1), rpy (pi/2, 0, 0): alpha1 = 90 deg   -> shoulder_link (theta2)
      elbow_joint     origin (a2, 0, 0)                                       -> elbow_link    (theta3)
      wrist_joint     origin (a3, 0, 0)                                       -> wrist_link    (theta4)
      tool_fixed      origin (a4 + palm_offset, 0, 0)                         -> tool_link     (D-H frame 4)
      finger_left_joint / finger_right_joint: prismatic, closing across the approach axis.

tool_link: origin = palm centre; +x = approach axis (D-H x4); +y lies in the arm's vertical plane (up when
the tool is horizontal); +z = the finger closing axis. finger_left sits at -z (left of the approach axis
when looking along it with +y up), finger_right at +z; joint value 0 = open .. finger_travel = closed.
The bin is part of base_link (BIN_* constants; not yet in robot.yaml).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from picker_world.robot_config import RobotConfig

# Bin on the chassis rear, in base_link (m). Not in robot.yaml yet: only the sim and drop poses use it.
BIN_CENTER_XY: tuple[float, float] = (-0.22, 0.0)
BIN_SIZE_XYZ: tuple[float, float, float] = (0.24, 0.40, 0.15)  # inner length, width, wall height
BIN_WALL = 0.01
# Finger geometry (m): length along the approach axis, height along tool y, thickness along tool z.
FINGER_LENGTH = 0.09
FINGER_HEIGHT = 0.03
FINGER_THICKNESS = 0.01
PALM_DEPTH = 0.03  # palm box behind the palm face (x in [-PALM_DEPTH, 0] of tool_link)

_COLOURS = {
    "chassis": (0.25, 0.28, 0.32, 1.0),
    "wheel": (0.08, 0.08, 0.08, 1.0),
    "mast": (0.6, 0.6, 0.62, 1.0),
    "arm": (0.85, 0.85, 0.88, 1.0),
    "joint": (0.15, 0.2, 0.45, 1.0),
    "finger": (0.2, 0.2, 0.22, 1.0),
    "camera": (0.05, 0.05, 0.05, 1.0),
    "bin": (0.2, 0.35, 0.65, 1.0),
}


def bin_interior_bounds(
    chassis_top_z: float,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(lower, upper) corners of the bin's inner volume in base_link (m)."""
    cx, cy = BIN_CENTER_XY
    lx, ly, lz = BIN_SIZE_XYZ
    return (cx - lx / 2, cy - ly / 2, chassis_top_z), (cx + lx / 2, cy + ly / 2, chassis_top_z + lz)


def _v(xs: Sequence[float]) -> str:
    return " ".join(f"{x:.6g}" for x in xs)


def _box(
    size: Sequence[float],
    xyz: Sequence[float],
    colour: str,
    rpy: Sequence[float] = (0, 0, 0),
    collision: bool = True,
) -> str:
    geo = f'<geometry><box size="{_v(size)}"/></geometry>'
    org = f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'
    out = f'<visual>{org}{geo}<material name="{colour}"/></visual>'
    if collision:
        out += f"<collision>{org}{geo}</collision>"
    return out


def _cyl(
    radius: float,
    length: float,
    xyz: Sequence[float],
    colour: str,
    rpy: Sequence[float] = (0, 0, 0),
    collision: bool = False,
) -> str:
    geo = f'<geometry><cylinder radius="{radius:.6g}" length="{length:.6g}"/></geometry>'
    org = f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'
    out = f'<visual>{org}{geo}<material name="{colour}"/></visual>'
    if collision:
        out += f"<collision>{org}{geo}</collision>"
    return out


def _inertial(mass: float, xyz: Sequence[float] = (0, 0, 0), i: float = 1e-3) -> str:
    return (
        f'<inertial><origin xyz="{_v(xyz)}"/><mass value="{mass:.6g}"/>'
        f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def _link(name: str, body: str, inertial: str) -> str:
    return f'<link name="{name}">{inertial}{body}</link>'


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: Sequence[float],
    rpy: Sequence[float] = (0, 0, 0),
    axis: Sequence[float] = (0, 0, 1),
    limits: tuple[float, float] | None = None,
    effort: float = 0.0,
    velocity: float = 0.0,
) -> str:
    out = (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>'
    )
    if kind != "fixed":
        out += f'<axis xyz="{_v(axis)}"/>'
    if limits is not None:
        out += (
            f'<limit lower="{limits[0]:.6g}" upper="{limits[1]:.6g}" effort="{effort:.6g}" '
            f'velocity="{velocity:.6g}"/>'
        )
    return out + "</joint>"


def robot_urdf(cfg: RobotConfig) -> str:
    """The robot's URDF text (one string; PyBullet loads it from a temporary file)."""
    ch, lift, arm, gr = cfg.chassis, cfg.lift, cfg.arm, cfg.gripper
    top = ch.wheel_radius + ch.height
    z_mid = ch.wheel_radius + ch.height / 2
    base = _box((ch.length, ch.width, ch.height), (0, 0, z_mid), "chassis")
    for sx in (1, -1):
        for sy in (1, -1):
            base += _cyl(
                ch.wheel_radius,
                0.05,
                (sx * ch.length * 0.35, sy * (ch.width / 2 + 0.03), ch.wheel_radius),
                "wheel",
                rpy=(math.pi / 2, 0, 0),
            )
    # Lift mast (in front of the carriage: the arm swings over the bin behind it) and the fixed-camera mast:
    # visuals only.
    mast_h = lift.origin_xyz[2] + lift.range[1] + 0.25 - top
    base += _box(
        (0.05, 0.08, mast_h),
        (lift.origin_xyz[0] + 0.06, lift.origin_xyz[1], top + mast_h / 2),
        "mast",
        collision=False,
    )
    fx, fy, fz = cfg.fixed_camera.xyz_in_base_link
    # The fixed camera's mast stands at the chassis edge (not below the camera) so that it stays out of the
    # stereo pair's and the hand camera's view; a bar above the camera body reaches it.
    my = -(ch.width / 2 - 0.02)
    base += _box(
        (0.03, 0.03, fz + 0.045 - top), (fx - 0.03, my, top + (fz + 0.045 - top) / 2), "mast", collision=False
    )
    base += _box((0.03, abs(fy - my), 0.02), (fx - 0.03, (fy + my) / 2, fz + 0.035), "mast", collision=False)
    base += _box((0.04, 0.10, 0.05), (fx - 0.03, fy, fz), "camera", collision=False)
    # Bin: floor on the chassis top plus four walls (collisions: released fruit land in it).
    bx, by = BIN_CENTER_XY
    lx, ly, lz = BIN_SIZE_XYZ
    w = BIN_WALL
    base += _box((lx + 2 * w, ly + 2 * w, w), (bx, by, top + w / 2), "bin")
    base += _box((w, ly + 2 * w, lz), (bx - lx / 2 - w / 2, by, top + lz / 2), "bin")
    base += _box((w, ly + 2 * w, lz), (bx + lx / 2 + w / 2, by, top + lz / 2), "bin")
    base += _box((lx, w, lz), (bx, by - ly / 2 - w / 2, top + lz / 2), "bin")
    base += _box((lx, w, lz), (bx, by + ly / 2 + w / 2, top + lz / 2), "bin")

    st = cfg.stereo
    sx0, sy0, sz0 = (arm.base_offset_xyz[i] + st.offset_from_arm_base_xyz[i] for i in range(3))
    lift_body = _box((0.14, 0.14, 0.02), (0, 0, -0.01), "mast", collision=False)
    # Stereo bar: a beam from the carriage to the camera body, which sits behind the optical centres.
    lift_body += _box((sx0 - 0.04, 0.03, 0.02), ((sx0 - 0.04) / 2, 0, sz0 - 0.03), "mast", collision=False)
    lift_body += _box((0.03, st.baseline + 0.05, 0.03), (sx0 - 0.02, sy0, sz0), "camera", collision=False)

    links = [
        _link("base_link", base, _inertial(0.0)),
        _link("lift_link", lift_body, _inertial(2.0)),
        _link("arm_base_link", _cyl(0.05, 0.03, (0, 0, -0.015), "joint"), _inertial(0.5)),
        _link(
            "waist_link",
            _cyl(0.04, arm.d1, (0, 0, arm.d1 / 2), "joint", collision=True),
            _inertial(0.8, (0, 0, arm.d1 / 2)),
        ),
        _link(
            "shoulder_link",
            _box((arm.a2, 0.05, 0.05), (arm.a2 / 2, 0, 0), "arm"),
            _inertial(0.8, (arm.a2 / 2, 0, 0)),
        ),
        _link(
            "elbow_link",
            _box((arm.a3, 0.045, 0.045), (arm.a3 / 2, 0, 0), "arm"),
            _inertial(0.6, (arm.a3 / 2, 0, 0)),
        ),
        _link(
            "wrist_link",
            _box((arm.a4 - PALM_DEPTH, 0.04, 0.04), ((arm.a4 - PALM_DEPTH) / 2, 0, 0), "arm"),
            _inertial(0.3, (arm.a4 / 2, 0, 0)),
        ),
        _link(
            "tool_link",
            _box((PALM_DEPTH, 0.06, gr.open_gap + 2 * FINGER_THICKNESS), (-PALM_DEPTH / 2, 0, 0), "joint"),
            _inertial(0.2, (-PALM_DEPTH / 2, 0, 0)),
        ),
    ]
    for name, side in (("finger_left_link", -1.0), ("finger_right_link", 1.0)):
        links.append(
            _link(
                name,
                _box(
                    (FINGER_LENGTH, FINGER_HEIGHT, FINGER_THICKNESS),
                    (FINGER_LENGTH / 2, 0, side * FINGER_THICKNESS / 2),
                    "finger",
                ),
                _inertial(0.05, (FINGER_LENGTH / 2, 0, 0), 1e-5),
            )
        )
    spd = arm.max_joint_speed
    joints = [
        _joint(
            "lift_joint",
            "prismatic",
            "base_link",
            "lift_link",
            lift.origin_xyz,
            limits=lift.range,
            effort=3000,
            velocity=spd[0],
        ),
        _joint("arm_base_fixed", "fixed", "lift_link", "arm_base_link", arm.base_offset_xyz),
        _joint(
            "waist_joint",
            "revolute",
            "arm_base_link",
            "waist_link",
            (0, 0, 0),
            limits=arm.waist_range,
            effort=300,
            velocity=spd[1],
        ),
        _joint(
            "shoulder_joint",
            "revolute",
            "waist_link",
            "shoulder_link",
            (0, 0, arm.d1),
            (math.pi / 2, 0, 0),
            limits=arm.shoulder_range,
            effort=300,
            velocity=spd[2],
        ),
        _joint(
            "elbow_joint",
            "revolute",
            "shoulder_link",
            "elbow_link",
            (arm.a2, 0, 0),
            limits=arm.elbow_range,
            effort=300,
            velocity=spd[3],
        ),
        _joint(
            "wrist_joint",
            "revolute",
            "elbow_link",
            "wrist_link",
            (arm.a3, 0, 0),
            limits=arm.wrist_range,
            effort=300,
            velocity=spd[4],
        ),
        _joint("tool_fixed", "fixed", "wrist_link", "tool_link", (arm.a4 + gr.palm_offset, 0, 0)),
        _joint(
            "finger_left_joint",
            "prismatic",
            "tool_link",
            "finger_left_link",
            (0, 0, -gr.open_gap / 2),
            axis=(0, 0, 1),
            limits=(0.0, gr.finger_travel),
            effort=100,
            velocity=gr.finger_speed,
        ),
        _joint(
            "finger_right_joint",
            "prismatic",
            "tool_link",
            "finger_right_link",
            (0, 0, gr.open_gap / 2),
            axis=(0, 0, -1),
            limits=(0.0, gr.finger_travel),
            effort=100,
            velocity=gr.finger_speed,
        ),
    ]
    mats = "".join(f'<material name="{k}"><color rgba="{_v(c)}"/></material>' for k, c in _COLOURS.items())
    text = f'<?xml version="1.0"?><robot name="picker">{mats}{"".join(links)}{"".join(joints)}</robot>\n'
    # One element per line: PyBullet's parser rejects some valid single-line files of ~9 kB with
    # XML_ERROR_PARSING_ATTRIBUTE, none split into lines (tests/unit/test_world_urdf.py).
    return text.replace("><", ">\n<")
