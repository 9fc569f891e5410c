"""Hand <-> object contacts with coal, and closing the fingers until they touch.

Every collision shape of the hand is tested against the object's geometry (a convex hull for meshes,
so penetration depths are true). A pair closer than the contact band (default 1 mm) or penetrating
gives one Contact at the object's witness point, z along coal's normal from the hand into the object.
Poses are in the world frame; the hand base sits at `T_world_hand`.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np

from app.core.errors import InvalidInputError
from app.core.geometry import bounding_radius
from app.core.grasp import Contact, contact_from_normal
from app.core.hand import CollisionShape, HandModel
from app.core.kinematics import Kinematics, finger_actuated, kinematics
from app.core.objects import GraspObject

DEFAULT_BAND = 1e-3  # m: a pair closer than this counts as touching
CLOSE_STEP = np.radians(2.0)  # rad: coarse step while closing, refined by bisection


@dataclass(frozen=True)
class ShapeDistance:
    """Signed distance between one hand shape and the object, with witness points (world, m)."""

    shape: CollisionShape
    distance: float  # m, > 0 apart, < 0 penetrating
    p_hand: np.ndarray  # (3,) witness point on the hand shape
    p_object: np.ndarray  # (3,) witness point on the object
    normal: np.ndarray  # (3,) unit, from the hand into the object


def _transform(T: np.ndarray) -> coal.Transform3s:
    return coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def shape_distances(
    kin: Kinematics, obj: GraspObject, T_world_hand: np.ndarray, shapes=None, cutoff: float = np.inf
) -> list[ShapeDistance]:
    """Signed distances of hand shapes (default all) to the object; pairs surely farther than `cutoff` skipped."""
    T_obj = obj.coal_transform()
    c_obj = obj.T_world_object[:3, 3]
    r_obj = bounding_radius(obj.geometry)
    out = []
    request = coal.DistanceRequest()
    for shape in kin.hand.collisions if shapes is None else shapes:
        T = T_world_hand @ kin.data.oMf[shape.frame_id].homogeneous @ shape.T_link_shape
        geom = shape.geometry
        reach = bounding_radius(geom) + r_obj
        if np.linalg.norm(T[:3, 3] - c_obj) - reach > cutoff:
            continue
        result = coal.DistanceResult()
        d = coal.distance(geom, _transform(T), obj.geometry, T_obj, request, result)
        p1, p2 = np.array(result.getNearestPoint1()), np.array(result.getNearestPoint2())
        gap = np.linalg.norm(p2 - p1)
        if d > 0.0 and gap > 1e-12:
            n = (p2 - p1) / gap  # separated: the witness points give the normal
        else:
            n = np.array(result.normal)  # touching or penetrating: coal's normal, from shape 1 into shape 2
            n = n / np.linalg.norm(n)
        out.append(ShapeDistance(shape, float(d), p1, p2, n))
    return out


def detect_contacts(
    kin: Kinematics,
    obj: GraspObject,
    *,
    T_world_hand: np.ndarray | None = None,
    band: float = DEFAULT_BAND,
) -> list[Contact]:
    """Contacts between every hand collision shape and the object within `band` (m) or penetrating."""
    if not (np.isfinite(band) and band >= 0):
        raise InvalidInputError(f"contact band must be a finite distance >= 0 m, got {band}", field="band")
    T = np.eye(4) if T_world_hand is None else np.asarray(T_world_hand, dtype=float)
    contacts = []
    for sd in shape_distances(kin, obj, T, cutoff=band):
        if sd.distance <= band:
            contacts.append(
                contact_from_normal(sd.p_object, sd.normal, link=sd.shape.link, finger=sd.shape.finger,
                                    phalanx=sd.shape.phalanx, gap=sd.distance)
            )
    return contacts


def flexion_joints(hand: HandModel, finger: str, q: np.ndarray) -> list[int]:
    """A finger's actuated flexion joints, proximal to distal (actuated indices).

    Flexion joints are those whose axis is parallel to the finger's most distal joint axis; the rest
    (abduction, spread, wrist-like twists) are held while closing.
    """
    f = hand.finger(finger)
    kin = kinematics(hand, q)
    model = hand.model
    axes = {}
    for name in f.joints:
        jid = model.getJointId(name)
        joint = hand.doc.joint(name)
        axes[name] = kin.data.oMi[jid].rotation @ joint.axis
    last = axes[f.joints[-1]]
    cols = finger_actuated(hand, finger)
    chain = [n for n in f.joints if abs(axes[n] @ last) > 0.9]
    order = {}
    for name in chain:
        row = hand.joint_names.index(name)
        for i in cols:
            if hand.S[row, i] != 0.0:
                order.setdefault(i, f.joints.index(name))
    return sorted(order, key=order.get)


def _moved_shapes(hand: HandModel, finger: str, actuated_index: int) -> list[CollisionShape]:
    """The finger's shapes that an actuated joint moves (its link and everything distal)."""
    f = hand.finger(finger)
    first = len(f.links)
    for k, link in enumerate(f.links):
        parent = next(j for j in hand.doc.joints if j.child == link)
        if parent.type != "fixed":
            row = hand.joint_names.index(parent.name)
            if hand.S[row, actuated_index] != 0.0:
                first = min(first, k)
    return [c for c in hand.collisions if c.finger == finger and c.phalanx is not None and c.phalanx >= first]


def close_until_contact(
    hand: HandModel,
    q_start: np.ndarray,
    obj: GraspObject,
    *,
    T_world_hand: np.ndarray | None = None,
    band: float = DEFAULT_BAND,
    fingers: list[str] | None = None,
) -> np.ndarray:
    """Flex each finger's joints in order (proximal, then middle, then distal; documents 002 and 004)
    until the phalanges they move touch the object (gap within [0, band]) or the joint reaches its limit.

    Returns the closed actuated configuration; the object does not move.
    """
    T = np.eye(4) if T_world_hand is None else np.asarray(T_world_hand, dtype=float)
    q = hand.check_q(q_start, clip=True).copy()
    data = hand.create_data()
    for finger in fingers or [f.name for f in hand.fingers]:
        for i in flexion_joints(hand, finger, q):
            shapes = _moved_shapes(hand, finger, i)
            if shapes:
                q[i] = _close_joint(hand, q, i, shapes, obj, T, band, data)
    return q


def _close_joint(hand, q, i, shapes, obj, T, band, data) -> float:
    def gap(value: float) -> float:
        trial = q.copy()
        trial[i] = value
        kin = kinematics(hand, trial, data)
        distances = shape_distances(kin, obj, T, shapes, cutoff=1.0)
        return min((d.distance for d in distances), default=np.inf)

    lo, upper = q[i], hand.upper[i]
    if gap(lo) <= band:
        return lo  # already touching (or penetrating): leave it
    while lo < upper:
        hi = min(lo + CLOSE_STEP, upper)
        g = gap(hi)
        if g <= band:
            if g >= 0.0:
                return hi
            for _ in range(40):  # bisection: largest angle with gap >= 0 ... within the band
                mid = 0.5 * (lo + hi)
                gm = gap(mid)
                if 0.0 <= gm <= band:
                    return mid
                lo, hi = (mid, hi) if gm > band else (lo, mid)
            return lo
        lo = hi
    return upper
