"""A synthetic parallel-jaw gripper (Robotiq-2F-85-like in spirit, plain boxes): one motor, five mimic joints.

    base ── left_outer_knuckle (finger_joint, actuated) ── left_outer_finger (fixed)
         │      └─ left_inner_finger (mimic −1: stays parallel) ── left_inner_finger_pad (fixed)
         ├─ left_inner_knuckle (mimic +1)
         ├─ right_outer_knuckle (mimic +1) ── right_outer_finger ── right_inner_finger (mimic −1) ── pad
         └─ right_inner_knuckle (mimic +1)

The jaws close along x (left at −x, right at +x), pads are `PAD` wide along y, the gripper points up +z.
Turning the outer knuckle by θ moves the pad's face to |x| = KNUCKLE_X − OUTER_LEN sin θ − PAD_REACH with
the pad upright, so a sphere of radius r centred between the jaws is touched at sin θ = (KNUCKLE_X −
PAD_REACH − r) / OUTER_LEN, and its equator height must lie on the pad (`pad_z_range`).
"""

from __future__ import annotations

import math

KNUCKLE_X = 0.045  # m, outer knuckle joints at x = ±KNUCKLE_X, z = BASE_TOP
INNER_KNUCKLE_X = 0.028  # m, inner knuckle joints
BASE_TOP = 0.05  # m
OUTER_LEN = 0.05  # m, outer knuckle joint -> inner finger joint
PAD = (0.006, 0.022, 0.03)  # m, pad box (x thickness, y width, z height)
PAD_OFFSET = (0.007, 0.022)  # m, pad centre from the inner finger joint: inward, up
PAD_REACH = PAD_OFFSET[0] + PAD[0] / 2  # m, pad face from the inner finger joint's axis
UPPER = 0.8  # rad, finger_joint range [0, UPPER]


def _box(name: str, size, xyz, mass: float) -> str:
    a, b, c = size
    ixx, iyy, izz = (mass / 12 * (b * b + c * c), mass / 12 * (a * a + c * c), mass / 12 * (a * a + b * b))
    g = f'<geometry><box size="{a} {b} {c}"/></geometry>'
    o = f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/>'
    return (
        f'<link name="{name}"><inertial>{o}<mass value="{mass}"/><inertia ixx="{ixx:.3e}" ixy="0" ixz="0" '
        f'iyy="{iyy:.3e}" iyz="0" izz="{izz:.3e}"/></inertial><visual>{o}{g}</visual>'
        f"<collision>{o}{g}</collision></link>"
    )


def _joint(name, parent, child, xyz, axis=None, mimic=None, kind="revolute") -> str:
    body = f'<parent link="{parent}"/><child link="{child}"/><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}"/>'
    if kind == "revolute":
        body += f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
        lo, hi = (-UPPER, 0.0) if mimic and mimic[1] < 0 else (0.0, UPPER)
        body += f'<limit lower="{lo}" upper="{hi}" effort="5" velocity="2"/>'
        if mimic:
            body += f'<mimic joint="{mimic[0]}" multiplier="{mimic[1]}" offset="0"/>'
    return f'<joint name="{name}" type="{kind}">{body}</joint>'


def _side(side: str) -> tuple[list[str], list[str]]:
    s = -1.0 if side == "left" else 1.0
    axis = (0, -s, 0)  # +θ turns the jaw's top toward x = 0
    src = "finger_joint"
    links = [
        _box(f"{side}_outer_knuckle", (0.01, 0.02, 0.015), (0, 0, 0.0075), 0.02),
        _box(f"{side}_outer_finger", (0.008, 0.02, OUTER_LEN), (0, 0, OUTER_LEN / 2), 0.03),
        _box(f"{side}_inner_finger", (0.008, 0.02, 0.04), (0, 0, 0.02), 0.02),
        _box(f"{side}_inner_finger_pad", PAD, (0, 0, 0), 0.01),
        _box(f"{side}_inner_knuckle", (0.006, 0.02, 0.03), (0, 0, 0.015), 0.015),
    ]
    outer = f"{side}_outer_knuckle_joint" if side == "right" else src
    joints = [
        _joint(
            outer,
            "base",
            f"{side}_outer_knuckle",
            (s * KNUCKLE_X, 0, BASE_TOP),
            axis,
            None if side == "left" else (src, 1.0),
        ),
        _joint(f"{side}_outer_finger_joint", f"{side}_outer_knuckle", f"{side}_outer_finger", (0, 0, 0), kind="fixed"),
        _joint(
            f"{side}_inner_finger_joint",
            f"{side}_outer_finger",
            f"{side}_inner_finger",
            (0, 0, OUTER_LEN),
            axis,
            (src, -1.0),
        ),
        _joint(
            f"{side}_pad_joint",
            f"{side}_inner_finger",
            f"{side}_inner_finger_pad",
            (-s * PAD_OFFSET[0], 0, PAD_OFFSET[1]),
            kind="fixed",
        ),
        _joint(
            f"{side}_inner_knuckle_joint",
            "base",
            f"{side}_inner_knuckle",
            (s * INNER_KNUCKLE_X, 0, BASE_TOP),
            axis,
            (src, 1.0),
        ),
    ]
    return links, joints


def gripper_urdf() -> str:
    """The gripper's URDF text (links in the Robotiq file's order: each side's knuckle chain, then its pad)."""
    links = [_box("base", (0.12, 0.04, BASE_TOP), (0, 0, BASE_TOP / 2), 0.3)]
    joints: list[str] = []
    for side in ("left", "right"):
        side_links, side_joints = _side(side)
        links += side_links
        joints += side_joints
    return '<robot name="gripper2f">' + "".join(links + joints) + "</robot>"


def touch_angle(radius: float, dx: float = 0.0) -> float:
    """finger_joint angle (rad) at which the nearer pad's face touches a sphere centred at x = dx."""
    return math.asin((KNUCKLE_X - PAD_REACH - radius - abs(dx)) / OUTER_LEN)


def pad_z_range(theta: float) -> tuple[float, float]:
    """Heights (m) the pad face spans at angle θ."""
    z = BASE_TOP + OUTER_LEN * math.cos(theta) + PAD_OFFSET[1]
    return z - PAD[2] / 2, z + PAD[2] / 2
