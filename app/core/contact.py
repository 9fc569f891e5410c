"""Hand <-> object contacts with coal, and closing the fingers until they touch.

Every collision shape of the hand is tested against the object's geometry (a convex hull for meshes,
so penetration depths are true). A pair closer than the contact band (default 1 mm) or penetrating
gives one Contact at the object's witness point, z along coal's normal from the hand into the object.
Poses are in the world frame; the hand base sits at `T_world_hand`.
"""

from __future__ import annotations

import math
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from app.core.budget import checkpoint
from app.core.defaults import CONTACT_BAND
from app.core.enveloping import close_linkage_finger
from app.core.errors import InvalidInputError
from app.core.grasp import Contact, frames_from_normals
from app.core.hand import CollisionShape, HandModel
from app.core.kinematics import Kinematics, finger_actuated, kinematics, scratch_data
from app.core.memo import Bounded, PerHand
from app.core.objects import GraspObject

CLOSE_STEP = np.radians(2.0)  # rad: coarse step while closing, refined by bisection
FLEXION_CACHE = 256  # (finger, configuration) pairs whose flexion joints each hand remembers


@dataclass(frozen=True)
class ShapeDistance:
    """Signed distance between one hand shape and the object, with witness points (world, m)."""

    shape: CollisionShape
    distance: float  # m, > 0 apart, < 0 penetrating
    p_hand: np.ndarray  # (3,) witness point on the hand shape
    p_object: np.ndarray  # (3,) witness point on the object
    normal: np.ndarray  # (3,) unit, from the hand into the object


class ContactScene:
    """The hand's collision shapes paired with one object geometry.

    A Pinocchio GeometryModel (the hand's shapes plus the object on the universe) with one collision
    pair per hand shape; `pin.computeDistances` runs every pair through coal in C++. Build one per
    (hand, object geometry) and reuse it: the object's pose is set per call, in the GeometryData.
    Everything per shape that does not change between calls (labels, the Python handles on coal's
    results) is read once here; per call only the distances are read, and the witness points and
    normals of the pairs within the band, and frames are built for all contacts at once.
    Not thread-safe: one scene per thread or session.
    """

    def __init__(self, hand: HandModel, geometry: coal.CollisionGeometry) -> None:
        self.hand, self.geometry = hand, geometry
        self.model = hand.geometry_model.copy()
        self.object_id = self.model.addGeometryObject(pin.GeometryObject("object", 0, 0, pin.SE3.Identity(), geometry))
        for i in range(len(hand.collisions)):
            self.model.addCollisionPair(pin.CollisionPair(i, self.object_id))
        self.data = self.model.createData()
        with warnings.catch_warnings():  # coal marks the flag deprecated, yet it is on and overrides the guess
            warnings.simplefilter("ignore", DeprecationWarning)
            for request in self.data.distanceRequests:  # GJK from coal's default guess, never the last call's:
                request.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess  # a line or face contact's witness
                request.enable_cached_gjk_guess = False  # point would otherwise depend on the scene's history
        # handles on the results in place (the vector is never resized): reading through them is
        # cheaper than indexing or iterating data.distanceResults on every call
        self._results = list(self.data.distanceResults)
        self._labels = [{"link": s.link, "finger": s.finger, "phalanx": s.phalanx} for s in hand.collisions]
        self._T_world_object: np.ndarray | None = None  # the object pose _M_world_object was made from
        self._M_world_object = pin.SE3.Identity()
        self._only: tuple[int, ...] | None = None  # the only active pairs (`moved_gaps`), None: all
        self._pose_key: bytes | None = None  # the last hand base pose's bytes and its SE3 (`_hand_pose`): a
        self._pose: pin.SE3 | None = None  # closing asks for one pose once per joint, back-off once per step

    def gaps(self, kin: Kinematics, obj: GraspObject, T_world_hand: np.ndarray | None = None) -> list[float]:
        """Signed distance (m) of every hand shape to the object, in `hand.collisions` order."""
        self._compute(kin, obj, T_world_hand)
        return [r.min_distance for r in self._results]

    def witnesses(
        self,
        kin: Kinematics,
        obj: GraspObject,
        T_world_hand: np.ndarray | None = None,
        within: float = np.inf,
        hand_points: bool = True,
    ) -> tuple[list[int], np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
        """Shapes no farther than `within` (m) from the object, with distances and witnesses (world frame).

        Returns (indices into hand.collisions, distances (k,) m, p_hand (k, 3) (None unless
        `hand_points`), p_object (k, 3), unit normals (k, 3) from the hand into the object).
        """
        M_world_hand = self._compute(kin, obj, T_world_hand)
        results = self._results
        dist = [r.min_distance for r in results]
        near = [i for i, x in enumerate(dist) if not x > within]  # NaN kept: the caller filters
        origin = self.data.oMg[self.object_id].translation
        d, P1, P2, N = witness_normals([results[i] for i in near], [dist[i] for i in near], origin, hand_points)
        if M_world_hand is not None:
            R, t = M_world_hand.rotation, M_world_hand.translation
            P1 = None if P1 is None else P1 @ R.T + t
            P2, N = P2 @ R.T + t, N @ R.T
        return near, d, P1, P2, N

    def contacts(
        self, kin: Kinematics, obj: GraspObject, T_world_hand: np.ndarray | None = None, band: float = CONTACT_BAND
    ) -> list[Contact]:
        """Contacts of every hand shape within `band` (m) of the object or penetrating it."""
        near, d, _, P2, N = self.witnesses(kin, obj, T_world_hand, within=band, hand_points=False)
        if not math.isfinite(float(N.sum() + P2.sum() + d.sum())):  # drop pairs coal could not resolve
            ok = np.isfinite(d) & np.isfinite(N.sum(axis=1) + P2.sum(axis=1))
            near, d, P2, N = [i for i, keep in zip(near, ok, strict=True) if keep], d[ok], P2[ok], N[ok]
        labels = self._labels
        return Contact.batch(P2, frames_from_normals(N), [labels[i] for i in near], d.tolist())

    def distances(
        self, kin: Kinematics, obj: GraspObject, T_world_hand: np.ndarray | None = None, within: float = np.inf
    ) -> list[ShapeDistance]:
        """Signed distance of every hand shape to the object (world frame); only those <= `within` if given."""
        near, d, P1, P2, N = self.witnesses(kin, obj, T_world_hand, within)
        assert P1 is not None  # hand_points defaults to True
        shapes = self.hand.collisions
        return [ShapeDistance(shapes[i], float(d[j]), P1[j], P2[j], N[j]) for j, i in enumerate(near)]

    def moved_gaps(self, obj: GraspObject, T_world_hand: np.ndarray, shapes: list[int]) -> Callable[[Any], list[float]]:
        """A function of a pin.Data whose joint placements (`oMi`) are computed: the signed distances (m)
        of `shapes` (indices into hand.collisions) to the object, the hand base at `T_world_hand`. Only
        those pairs run through coal (the others keep stale results until the next full query), so it is
        the cheap query of closing one joint; the distances are those `gaps` gives for those shapes, bit
        for bit (each pair has its own request, and GJK starts from coal's default guess, never the last
        call's). Valid until the scene's next other query."""
        if self._only != tuple(shapes):
            self.data.deactivateAllCollisionPairs()
            for k in shapes:
                self.data.activateCollisionPair(k)
            self._only = tuple(shapes)
        M_object = self._object_in_hand(obj, self._hand_pose(T_world_hand))
        results = [self._results[k] for k in shapes]
        model, hand_model, data, object_id = self.model, self.hand.model, self.data, self.object_id

        def gaps(pin_data: Any) -> list[float]:
            pin.updateGeometryPlacements(hand_model, pin_data, model, data)
            data.oMg[object_id] = M_object
            pin.computeDistances(model, data)
            return [r.min_distance for r in results]

        return gaps

    def _hand_pose(self, T_world_hand: np.ndarray | None) -> pin.SE3 | None:
        """`_hand_pose` of the module, remembered for the last pose (by value: callers move arrays in place)."""
        if T_world_hand is None:
            return None
        key = np.asarray(T_world_hand, dtype=float).tobytes()
        if key != self._pose_key:
            self._pose_key, self._pose = key, _hand_pose(T_world_hand)
        return self._pose

    def _object_in_hand(self, obj: GraspObject, M_world_hand: pin.SE3 | None) -> pin.SE3:
        """The object's pose in the hand base frame (M_world_hand None: the hand at the world origin)."""
        if obj.T_world_object is not self._T_world_object:  # poses are read-only arrays: convert each once
            self._T_world_object, self._M_world_object = obj.T_world_object, pin.SE3(obj.T_world_object)
        return self._M_world_object if M_world_hand is None else M_world_hand.actInv(self._M_world_object)

    def _compute(self, kin: Kinematics, obj: GraspObject, T_world_hand: np.ndarray | None) -> pin.SE3 | None:
        """Place the shapes and the object (hand base frame) and run every pair; M_world_hand (None: identity)."""
        if self._only is not None:  # a closing query left only its shapes active
            for k in range(len(self._results)):
                self.data.activateCollisionPair(k)
            self._only = None
        pin.updateGeometryPlacements(self.hand.model, kin.data, self.model, self.data)
        M_world_hand = self._hand_pose(T_world_hand)
        self.data.oMg[self.object_id] = self._object_in_hand(obj, M_world_hand)
        pin.computeDistances(self.model, self.data)
        return M_world_hand


_IDENTITY = np.eye(4)


def _hand_pose(T_world_hand: np.ndarray | None) -> pin.SE3 | None:
    """The hand base pose as an SE3 (None for none or the identity: the hand at the world origin)."""
    if T_world_hand is None or np.array_equal(T_world_hand, _IDENTITY):
        return None
    return pin.SE3(np.asarray(T_world_hand, dtype=float))


def witness_normals(
    results: list[coal.DistanceResult], distances: list[float], p_object_origin: np.ndarray, hand_points: bool = True
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
    """Distances (k,), witness points on the hand (k, 3) (None unless `hand_points`) and the object
    (k, 3), and unit normals (k, 3) from the hand into the object, from k coal distance results.

    The normal of a separated pair is along its witness points; of a touching or penetrating pair (or
    one separated by less than 1e-12 m), coal's normal; if coal gave none (exactly touching), towards
    the object's origin. Only what that needs is read from coal (each read is a Python call): the
    hand's witness point where the pair is separated, coal's normal where it is not.
    """
    k = len(results)
    d = np.array(distances, dtype=float).reshape(k)
    if not k:
        return d, (np.zeros((0, 3)) if hand_points else None), np.zeros((0, 3)), np.zeros((0, 3))
    apart = d > 0.0
    first = [r.getNearestPoint1() if a else r.normal for r, a in zip(results, apart.tolist(), strict=True)]
    F, P2 = np.concatenate(first + [r.getNearestPoint2() for r in results]).reshape(2, k, 3)
    N = np.where(apart[:, None], P2 - F, F)  # witness direction where apart, coal's normal elsewhere
    N2 = N * N
    length = np.sqrt(N2[:, 0] + N2[:, 1] + N2[:, 2])
    P1: np.ndarray | None = None
    if hand_points or not length.min() > 1e-12:
        P1 = F.copy()
        if not apart.all():
            P1[~apart] = [results[i].getNearestPoint1() for i in np.flatnonzero(~apart)]
    if not length.min() > 1e-12:
        assert P1 is not None  # filled above under the same condition
        for i in np.flatnonzero(~(length > 1e-12)):
            n = np.asarray(results[i].normal) if apart[i] else N[i]  # apart by < 1e-12 m: coal's normal
            if not np.linalg.norm(n) > 1e-12:  # exactly touching and coal gave no normal
                n = p_object_origin - P1[i]
            N[i], length[i] = n, np.linalg.norm(n) or 1.0
    N /= length[:, None]
    return d, P1 if hand_points else None, P2, N


_local = threading.local()
_SCENES_PER_THREAD = 8


def _scene(hand: HandModel, obj: GraspObject, scene: ContactScene | None) -> ContactScene:
    """The given scene if it fits, else this thread's cached scene for (hand, object geometry)."""
    if scene is not None and scene.hand is hand and scene.geometry is obj.geometry:
        return scene
    cache = getattr(_local, "scenes", None)
    if cache is None:
        cache = _local.scenes = OrderedDict()
    key = (id(hand), id(obj.geometry))
    cached = cache.get(key)
    if cached is None or cached.hand is not hand or cached.geometry is not obj.geometry:
        cached = cache[key] = ContactScene(hand, obj.geometry)
        if len(cache) > _SCENES_PER_THREAD:
            cache.popitem(last=False)
    cache.move_to_end(key)
    return cached


def forget_scenes() -> None:
    """Drop this thread's cached scenes: the next query builds a fresh one. A scene's distance queries are
    warm-started from its previous ones, so contacts depend (by ~0.3 µm) on the queries before; a batch job
    starts from none, so that its contacts depend on its own inputs only (`app.batch.worker`)."""
    _local.__dict__.pop("scenes", None)


def shape_gaps(kin: Kinematics, obj: GraspObject, T_world_hand: np.ndarray | None = None) -> list[float]:
    """Signed distance (m) of every hand shape to the object, in `hand.collisions` order (this thread's
    cached scene; no witness points, so cheaper than `shape_distances`)."""
    return _scene(kin.hand, obj, None).gaps(kin, obj, T_world_hand)


def shape_distances(
    kin: Kinematics, obj: GraspObject, T_world_hand: np.ndarray | None = None, *, scene: ContactScene | None = None
) -> list[ShapeDistance]:
    """Signed distances of every hand shape to the object (a `scene` from an earlier call saves its setup)."""
    return _scene(kin.hand, obj, scene).distances(kin, obj, T_world_hand)


def detect_contacts(
    kin: Kinematics,
    obj: GraspObject,
    *,
    T_world_hand: np.ndarray | None = None,
    band: float = CONTACT_BAND,
    scene: ContactScene | None = None,
) -> list[Contact]:
    """Contacts between every hand collision shape and the object within `band` (m) or penetrating."""
    if not (math.isfinite(band) and band >= 0):
        raise InvalidInputError(f"contact band must be a finite distance >= 0 m, got {band}", field="band")
    return _scene(kin.hand, obj, scene).contacts(kin, obj, T_world_hand, band)


_flexion: PerHand[Bounded[tuple[int, ...]]] = PerHand(lambda hand: Bounded(FLEXION_CACHE))


def flexion_joints(hand: HandModel, finger: str, q: np.ndarray) -> list[int]:
    """A finger's actuated flexion joints, proximal to distal (actuated indices).

    Flexion joints are those whose axis is parallel to the finger's most distal joint axis; the rest
    (abduction, spread, wrist-like twists) are held while closing. Remembered per hand for the last
    FLEXION_CACHE (finger, q) asked (a search closes from a few preshapes thousands of times).
    """
    f = hand.finger(finger)  # InvalidInputError listing the fingers, before anything is remembered
    q = np.asarray(q, dtype=float)
    key = (f.name, q.tobytes())
    return list(_flexion(hand).get(key, lambda: tuple(_flexion_joints(hand, f.name, q))))


def _flexion_joints(hand: HandModel, finger: str, q: np.ndarray) -> list[int]:
    f = hand.finger(finger)
    kin = kinematics(hand, q)
    model = hand.model
    doc = hand.doc
    assert doc is not None  # load_hand keeps the parsed URDF
    axes = {}
    for name in f.joints:
        jid = model.getJointId(name)
        joint = doc.joint(name)
        axes[name] = kin.data.oMi[jid].rotation @ joint.axis
    last = axes[f.joints[-1]]
    cols = finger_actuated(hand, finger)
    chain = [n for n in f.joints if abs(axes[n] @ last) > 0.9]
    order: dict[int, int] = {}  # actuated index -> position of its first flexion joint in the finger
    for name in chain:
        row = hand.joint_names.index(name)
        for i in cols:
            if hand.transmission.S[row, i] != 0.0:
                order.setdefault(i, f.joints.index(name))
    return sorted(order, key=order.__getitem__)


_moved_shapes: PerHand[dict[int, list[int]]] = PerHand(lambda hand: {})  # hand -> actuator -> shape indices


def moved_shapes(hand: HandModel, actuated_index: int) -> list[int]:
    """Indices into `hand.collisions` of every shape an actuator moves (GraspIt!'s rule): the shapes on
    links distal to ANY joint whose column of the actuation map `hand.transmission.S` is nonzero for it, across all
    fingers (a gripper's one motor moves both jaws and their linkages)."""
    cache = _moved_shapes(hand)
    if actuated_index not in cache:
        assert hand.doc is not None  # load_hand keeps the parsed URDF
        children: dict[str, list[str]] = {}
        for j in hand.doc.joints:
            children.setdefault(j.parent, []).append(j.child)
        driven = {
            hand.doc.joint(n).child
            for n, s in zip(hand.joint_names, hand.transmission.S[:, actuated_index], strict=True)
            if s != 0.0
        }
        links, todo = set(), list(driven)
        while todo:
            link = todo.pop()
            if link not in links:
                links.add(link)
                todo += children.get(link, [])
        cache[actuated_index] = [k for k, c in enumerate(hand.collisions) if c.link in links]
    return cache[actuated_index]


def closing_order(hand: HandModel, fingers: list[str], q: np.ndarray) -> list[int]:
    """The actuators closing flexes, each once: finger by finger, proximal to distal within a finger."""
    order: list[int] = []
    for finger in fingers:
        checkpoint()
        order += [i for i in flexion_joints(hand, finger, q) if i not in order]
    return order


def close_until_contact(
    hand: HandModel,
    q_start: np.ndarray,
    obj: GraspObject,
    *,
    T_world_hand: np.ndarray | None = None,
    band: float = CONTACT_BAND,
    fingers: list[str] | None = None,
) -> np.ndarray:
    """Flex each finger's joints in order (proximal, then middle, then distal; documents 002 and 004)
    until any shape they move touches the object (gap within [0, band]) or the joint reaches its limit.

    Each actuator moves in its closing direction (`app.core.closing.closing_directions`: +1 toward the
    upper limit, −1 toward the lower) and is closed once, even when it drives several fingers, and it
    stops when ANY shape it moves touches (`moved_shapes`). An actuator whose direction is ambiguous is
    tried both ways when its first way touches nothing. A finger of a linkage transmission closes through its
    motor instead (`app.core.enveloping`: the proximal phalanx stops on contact, the distal ones keep
    wrapping through the linkage and springs). Returns the closed actuated configuration; the object does
    not move.
    """
    from app.core.closing import closing_directions  # closing imports this module: import here

    T = np.eye(4) if T_world_hand is None else np.asarray(T_world_hand, dtype=float)
    q = hand.check_q(q_start, clip=True).copy()
    limits = (hand.lower, hand.upper)  # each a fresh array from the joints: read once per closing
    data = scratch_data(hand.model, "closing")  # scratch: nothing of it outlives the closing
    scene = _scene(hand, obj, None)
    directions = closing_directions(hand)
    names = fingers or [f.name for f in hand.fingers]
    linkages = {f.name: d for d in hand.transmission.linkages for f in hand.fingers if d.joints[0] in f.joints}
    driven = {i for d in linkages.values() for i in d.index}  # closed by their motor, not joint by joint
    for i in closing_order(hand, names, q):
        if i in driven:
            continue
        shapes = moved_shapes(hand, i)
        if not shapes:
            continue
        sign = directions[i].direction or 1
        value, touched = _close_joint(hand, q, i, sign, shapes, obj, T, band, data, scene, limits)
        if not touched and directions[i].ambiguous:
            other, touched_other = _close_joint(hand, q, i, -sign, shapes, obj, T, band, data, scene, limits)
            value = other if touched_other else value
        q[i] = value
    for name in names:  # an underactuated finger: its motor turns, the phalanges stop and wrap (enveloping.py)
        if name in linkages:
            q, _ = close_linkage_finger(
                hand, q, linkages[name], obj, T_world_hand=T, band=band, scene=scene, step=CLOSE_STEP
            )
    return q


def _close_joint(
    hand: HandModel,
    q: np.ndarray,
    i: int,
    sign: int,
    shapes: list[int],
    obj: GraspObject,
    T: np.ndarray,
    band: float,
    data: Any,
    scene: ContactScene,
    limits: tuple[np.ndarray, np.ndarray],
) -> tuple[float, bool]:
    """Joint i's value where its moved `shapes` first touch the object, moving by `sign` from q[i], and
    whether they touched (False: it reached its limit). The value returned never has a moved shape
    penetrating (the smallest gap is > 0 or within [0, band]), unless the start already does.

    The joint steps CLOSE_STEP at a time, and the gap is not evaluated at grid points it is sure to clear
    (conservative advancement): no point of shape k moves faster than `moved_speeds(hand, i)[k]` m per unit
    of the joint, so within (gap_k − band) / speed_k of the last evaluated value every shape stays farther
    than the band. The grid points evaluated, and so the result, are the same as stepping through all of
    them; far from the object the fingers just skip ahead."""
    speeds = moved_speeds(hand, i)
    gaps = [math.inf] * len(shapes)
    shape_gap = _moved_gap(hand, q, i, shapes, obj, T, data, scene)

    def gap(value: float) -> float:
        checkpoint()  # closing is the longest loop of a plan: stop here when the budget runs out
        gaps[:] = shape_gap(value)
        return nan_min(gaps)

    lo = q[i]
    limit = float(limits[1][i] if sign > 0 else limits[0][i])
    if gap(lo) <= band:
        return lo, True  # already touching (or penetrating): leave it
    rates = speeds.tolist()
    while (limit - lo) * sign > 0:
        safe = _advance(gaps, rates, band)
        skip = int(min(safe / CLOSE_STEP, abs(limit - lo) / CLOSE_STEP + 1.0)) if safe > CLOSE_STEP else 0
        for _ in range(max(skip - 1, 0)):  # grid points every shape clears by more than the band: not evaluated
            lo = min(lo + CLOSE_STEP, limit) if sign > 0 else max(lo - CLOSE_STEP, limit)
        hi = min(lo + CLOSE_STEP, limit) if sign > 0 else max(lo - CLOSE_STEP, limit)
        g = gap(hi)
        if g <= band:
            if g >= 0.0:
                return hi, True
            for _ in range(40):  # bisection: the first angle with gap >= 0 ... within the band
                mid = 0.5 * (lo + hi)
                gm = gap(mid)
                if 0.0 <= gm <= band:
                    return mid, True
                lo, hi = (mid, hi) if gm > band else (lo, mid)
            return lo, True  # gap(lo) > band: clear of the object, within 2^-40 of the touch
        lo = hi
    return limit, False


def nan_min(values: list[float]) -> float:
    """The least of `values` that is a number (NaN: a pair coal could not resolve, left out); inf if none."""
    least = math.inf
    for v in values:
        if v < least:  # False for NaN
            least = v
    return least


def _advance(gaps: list[float], speeds: list[float], band: float) -> float:
    """How far (in joint units) the joint may move with every shape staying beyond the band: the least
    (gap − band) / speed over the shapes, infinite for an unknown (NaN) gap (IEEE division: 0 speed gives
    ±inf, inf / inf is no bound and is left out); 0 when no shape gives a bound."""
    safe, bounded = math.inf, False
    for g, v in zip(gaps, speeds, strict=True):
        x = g - band
        if math.isnan(g):
            r = math.inf
        else:
            r = x / v if v != 0.0 else (math.inf if x > 0 else -math.inf if x < 0 else math.nan)
        if not math.isnan(r):
            bounded = True
            if r < safe:  # min() without the call: this loop runs per shape per closing step
                safe = r
    return safe if bounded else 0.0


def _moved_gap(
    hand: HandModel,
    q: np.ndarray,
    i: int,
    shapes: list[int],
    obj: GraspObject,
    T: np.ndarray,
    data: Any,
    scene: ContactScene,
) -> Callable[[float], list[float]]:
    """value -> the signed distances (m) of `shapes` to the object with actuator i at `value` and the rest
    at q: the joint placements only (no frames, no Jacobians, `q` already checked) and only those shapes'
    pairs through coal (`ContactScene.moved_gaps`), the same numbers as `kinematics` and `scene.gaps` give
    for them (`tests/core/test_closing_skip.py` closes both ways)."""
    trial = np.array(q, dtype=float)
    model, joints = hand.model, hand.transmission.joints
    distances = scene.moved_gaps(obj, T, shapes)

    def shape_gap(value: float) -> list[float]:
        trial[i] = value
        pin.forwardKinematics(model, data, joints(trial))
        return distances(data)

    return shape_gap


_moved_speeds: PerHand[dict[int, np.ndarray]] = PerHand(lambda hand: {})  # hand -> actuator -> speed bounds


def moved_speeds(hand: HandModel, actuated_index: int) -> np.ndarray:
    """(len(moved_shapes),) m per unit of the actuator: a bound, valid at every configuration, on how fast
    any point of each moved shape moves when the actuator alone changes. For a shape on link L it sums,
    over the joints j on L's chain the actuator drives (|S_ji| each), 1 for a prismatic j, else the
    longest the lever from j's axis to the shape can be: the joint origins' offsets below j down to L, the
    travel of prismatic joints among them, the shape's offset on its link and its bounding radius (rotations
    keep lengths, so the triangle inequality bounds the lever whatever the other joints do)."""
    cache = _moved_speeds(hand)
    if actuated_index not in cache:
        assert hand.doc is not None  # load_hand keeps the parsed URDF
        into = {j.child: j for j in hand.doc.joints}  # link -> the joint that carries it
        column = dict(zip(hand.joint_names, hand.transmission.S[:, actuated_index], strict=True))
        speeds = []
        for k in moved_shapes(hand, actuated_index):
            shape = hand.collisions[k]
            lever = float(np.linalg.norm(shape.T_link_shape[:3, 3])) + shape.radius
            speed, link = 0.0, shape.link
            while link in into:  # from the shape's link up to the root
                joint = into[link]
                s = abs(column.get(joint.name, 0.0))
                if s:
                    speed += s * (1.0 if joint.type == "prismatic" else lever)
                lever += float(np.linalg.norm(joint.origin[:3, 3]))
                if joint.type == "prismatic":
                    lever += max(abs(joint.lower), abs(joint.upper))
                link = joint.parent
            speeds.append(speed)
        cache[actuated_index] = np.array(speeds)
    return cache[actuated_index]
