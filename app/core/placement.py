"""Where to put an object in a hand that has no preset for it: clear of every link, on the closing side.

The grasp centre (the fingertips' centroid) is where an object belongs between closing fingers, but in a
flat open hand it lies inside the palm. `clear_placement` starts there and moves the object along the
side the fingers close toward (`closing_side`) until every hand shape is at least `clearance` away, so a
session never starts in penetration and closing from that pose reaches the object.
All positions are in the hand base frame (m).
"""

from __future__ import annotations

import math

import numpy as np

from app.core.closing import closing_directions
from app.core.contact import ContactScene, flexion_joints
from app.core.hand import HandModel
from app.core.kinematics import Kinematics, kinematics
from app.core.objects import GraspObject

CLEARANCE = 0.003  # m, smallest gap between the placed object and any hand shape
MIN_STEP = 5e-4  # m, smallest move while clearing
MAX_TRAVEL = 1.0  # m, give up (and return the last position) after moving this far
BALANCED = 0.3  # |Σ v| / Σ |v| below which the fingers' closing motions cancel (they close onto an axis)


def grasp_centre(kin: Kinematics) -> np.ndarray:
    """(3,) the fingertips' centroid, m (the base origin for a hand without fingers)."""
    tips = [kin.tip(f.name) for f in kin.hand.fingers]
    return np.mean(tips, axis=0) if tips else np.zeros(3)


def closing_side(kin: Kinematics) -> np.ndarray:
    """(3,) unit direction the fingertips move in as the fingers close (the palm's front), hand base frame.

    The sum of every flexion joint's fingertip velocity in its closing direction. Where those motions
    cancel (fingers around a circle closing onto its axis), the direction from the palm — the hand base
    origin — to the grasp centre, which for such hands is the side the fingers stand on.
    """
    hand = kin.hand
    signs = [d.direction for d in closing_directions(hand)]
    total, size = np.zeros(3), 0.0
    for f in hand.fingers:
        J = kin.point_jacobian(f"{f.name}/tip")
        for i in flexion_joints(hand, f.name, kin.q):
            v = signs[i] * J[:, i]
            total += v
            size += float(np.linalg.norm(v))
    if size > 0.0 and np.linalg.norm(total) >= BALANCED * size:
        return total / np.linalg.norm(total)
    away = grasp_centre(kin)
    length = float(np.linalg.norm(away))
    return away / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])


def min_gap(hand: HandModel, obj: GraspObject, q: np.ndarray | None = None) -> float:
    """m, the smallest signed distance of any hand shape to `obj` at `q` (default neutral); < 0 penetrating."""
    kin = kinematics(hand, hand.q_neutral if q is None else hand.check_q(q, clip=True))
    gaps = [g for g in ContactScene(hand, obj.geometry).gaps(kin, obj) if not math.isnan(g)]
    return min(gaps, default=math.inf)


def clear_placement(
    hand: HandModel,
    obj: GraspObject,
    q: np.ndarray | None = None,
    *,
    clearance: float = CLEARANCE,
    scene: ContactScene | None = None,
) -> np.ndarray:
    """(3,) a position for `obj` (its orientation kept) with every hand shape at least `clearance` (m) away
    at configuration `q` (default neutral): the grasp centre, moved along the closing side until clear."""
    q = hand.q_neutral if q is None else hand.check_q(q, clip=True)
    kin = kinematics(hand, q)
    if scene is None or scene.hand is not hand or scene.geometry is not obj.geometry:
        scene = ContactScene(hand, obj.geometry)
    p, n = grasp_centre(kin), closing_side(kin)
    T = np.array(obj.T_world_object, dtype=float)
    travelled = 0.0
    while True:
        T[:3, 3] = p
        gaps = [g for g in scene.gaps(kin, obj.with_pose(T)) if not math.isnan(g)]
        shortfall = clearance - min(gaps, default=math.inf)
        if shortfall <= 0.0 or travelled >= MAX_TRAVEL:
            return p
        step = max(shortfall, MIN_STEP)
        p, travelled = p + step * n, travelled + step
