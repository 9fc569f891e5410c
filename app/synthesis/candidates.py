"""Candidate hand poses around an object: approach point, palm frame, roll, stand-off, preshape; backed off.

A candidate puts the palm frame (`app.synthesis.palm`) of its preshape's open configuration facing an
approach point (`app.synthesis.surface`): the palm's approach axis along the point's inward normal, the palm
origin `standoff` m outside the surface along the normal, the palm's x axis turned `roll` rad about the
approach axis from a fixed reference. `back_off` then moves the open hand away along the normal until every
hand shape is at least `CLEARANCE` from the object (coal's signed distances, the contact module's scene).

Order (`sample_candidates`, one seeded generator): first the hand's own document placements of this object
(`document_placements`: every grasp preset of the hand whose object has the searched object's kind and size,
the hand placed on the object as the preset places the object in the hand, with the preset's open pose and
fingers; a document grasp is the best-known start, and for quad4's 3 kg cylinder the only quick one); then
the six principal-axis points (the underside first
when gravity is stated: a palm under the object carries its weight), each at rolls 0 and 90°, stand-off 0,
on the first palm side and then on the second (AXIS_SIDES rounds of 12), the wrapping preshapes (those closing
three fingers or more; all of them if none does) in turn; then surface samples with uniform roll, a
preshape and palm side (an *arm*) drawn as below, and a stand-off of 0 with probability POWER (the palm on the
object), else uniform in [0, STANDOFF · reach].

The arms learn from the checks (`CandidateSampler.tell`, called by the search after each candidate's checks), one
factor for the preshape and one for the palm side, so that what one preshape teaches about a side serves the others:
arm (s, d) is drawn with probability ∝ prior(s, d) · f_s · f_d, f = (r + 1) / (n + 2) over the candidates told so
far with that preshape (that side index), document placements and axis candidates included; n counts them, r sums
their rewards (1 a candidate that passed every check, HALF one that reached force closure but not the forces, 0
else). The prior is the fixed draw the sampler had before: a preshape with weight 1 (wrapping) or PINCH_WEIGHT
(closing two fingers of a hand with more), its first palm side with probability FIRST_SIDE, the others sharing the
rest. Untold, every factor is 1/2: the prior. Why (the fixed draw, dhmn5, 4 seeds × 150 candidates, the share
reaching force closure): on the 60 × 60 × 120 mm box `open` 41 %, `spread±` 27–36 %, `curl` 1 %, the pencil preset
and the pinch 0–4 %; palm side 0 31 %, side 1 17 %, side 2 0 %; on a 2,000-face convex mesh side 0 49 %, sides 1–2
0–5 %, `curl` 20 %. Which arm works depends on the object, so it is learnt per search. With the factors, 4 seeds ×
100 candidates (the benchmark's) reach force closure 279 / 100 / 134 / 168 times on the sphere, box, cylinder and
mesh of `bench_synthesis` against 216 / 84 / 112 / 135 with the fixed draw (one table per (preshape, side) pair: 259
/ 92 / 121 / 154; a third factor for the stand-off: within ±5 of the two). A seed still gives the same candidates:
the rewards are the checks' deterministic verdicts.
Measured on dhmn5 and a 70 mm sphere (80 candidates): stand-offs of 0–2 cm reached force closure 15 times in 27,
4–10 cm 4 in 26, and two-finger pinches never (two point contacts on a ball do not close).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np

from app.core.budget import checkpoint
from app.core.contact import nan_min, shape_gaps
from app.core.defaults import CONTACT_BAND
from app.core.hand import HandModel
from app.core.kinematics import cross3, kinematics, scratch_data
from app.core.objects import GraspObject, pose_from
from app.core.presets import grasp_presets
from app.synthesis.palm import PalmFrame, palm_frames
from app.synthesis.preshapes import Preshape
from app.synthesis.surface import approach_points

CLEARANCE = 0.5 * CONTACT_BAND  # m: the open hand's gap after backing off (a palm this near still touches)
MIN_STEP = 2e-4  # m, smallest back-off step
STANDOFF = 0.5  # largest stand-off, as a fraction of the palm frame's reach
FIRST_SIDE = 0.6  # probability a sampled candidate uses the first palm side
POWER = 0.5  # probability a sampled candidate starts with the palm on the object (stand-off 0)
AXIS_SIDES = 2  # palm sides the principal-axis candidates go through, one round of 12 each
PINCH_WEIGHT = 0.25  # prior draw weight of a preshape closing two fingers of a hand with more (a wrapping one: 1)
HALF = 0.5  # an arm's reward for a candidate that reached force closure but failed the forces
SURFACE_SAMPLES = 512  # surface points drawn per search (cycled if more candidates are asked for)
SIZE_RTOL = 1e-6  # relative difference below which an object's size is a preset object's


@dataclass(frozen=True, eq=False)
class Candidate:
    """One hand pose to try, before closing."""

    index: int  # position in the sampler's order
    T_world_hand: np.ndarray  # (4, 4) hand base pose
    preshape: Preshape
    approach: np.ndarray  # (3,) unit, world: the palm's approach axis (into the object)
    standoff: float  # m, the palm origin's height above the surface point before backing off
    roll: float  # rad about the approach axis
    on_axis: bool  # approach point on a principal axis (True) or sampled on the surface
    side: int = 0  # which of the preshape's palm frames (approach sides) it uses
    backed_off: float = 0.0  # m the hand moved back to clear the object
    preset: str | None = None  # the document preset whose placement it is (None: sampled)


def palm_pose(point: np.ndarray, normal: np.ndarray, roll: float, standoff: float) -> np.ndarray:
    """T_object_palm (4, 4): z = −normal, origin `standoff` m out along `normal` from `point`, x rolled."""
    z = -np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    a = np.eye(3)[int(np.argmin(np.abs(z)))]
    x0 = a - (a @ z) * z
    x0 /= np.linalg.norm(x0)
    y0 = cross3(z, x0)
    x = math.cos(roll) * x0 + math.sin(roll) * y0
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, cross3(z, x), z, point + standoff * np.asarray(normal)
    return T


def hand_pose(obj: GraspObject, T_object_palm: np.ndarray, palm: PalmFrame) -> np.ndarray:
    """T_world_hand placing `palm` at T_object_palm on the object."""
    return np.asarray(obj.T_world_object @ T_object_palm @ np.linalg.inv(palm.T_hand_palm))


class CandidateSampler:
    """Candidates in the order of the module docstring, without end (the search bounds them); `tell` feeds
    each candidate's verdict back to the arms. With `gravity` (world, m/s^2) the object's underside comes first
    and is drawn more often (`surface.approach_points`)."""

    def __init__(
        self,
        hand: HandModel,
        obj: GraspObject,
        shapes: tuple[Preshape, ...],
        rng: np.random.Generator,
        gravity: np.ndarray | None = None,
    ):
        self.hand, self.obj, self.shapes, self.rng = hand, obj, shapes, rng
        self._frames: dict[int, tuple[PalmFrame, ...]] = {}
        self._shape_index = {id(p): i for i, p in enumerate(shapes)}
        self._arms: list[tuple[int, int]] = []  # (preshape, side), made when the surface samples start
        self._by_shape = np.zeros((len(shapes), 2))  # per preshape: (candidates told, their reward)
        self._by_side: dict[int, np.ndarray] = {}  # per palm side index: (candidates told, their reward)
        self._it = self._generate(gravity)

    def __iter__(self) -> CandidateSampler:
        return self

    def __next__(self) -> Candidate:
        return next(self._it)

    def tell(self, candidate: Candidate, stage: str) -> None:
        """The checks' verdict on `candidate` (its `Outcome.stage`; "clearance" or "region" when it was not
        checked): the reward of its preshape and of its palm side."""
        told = np.array([1.0, {"passed": 1.0, "forces": HALF}.get(stage, 0.0)])
        self._by_shape[self._shape_index[id(candidate.preshape)]] += told
        self._by_side[candidate.side] = self._by_side.get(candidate.side, np.zeros(2)) + told

    def frames(self, s: int) -> tuple[PalmFrame, ...]:
        """Preshape s's palm frames, made on first use (~2 ms each for a 20-joint hand)."""
        if s not in self._frames:
            self._frames[s] = palm_frames(self.hand, self.shapes[s].q)
        return self._frames[s]

    def _arm(self, prior: np.ndarray) -> tuple[int, int]:
        shape = (self._by_shape[:, 1] + 1.0) / (self._by_shape[:, 0] + 2.0)
        side = {d: (t[1] + 1.0) / (t[0] + 2.0) for d, t in self._by_side.items()}
        p = prior * np.array([shape[s] * side.get(d, 0.5) for s, d in self._arms])
        return self._arms[int(self.rng.choice(len(self._arms), p=p / p.sum()))]

    def _generate(self, gravity: np.ndarray | None) -> Iterator[Candidate]:
        hand, obj, shapes, rng, frames = self.hand, self.obj, self.shapes, self.rng, self.frames
        down = None
        if gravity is not None and np.linalg.norm(gravity) > 0:
            down = obj.T_world_object[:3, :3].T @ (np.asarray(gravity, dtype=float) / np.linalg.norm(gravity))
        surface = approach_points(obj, SURFACE_SAMPLES, rng, down)
        axis = np.flatnonzero(surface.axis)
        sampled = np.flatnonzero(~surface.axis)
        wrapping = [i for i, p in enumerate(shapes) if len(p.fingers) >= 3] or list(range(len(shapes)))
        index = 0
        for name, s, T in document_placements(hand, obj, shapes):
            approach = T[:3, :3] @ frames(s)[0].approach
            yield Candidate(index, T, shapes[s], approach, 0.0, 0.0, False, preset=name)
            index += 1
        documents = index
        for side in range(AXIS_SIDES):
            for k, roll in ((k, r) for k in axis for r in (0.0, math.pi / 2)):
                s = wrapping[(index - documents) % len(wrapping)]
                if side >= len(frames(s)):
                    continue
                palm = frames(s)[side]
                c = _candidate(obj, index, shapes[s], palm, surface.points[k], surface.normals[k], roll, 0.0, True)
                yield replace(c, side=side)
                index += 1
        n_axis = index
        prior = []
        for s in range(len(shapes)):
            sides = len(frames(s))
            for side in range(sides):
                self._arms.append((s, side))
                share = 1.0 if sides == 1 else FIRST_SIDE if side == 0 else (1.0 - FIRST_SIDE) / (sides - 1)
                prior.append((1.0 if s in wrapping else PINCH_WEIGHT) * share)
        prior_arms = np.array(prior)
        while True:
            k = sampled[(index - n_axis) % len(sampled)]
            s, side = self._arm(prior_arms)
            palm = frames(s)[side]
            roll = float(rng.uniform(0.0, 2 * math.pi))
            standoff = 0.0 if rng.random() < POWER else float(rng.uniform(0.0, STANDOFF * palm.reach))
            n, p = surface.normals[k], surface.points[k]
            yield replace(_candidate(obj, index, shapes[s], palm, p, n, roll, standoff, False), side=side)
            index += 1


def sample_candidates(
    hand: HandModel,
    obj: GraspObject,
    shapes: tuple[Preshape, ...],
    rng: np.random.Generator,
    gravity: np.ndarray | None = None,
) -> CandidateSampler:
    """The candidates of the module docstring (`CandidateSampler`)."""
    return CandidateSampler(hand, obj, shapes, rng, gravity)


def document_placements(
    hand: HandModel, obj: GraspObject, shapes: tuple[Preshape, ...]
) -> list[tuple[str, int, np.ndarray]]:
    """(preset name, index into `shapes`, T_world_hand) for each grasp preset of the hand whose object has
    `obj`'s kind and size (to SIZE_RTOL) and whose open pose is one of `shapes` (with the preset's fingers,
    or any fingers when the search names its own): the hand placed so that the object sits in it where the
    preset puts it."""
    out: list[tuple[str, int, np.ndarray]] = []
    for p in grasp_presets(hand):
        if p.kind != obj.kind or len(p.size) != len(obj.size):
            continue
        if not np.allclose(p.size, obj.size, rtol=SIZE_RTOL, atol=0.0):
            continue
        q = p.q_open(hand)
        same = [i for i, x in enumerate(shapes) if np.array_equal(x.q, q)]
        match = [i for i in same if shapes[i].fingers == p.fingers] or same
        T = np.asarray(obj.T_world_object @ np.linalg.inv(pose_from(p.position, p.wxyz)))
        if match and not any(s == match[0] and np.array_equal(T, other) for _, s, other in out):
            out.append((p.name, match[0], T))  # two presets of one placement (load cases): one candidate
    return out


def _candidate(
    obj: GraspObject,
    index: int,
    shape: Preshape,
    palm: PalmFrame,
    point: np.ndarray,
    normal: np.ndarray,
    roll: float,
    standoff: float,
    on_axis: bool,
) -> Candidate:
    T = hand_pose(obj, palm_pose(point, normal, roll, standoff), palm)
    approach = -obj.T_world_object[:3, :3] @ normal
    return Candidate(index, T, shape, approach / np.linalg.norm(approach), standoff, roll, on_axis)


def back_off(hand: HandModel, obj: GraspObject, candidate: Candidate, max_travel: float) -> Candidate | None:
    """The candidate moved back along its approach until the open hand clears the object by CLEARANCE
    (None if `max_travel` m is not enough: a finger wraps the object whichever way the hand moves)."""
    kin = kinematics(hand, candidate.preshape.q, scratch_data(hand.model, "search"), jacobians=False)
    T = np.array(candidate.T_world_hand, dtype=float)
    travelled = 0.0
    while True:
        checkpoint()
        gap = nan_min(shape_gaps(kin, obj, T))
        shortfall = CLEARANCE - gap
        if shortfall <= 0.0:
            return replace(candidate, T_world_hand=T, backed_off=travelled)
        if travelled >= max_travel:
            return None
        step = max(shortfall, MIN_STEP)
        T[:3, 3] -= step * candidate.approach
        travelled += step
