"""Fingers of a hand inferred from its URDF: branches of the tree, grouped by actuation, named, thumb found.

Rules (used when hand.toml has no [[fingers]]; that table overrides everything):
- Branches: the palm is the deepest link where two or more subtrees with movable joints part; every leaf
  below it whose chain from there has movable joints is a branch (a fixed stub hanging off a link that still
  moves further, e.g. a sensor frame, is not; two leaves on the same last moving link are one branch).
- Actuation: a branch's actuators are the actuated joints its movable joints follow (a mimic joint follows its
  source). Among branches with the same actuators, those with the most movable joints are fingers (two jaws
  one motor drives symmetrically are two jaws); a one-joint branch of such a group is a linkage link (a
  parallel gripper's inner knuckle) and joins the group's finger whose base is nearest. Longer branches with
  fewer joints stay fingers of their own.
- Names: the finger's common link-name prefix (after the prefix all fingers share) when it is a Shadow-hand
  prefix (ff, mf, rf, lf, th -> index, middle, ring, little, thumb); else the finger word (thumb, index,
  middle, ring, little, pinky) found most often as a whole word in its link and joint names; else that common
  prefix when it is a word (e.g. "left", "right"); else finger<k> (k its position).
- Thumb: a finger named thumb; else, with three fingers or more, the finger whose base (its first movable
  joint, at zero joint values) lies off the line fitted through the other fingers' bases: at least
  THUMB_MIN_OFFSET away and THUMB_RATIO times the others' own scatter about their line, and with an
  offset / scatter ratio THUMB_RATIO times that of the next-best candidate (a symmetric three-finger hand
  has no thumb). It is renamed "thumb" unless it carries a word name. hand.toml `thumb = "<finger>"` overrides
  (that finger is renamed "thumb"), `thumb = ""` says there is none.

One pre-order pass and one post-order pass over the links: linear in the number of links.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from app.core.errors import UrdfError
from app.core.urdf import UrdfDoc, UrdfJoint

FINGER_WORDS = ("thumb", "index", "middle", "ring", "little", "pinky")
SHADOW_PREFIXES = {"ff": "index", "mf": "middle", "rf": "ring", "lf": "little", "th": "thumb"}
THUMB_MIN_OFFSET = 0.01  # m: a thumb's base lies at least this far off the line of the other fingers' bases
THUMB_RATIO = 2.0  # ... and this many times farther than any other candidate and the others' own scatter
SCATTER_FLOOR = 2e-3  # m: scatter of bases about their line below this counts as this (two bases: always 0)


@dataclass(frozen=True)
class Finger:
    """One finger: its moving links from base to tip and the fixed fingertip frame."""

    name: str
    links: tuple[str, ...]
    tip_link: str
    joints: tuple[str, ...]  # movable joints along the chain, base to tip
    tip_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)  # fingertip point in tip_link frame, m
    linkage_links: tuple[str, ...] = ()  # moving links of one-joint branches driven with it (a gripper's knuckle)


@dataclass(frozen=True)
class _Branch:
    leaf: str
    chain: tuple[str, ...]  # links from below the palm to the leaf
    moving: tuple[str, ...]  # links of `chain` with a movable parent joint
    joints: tuple[str, ...]  # their joints, base to tip
    actuators: frozenset[str]


def infer_fingers(
    doc: UrdfDoc, sources: dict[str, tuple[str, float, float]], *, thumb: object = None
) -> tuple[tuple[Finger, ...], str | None]:
    """(fingers, thumb name or None) of a URDF; `sources`: coupled joint -> (actuated source, mult, offset)."""
    children: dict[str, list[UrdfJoint]] = {link: [] for link in doc.links}
    for j in doc.joints:
        children[j.parent].append(j)
    order = _preorder(doc.root_link, children)
    branches = _branches(doc, children, order, sources)
    T_world = _zero_poses(doc.root_link, children, order)
    groups = _group(branches, T_world)
    names = _names(groups)
    fingers = [
        Finger(name, main.moving, main.leaf, main.joints, linkage_links=tuple(x for b in extra for x in b.moving))
        for name, (main, extra) in zip(names, groups, strict=True)
    ]
    return _with_thumb(fingers, groups, T_world, thumb)


def _preorder(root: str, children: dict[str, list[UrdfJoint]]) -> list[str]:
    """Links root first, every parent before its children (iterative: no recursion limit on deep trees)."""
    order, stack = [], [root]
    while stack:
        link = stack.pop()
        order.append(link)
        stack.extend(j.child for j in reversed(children[link]))
    return order


def _branches(
    doc: UrdfDoc,
    children: dict[str, list[UrdfJoint]],
    order: list[str],
    sources: dict[str, tuple[str, float, float]],
) -> list[_Branch]:
    parent_joint = {j.child: j for j in doc.joints}
    live: dict[str, bool] = {}  # a movable joint somewhere below the link
    for link in reversed(order):  # post-order
        live[link] = any(j.type != "fixed" or live[j.child] for j in children[link])
    start: dict[str, str] = {doc.root_link: doc.root_link}  # first link below the deepest branching ancestor
    for link in order:
        branching = sum(j.type != "fixed" or live[j.child] for j in children[link]) >= 2
        for j in children[link]:
            start[j.child] = j.child if branching else start[link]
    out, seen = [], set()
    for leaf in (link for link in doc.links if not children[link]):
        chain, link = [leaf], leaf
        while link != start[leaf]:
            link = parent_joint[link].parent
            chain.append(link)
        chain.reverse()
        moving = tuple(x for x in chain if x in parent_joint and parent_joint[x].type != "fixed")
        if not moving or live[moving[-1]] or moving[-1] in seen:
            continue  # nothing moves, a stub off a link that moves further, or a second leaf of one branch
        seen.add(moving[-1])
        joints = tuple(parent_joint[x].name for x in moving)
        actuators = frozenset(sources[n][0] if n in sources else n for n in joints)
        out.append(_Branch(leaf, tuple(chain), moving, joints, actuators))
    return out


def _zero_poses(root: str, children: dict[str, list[UrdfJoint]], order: list[str]) -> dict[str, np.ndarray]:
    """T_world_link of every link at zero joint values (joint origins composed)."""
    T = {root: np.eye(4)}
    for link in order:
        for j in children[link]:
            T[j.child] = T[link] @ j.origin
    return T


def _base(branch: _Branch, T_world: dict[str, np.ndarray]) -> np.ndarray:
    return T_world[branch.moving[0]][:3, 3]


def _group(branches: list[_Branch], T_world: dict[str, np.ndarray]) -> list[tuple[_Branch, list[_Branch]]]:
    """(finger branch, linkage branches joining it), in leaf order of the finger branches."""
    by_actuators: dict[frozenset[str], list[_Branch]] = {}
    for b in branches:
        by_actuators.setdefault(b.actuators, []).append(b)
    extra: dict[str, list[_Branch]] = {}
    linkage = set()
    for group in by_actuators.values():
        longest = max(len(b.joints) for b in group)
        mains = [b for b in group if len(b.joints) == longest]
        for b in group:
            if len(b.joints) == 1 < longest:
                host = min(mains, key=lambda m: float(np.linalg.norm(_base(m, T_world) - _base(b, T_world))))
                extra.setdefault(host.leaf, []).append(b)
                linkage.add(b.leaf)
    return [(b, extra.get(b.leaf, [])) for b in branches if b.leaf not in linkage]


# ---- names ----------------------------------------------------------------------------------------------------
def _names(groups: list[tuple[_Branch, list[_Branch]]]) -> list[str]:
    link_names = [[*main.chain, *(x for b in extra for x in b.chain)] for main, extra in groups]
    shared = os.path.commonprefix([n for names in link_names for n in names]) if len(groups) > 1 else ""
    used: set[str] = set()
    out = []
    for k, ((main, extra), names) in enumerate(zip(groups, link_names, strict=True)):
        prefix = os.path.commonprefix([n[len(shared) :] for n in names]).strip("_-. ").lower()
        joints = [*main.joints, *(j for b in extra for j in b.joints)]
        for name in (SHADOW_PREFIXES.get(prefix), _word(names + joints, used), _prefix_word(prefix), f"finger{k}"):
            if name and name not in used:
                break
        else:
            name = f"finger{k}_{len(used)}"
        used.add(name)
        out.append(name)
    return out


def _word(names: Sequence[str], used: set[str]) -> str | None:
    """The finger word occurring most often as a whole word (split at non-letters) in `names`, not yet used."""
    tokens = [t for n in names for t in re.split(r"[^a-z]+", n.lower())]
    counts = {w: tokens.count(w) for w in FINGER_WORDS if w not in used}
    best = max(counts.items(), key=lambda kv: kv[1], default=(None, 0))
    return best[0] if best[1] > 0 else None


def _prefix_word(prefix: str) -> str | None:
    return prefix if re.fullmatch(r"[a-z][a-z0-9_]+", prefix) else None


# ---- the thumb ------------------------------------------------------------------------------------------------
def _with_thumb(
    fingers: list[Finger],
    groups: list[tuple[_Branch, list[_Branch]]],
    T_world: dict[str, np.ndarray],
    thumb: object,
) -> tuple[tuple[Finger, ...], str | None]:
    names = [f.name for f in fingers]
    if thumb is not None:
        if thumb == "":
            return tuple(fingers), None
        if not isinstance(thumb, str) or thumb not in names:
            raise UrdfError(
                f'hand.toml: thumb {thumb!r} is not a finger; fingers: {", ".join(names)} (or "" for none)',
                field="thumb",
            )
        return _renamed(fingers, names.index(thumb)), "thumb"
    if "thumb" in names:
        return tuple(fingers), "thumb"
    k = opposed_base([_base(main, T_world) for main, _ in groups])
    if k is None or fingers[k].name in FINGER_WORDS:
        return tuple(fingers), None
    return _renamed(fingers, k), "thumb"


def _renamed(fingers: list[Finger], k: int) -> tuple[Finger, ...]:
    """Finger k named "thumb"; a finger already called so takes k's old name."""
    old = fingers[k].name
    return tuple(
        replace(f, name="thumb") if i == k else replace(f, name=old) if f.name == "thumb" else f
        for i, f in enumerate(fingers)
    )


def opposed_base(bases: Sequence[np.ndarray]) -> int | None:
    """Index of the one base lying clearly off the line through the others (see the module rules), or None."""
    if len(bases) < 3:
        return None
    points = np.asarray(bases, dtype=float)
    scores = []
    for k in range(len(points)):
        others = np.delete(points, k, axis=0)
        centre = others.mean(axis=0)
        direction = np.linalg.svd(others - centre)[2][0]
        offset = _off_line(points[k], centre, direction)
        scatter = max(max(_off_line(p, centre, direction) for p in others), SCATTER_FLOOR)
        scores.append((offset, offset / scatter))
    best = int(np.argmax([s[1] for s in scores]))
    offset, ratio = scores[best]
    runner_up = max(s[1] for i, s in enumerate(scores) if i != best)
    if offset < THUMB_MIN_OFFSET or ratio < THUMB_RATIO or ratio < THUMB_RATIO * runner_up:
        return None
    return best


def _off_line(p: np.ndarray, centre: np.ndarray, direction: np.ndarray) -> float:
    v = p - centre
    return float(np.linalg.norm(v - (v @ direction) * direction))
