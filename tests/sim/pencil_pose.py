"""Where document 004's pencil goes in dhmn5's thumb–index pinch; `python -m tests.sim.pencil_pose` prints it.

The closed loop's precision strategy (app.sim.cffca) moves every flexion joint of the thumb and the index at one
rate from the preset's open pose: q(s) = q_open + s·d, d the core's closing directions (`app.core.closing`). A
pencil (a cylinder of radius r, axis along y, 004's weight along it) touches both distal phalanges at once with
exactly opposed normals where, in the xz plane, the two phalanges' shapes (the core's collision shapes, placed by
the core's kinematics) are 2r apart: the closest points of two convex sets are joined by their common normal.
So: find s* where that distance is 2r (bisection), put the axis at the midpoint of the closest pair. The preset's
open pose is that pinch backed off by 0.04 rad along d, so the static closing (joint by joint, `close_until_contact`)
meets it within 5° of opposed too; the position is the pencil's in hands/dhmn5/hand.toml (y: the preset's own,
along the axis it does not matter).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
from scipy.spatial import cKDTree

from app.core.closing import closing_directions
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.presets import grasp_preset

FINGERS = ("thumb", "index")
LINKS = ("thumb_distal", "index_distal")
STEP = 0.01  # rad, the scan before the bisection
SAMPLES = 40_000  # points per collision shape: the xz distance to ~0.05 mm


@dataclass(frozen=True)
class Pinch:
    s: float  # rad along the closing directions from the open pose
    axis_xz: np.ndarray  # (2,) m, hand frame: where the pencil's axis goes
    apart: float  # deg, the two contact normals from opposed (0 by construction, up to the sampling)


def _surface(geometry: object, T: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    if isinstance(geometry, coal.Sphere):
        v = rng.normal(size=(SAMPLES, 3))
        pts = v / np.linalg.norm(v, axis=1, keepdims=True) * geometry.radius
    else:
        assert isinstance(geometry, coal.Cylinder)
        th, z = rng.uniform(0, 2 * np.pi, SAMPLES), rng.uniform(-geometry.halfLength, geometry.halfLength, SAMPLES)
        pts = np.c_[geometry.radius * np.cos(th), geometry.radius * np.sin(th), z]
    return (T[:3, :3] @ pts.T).T + T[:3, 3]


def pinch(radius: float | None = None) -> Pinch:
    hand = get_hand("dhmn5")
    p = grasp_preset(hand, "pencil")
    r = p.size[0] if radius is None else radius
    q_open = p.q_open(hand)
    d = np.zeros(hand.n_act)
    for c in closing_directions(hand):
        if c.joint.split("_")[0] in FINGERS:
            d[hand.actuated_names.index(c.joint)] = c.direction

    def closest(s: float) -> tuple[float, np.ndarray, np.ndarray]:
        kin = kinematics(hand, np.clip(q_open + s * d, hand.lower, hand.upper))
        rng = np.random.default_rng(0)
        clouds = [
            np.vstack(
                [
                    _surface(c.geometry, kin.pose(link) @ np.asarray(c.T_link_shape), rng)
                    for c in hand.collisions
                    if c.link == link
                ]
            )[:, [0, 2]]
            for link in LINKS
        ]
        dist, idx = cKDTree(clouds[1]).query(clouds[0])
        k = int(np.argmin(dist))
        return float(dist[k]), clouds[0][k], clouds[1][idx[k]]

    lo = 0.0
    assert closest(lo)[0] > 2 * r, "the open pose already pinches tighter than the pencil"
    hi = lo + STEP
    while closest(hi)[0] > 2 * r:  # the first bracket (the tips pass each other further on)
        lo, hi = hi, hi + STEP
        assert hi < 0.5, "the tips never come 2r apart within 0.5 rad"
    for _ in range(30):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if closest(mid)[0] > 2 * r else (lo, mid)
    _, a, b = closest(hi)
    axis = (a + b) / 2
    na, nb = axis - a, axis - b
    apart = float(np.degrees(np.arccos(np.clip(-na @ nb / np.linalg.norm(na) / np.linalg.norm(nb), -1, 1))))
    return Pinch(hi, axis, apart)


def main() -> int:
    found = pinch()
    p = grasp_preset(get_hand("dhmn5"), "pencil")
    print(f"pinch at s = {found.s:.4f} rad from the open pose; normals {found.apart:.2f}° from opposed")
    print(f"pencil axis (x, z) = ({found.axis_xz[0]:.5f}, {found.axis_xz[1]:.5f}) m; preset: {p.position}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
