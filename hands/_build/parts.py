"""Building blocks shared by the hands: colours, solid links, finger segments and whole fingers.

Finger kinematics, one convention for all hands: every finger has a fixed frame `<finger>_base` in
which the document's fingertip formula holds, and a fixed frame `<finger>_tip` at the document's
fingertip / D-H end frame. Joint axes are the D-H z axes; each moving link's frame is the D-H frame of
its joint *after* the joint rotation, so a link's x axis runs along the phalanx and the chain realises
exactly T_base_tip = prod_i [constant offset_i] Rz(q_i) [constant offset after the last joint].
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass

import numpy as np

from .hand import Hand
from .maths import Tx, box_inertia, cyl_inertia, rot_y, sphere_inertia
from .urdf import ALONG_X, GREY_BASE, GREY_PALM, Link, Prim

KNUCKLE_SHADE = -0.35  # knuckles / mounts: darker than the proximal phalanx


def shade(hue: float, k: float) -> tuple[float, float, float, float]:
    """Colour of a finger segment: hue of the finger, k in [0, 1] from base (dark) to tip (light)."""
    sat = 0.80 - 0.45 * k
    val = 0.50 + 0.48 * k
    r, g, b = colorsys.hsv_to_rgb(hue, sat, val)
    return (round(r, 3), round(g, 3), round(b, 3), 1.0)


# -- solid links -------------------------------------------------------------------------------


def cylinder_link(h: Hand, name, r, length, centre, mass, rgba=GREY_PALM, material="palm", extra=()) -> Link:
    """A link whose body is an upright cylinder (radius `r`, `length` m) centred at `centre`, plus `extra`
    shapes; uniform inertia of that cylinder about its centre."""
    prims = [Prim("cylinder", (r, length), centre, (0, 0, 0), rgba, material), *extra]
    return h.link(name, prims, mass, centre, cyl_inertia(mass, r, length))


def base_link(h: Hand, r: float, height: float, mass: float) -> Link:
    """The root link `base`: a grey cylinder standing on the hand base frame (its bottom face)."""
    return cylinder_link(h, "base", r, height, (0, 0, height / 2), mass, GREY_BASE, "base")


def box_palm(h: Hand, size, centre, mass, extra=(), com=None) -> Link:
    """The `palm` link: a grey box of full extents `size` at `centre` plus `extra` shapes; uniform box
    inertia about `com` (default: the box centre)."""
    prims = [Prim("box", size, centre, (0, 0, 0), GREY_PALM, "palm"), *extra]
    return h.link("palm", prims, mass, centre if com is None else com, box_inertia(mass, size))


def knuckle_link(h: Hand, name: str, r: float, height: float, mass: float, hue: float) -> Link:
    """A knuckle / turntable between a palm joint and a finger: a cylinder up its own z axis."""
    return cylinder_link(h, name, r, height, (0, 0, height / 2), mass, shade(hue, KNUCKLE_SHADE), name)


# -- finger segments ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Seg:
    """One joint + the link it moves. The link frame is the D-H frame after the joint rotation."""

    joint: str
    link: str  # also the URDF material name of its shapes
    origin: np.ndarray  # (4, 4) constant transform from the previous link frame to this joint frame
    lower: float  # rad
    upper: float  # rad
    effort: float  # N·m
    velocity: float  # rad/s
    length: float  # m, extent of the link along its x axis (phalanx); 0 for a knuckle
    radius: float  # m
    mass: float  # kg
    rgba: tuple
    mimic: tuple | None = None  # (source joint, multiplier, offset rad)
    fingertip: bool = False  # last phalanx: cylinder shortened by the radius + a fingertip sphere
    tip_rgba: tuple | None = None


def phalanx_link(h: Hand, s: Seg) -> None:
    """A phalanx: cylinder along +x from the joint to `length`; fingertip sphere on the last one."""
    r, L = s.radius, s.length
    if L <= 0:  # knuckle between two intersecting joint axes
        prims = [Prim("sphere", (r,), (0, 0, 0), (0, 0, 0), s.rgba, s.link)]
        h.link(s.link, prims, s.mass, (0, 0, 0), sphere_inertia(s.mass, r))
        return
    prims = [Prim("sphere", (r,), (0, 0, 0), (0, 0, 0), s.rgba, s.link + "_joint", collide=False)]
    body = L - r if s.fingertip else L
    prims.append(Prim("cylinder", (r, body), (body / 2, 0, 0), ALONG_X, s.rgba, s.link))
    if s.fingertip:
        prims.append(Prim("sphere", (r,), (L - r, 0, 0), (0, 0, 0), s.tip_rgba, s.link + "_tip"))
    R = rot_y(math.pi / 2)  # local z -> x
    h.link(s.link, prims, s.mass, (L / 2, 0, 0), R @ cyl_inertia(s.mass, r, L) @ R.T)


def finger(h: Hand, name: str, parent: str, T_base: np.ndarray, segs: list[Seg], tip_T: np.ndarray, knuckles=()):
    """A whole finger: the fixed `<name>_base` frame at `T_base` in `parent`, its segments, the fixed
    `<name>_tip` frame at `tip_T` after the last one, and its `[[fingers]]` entry (`knuckles` are moving
    links before the base frame, e.g. a spread knuckle)."""
    base = f"{name}_base"
    h.link(base)
    h.fixed(base + "_joint", parent, base, T_base)
    prev = base
    for s in segs:
        phalanx_link(h, s)
        h.revolute(s.joint, prev, s.link, s.origin, s.lower, s.upper, s.effort, s.velocity, mimic=s.mimic)
        prev = s.link
    tip = f"{name}_tip"
    h.link(tip)
    h.fixed(tip + "_joint", prev, tip, tip_T)
    h.add_finger(name, [*knuckles, *(s.link for s in segs)], tip)


@dataclass(frozen=True)
class PlanarFinger:
    """A planar finger design: T_base_tip = Rz(q1) Tx(l1) Rz(q2) Tx(l2) ... Tx(ln), SI units."""

    joints: tuple[str, ...]  # joint name suffixes, base to tip (`<finger>_<suffix>`)
    links: tuple[str, ...]  # link name suffixes, base to tip
    lengths: tuple[float, ...]  # m
    radii: tuple[float, ...]  # m
    masses: tuple[float, ...]  # kg
    limits: tuple[tuple[float, float], ...]  # rad, (lower, upper) per joint
    efforts: tuple[float, ...]  # N·m
    velocity: float  # rad/s, every joint
    couple_last: bool = False  # last joint mimics the one before it 1:1 (a DIP = PIP wire)
    start: float = 0.0  # shade of the proximal phalanx (0 dark … 1 light)


def planar_segs(name: str, f: PlanarFinger, hue: float) -> list[Seg]:
    """The segments of finger `name` built to design `f`."""
    n = len(f.lengths)
    segs = []
    for i in range(n):
        mimic = (f"{name}_{f.joints[i - 1]}", 1.0, 0.0) if f.couple_last and i == n - 1 else None
        segs.append(
            Seg(
                f"{name}_{f.joints[i]}", f"{name}_{f.links[i]}", np.eye(4) if i == 0 else Tx(f.lengths[i - 1]),
                f.limits[i][0], f.limits[i][1], f.efforts[i], f.velocity, f.lengths[i], f.radii[i], f.masses[i],
                shade(hue, f.start + (1 - f.start) * i / max(1, n - 1) * 0.8), mimic=mimic,
                fingertip=i == n - 1, tip_rgba=shade(hue, 1.0),
            )
        )
    return segs


def planar_finger(h: Hand, name: str, parent: str, T_base: np.ndarray, f: PlanarFinger, hue: float, knuckles=()):
    """A planar finger of design `f` on `parent` at `T_base`; returns its segments."""
    segs = planar_segs(name, f, hue)
    finger(h, name, parent, T_base, segs, Tx(f.lengths[-1]), knuckles)
    return segs
