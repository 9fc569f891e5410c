"""Where to put an object in a hand that has no preset for it: clear of every link, where closing reaches it.

The grasp centre (the fingertips' centroid) is where an object belongs between closing fingers, but in a
flat open hand it lies inside the palm, and between two opposed fingers it may touch them. `clear_placement`
tries a few places clear of every hand shape by at least CLEARANCE: the grasp centre moved out along each of
`closing_sides`, the clear points of the line from the palm to the grasp centre (between the fingers), and
points of that line moved out along the first side (in front of a flat palm, nearer to it than the tips).
It closes the hand from each and keeps the one the most fingers touch, so a session never starts in
penetration and "Close until contact" grasps the object. All positions are in the hand base frame (m).
"""

from __future__ import annotations

import math

import numpy as np

from app.core.budget import checkpoint
from app.core.closing import closing_directions
from app.core.contact import ContactScene, close_until_contact, flexion_joints, shape_gaps
from app.core.hand import HandModel
from app.core.kinematics import Kinematics, kinematics
from app.core.objects import GraspObject

CLEARANCE = 0.003  # m, smallest gap between the placed object and any hand shape
MIN_STEP = 5e-4  # m, smallest move while clearing
MAX_TRAVEL = 1.0  # m, give up (and return the last position) after moving this far
BETWEEN = (0.4, 0.55, 0.7, 0.85)  # fractions of the way from the palm to the grasp centre tried as places
BALANCED = 0.3  # |Σ v| / Σ |v| below which the fingers' closing motions cancel (they close onto an axis)


def grasp_centre(kin: Kinematics) -> np.ndarray:
    """(3,) the fingertips' centroid, m (the base origin for a hand without fingers)."""
    tips = [kin.tip(f.name) for f in kin.hand.fingers]
    return np.mean(tips, axis=0) if tips else np.zeros(3)


def closing_sides(kin: Kinematics) -> list[np.ndarray]:
    """Unit directions (hand base frame) the object may be moved along, out of the hand, to clear it.

    First the fingertips' net closing motion (every flexion joint's fingertip velocity in its closing
    direction, summed: the palm's front for a flat hand), when it does not cancel; then the direction from
    the palm (the hand base origin) to the grasp centre (fingers around a circle, or opposed fingers, close
    onto that line); then the base's +z. `clear_placement` keeps the one from which closing touches most.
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
    candidates = []
    if size > 0.0 and np.linalg.norm(total) >= BALANCED * size:
        candidates.append(total / np.linalg.norm(total))
    away = grasp_centre(kin)
    if np.linalg.norm(away) > 1e-9:
        candidates.append(away / np.linalg.norm(away))
    candidates.append(np.array([0.0, 0.0, 1.0]))
    unique: list[np.ndarray] = []
    for n in candidates:
        if all(float(n @ m) < 0.999 for m in unique):
            unique.append(n)
    return unique


def min_gap(hand: HandModel, obj: GraspObject, q: np.ndarray | None = None) -> float:
    """m, the smallest signed distance of any hand shape to `obj` at `q` (default neutral); < 0 penetrating."""
    kin = kinematics(hand, hand.q_neutral if q is None else hand.check_q(q, clip=True))
    return min((g for g in shape_gaps(kin, obj) if not math.isnan(g)), default=math.inf)


def clear_placement(hand: HandModel, obj: GraspObject, q: np.ndarray | None = None) -> np.ndarray:
    """(3,) a position for `obj` (its orientation kept) with every hand shape at least CLEARANCE away at
    configuration `q` (default neutral): the grasp centre, moved out along one of `closing_sides` until
    clear. Of those, the one from which closing the hand touches the object with the most fingers wins
    (ties: the nearest to the grasp centre); the object never starts inside the hand."""
    q = hand.q_neutral if q is None else hand.check_q(q, clip=True)
    kin = kinematics(hand, q)
    scene = ContactScene(hand, obj.geometry)
    centre = grasp_centre(kin)
    sides = closing_sides(kin)
    places = [_clear_along(scene, kin, obj, centre, n) for n in sides]
    places += [t * centre for t in BETWEEN if _gap(scene, kin, obj, t * centre) >= CLEARANCE]
    places += [_clear_along(scene, kin, obj, t * centre, sides[0]) for t in BETWEEN]  # nearer the palm
    best: tuple[tuple[int, float], np.ndarray] | None = None
    for p in places:
        checkpoint()
        placed = obj.with_pose(_at(obj, p))
        closed = close_until_contact(hand, q, placed)
        touching = {c.finger for c in scene.contacts(kinematics(hand, closed), placed) if c.finger is not None}
        score = (len(touching), -float(np.linalg.norm(p - centre)))
        if best is None or score > best[0]:
            best = (score, p)
    assert best is not None  # closing_sides always offers +z
    return best[1]


def _at(obj: GraspObject, p: np.ndarray) -> np.ndarray:
    T = np.array(obj.T_world_object, dtype=float)
    T[:3, 3] = p
    return T


def _clear_along(scene: ContactScene, kin: Kinematics, obj: GraspObject, p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """From `p`, step along `n` until every hand shape is CLEARANCE away (or MAX_TRAVEL is used up)."""
    travelled = 0.0
    while True:
        checkpoint()
        shortfall = CLEARANCE - _gap(scene, kin, obj, p)
        if shortfall <= 0.0 or travelled >= MAX_TRAVEL:
            return p
        step = max(shortfall, MIN_STEP)
        p, travelled = p + step * n, travelled + step


def _gap(scene: ContactScene, kin: Kinematics, obj: GraspObject, p: np.ndarray) -> float:
    """m, the smallest gap between any hand shape and `obj` placed at `p`."""
    return min((g for g in scene.gaps(kin, obj.with_pose(_at(obj, p))) if not math.isnan(g)), default=math.inf)
