"""Where a hand's palm is and which way it approaches an object, for any URDF (no hand.toml needed).

The rule, at the preshape's open configuration `q` (hand base frame, m):
- origin: the fingers' knuckles (each finger's first flexion joint, `contact.flexion_joints`; its first
  movable joint if it has none): their mean height along z, and across the palm (along x and y) the middle
  of their extent — between a thumb and the two fingers opposing it, not nearer the two (the base origin for
  a hand without fingers);
- approach axis z: one frame per side of `app.core.placement.closing_sides`, in its order — the fingertips'
  net closing motion when it does not cancel (the palm's front for a flat hand: the side the fingers curl
  toward), the direction from the hand base to the fingertips' centroid (fingers on a circle and opposed
  jaws close onto that line), the base's +z. The same sides the workbench tries to place an object in a hand;
  the sampler draws from every one, the first most often;
- x: the principal direction of the finger bases' scatter, perpendicular to z (the line of the knuckles;
  across the jaws of a gripper), else any direction perpendicular to z; y = z × x;
- reach: how far the fingertips stand beyond the origin along z (at least `MIN_REACH`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from app.core.contact import flexion_joints
from app.core.hand import HandModel
from app.core.kinematics import Kinematics, cross3, kinematics
from app.core.placement import closing_sides

MIN_REACH = 0.01  # m, the smallest reach reported (a hand whose tips do not stand out of the palm)


@dataclass(frozen=True, eq=False)
class PalmFrame:
    """The palm frame of a hand at one open configuration."""

    T_hand_palm: np.ndarray  # (4, 4): origin in the palm, z the approach axis, x along the knuckles
    reach: float  # m > 0, fingertips' largest height above the origin along z

    @property
    def approach(self) -> np.ndarray:
        """(3,) unit approach axis, hand base frame."""
        return self.T_hand_palm[:3, 2].copy()


def palm_frames(hand: HandModel, q: np.ndarray) -> tuple[PalmFrame, ...]:
    """The palm frames at actuated configuration `q`, one per approach side (see the module docstring)."""
    kin = kinematics(hand, hand.check_q(q, clip=True))
    return tuple(_frame(kin, z) for z in closing_sides(kin))


def _frame(kin: Kinematics, z: np.ndarray) -> PalmFrame:
    hand = kin.hand
    bases = np.array([kin.data.oMi[hand.model.getJointId(j)].translation for j in _knuckles(kin)])
    tips = np.array([kin.tip(f.name) for f in hand.fingers])
    origin = bases.mean(axis=0) if len(bases) else np.zeros(3)
    x = _across(bases - origin if len(bases) else np.zeros((0, 3)), z)
    if len(bases):  # across the palm: the middle of the knuckles' extent (a thumb opposing two fingers: between)
        y = cross3(z, x)
        u, v = (bases - origin) @ x, (bases - origin) @ y
        origin = origin + 0.5 * (u.max() + u.min()) * x + 0.5 * (v.max() + v.min()) * y
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, cross3(z, x), z, origin
    reach = float(max(((tips - origin) @ z).max(initial=0.0), MIN_REACH)) if len(tips) else MIN_REACH
    return PalmFrame(T, reach)


def _knuckles(kin: Kinematics) -> list[str]:
    """Each finger's first flexion joint (its first movable joint without one)."""
    hand, out = kin.hand, []
    for f in hand.fingers:
        flexing = flexion_joints(hand, f.name, kin.q)
        names = [j for j in f.joints if flexing and hand.S[hand.joint_names.index(j), flexing[0]] != 0.0]
        out += names[:1] or list(f.joints[:1])
    return out


def _across(offsets: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Unit x perpendicular to z: the bases' principal direction in the plane ⟂ z, else a fixed choice."""
    flat = offsets - np.outer(offsets @ z, z)
    if len(flat) >= 2:
        _, s, vt = np.linalg.svd(flat, full_matrices=False)
        if s[0] > 1e-6:
            x = vt[0] - (vt[0] @ z) * z
            x /= np.linalg.norm(x)
            return cast(np.ndarray, x if x @ np.ones(3) >= 0 else -x)  # the SVD's sign is arbitrary: fix one
    a = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = a - (a @ z) * z
    return cast(np.ndarray, x / np.linalg.norm(x))
