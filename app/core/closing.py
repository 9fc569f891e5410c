"""Which way each actuated flexion joint closes the hand: +1 (toward its upper limit) or −1.

URDF authors pick axis signs freely: many hands flex toward positive angles, some toward negative ones.
Closing (`app.core.contact.close_until_contact`) and placement (`app.core.placement`) need the sign, so
it is decided here, once per hand, from three lines of evidence in this order:

1. `hand.toml` states it: `closing = 1` or `closing = -1` in the joint's `[[joints]]` entry (actuated
   joints only; anything else is refused at load time, naming the joint — `read_stated`).
2. geometry, at the neutral pose: the fingertip velocity for +dq (the actuated Jacobian column, so
   couplings count) against the direction from the tip to the other fingertips' centroid (the grasp
   centre), as a velocity-weighted mean cosine over the fingers the joint moves;
3. the joint range: flexion has more room on its closing side of the neutral pose, so the range's
   asymmetry about neutral ((u − n) − (n − l)) / (u − l) is a second, weaker clue.

Evidence "geometry" when its cosine is at least `GEOMETRY_MIN` and the range does not contradict it,
"joint range" when the geometry is weak and the range is asymmetric by at least `RANGE_MIN`,
"ambiguous" otherwise (weak or conflicting): then the geometry's sign if it is strong, else +1 (the
usual URDF convention), and closing with an object tries both ways. Joints that are not flexion joints
of any finger (spread, abduction, wrist) are held while closing: direction 0, evidence "held".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from app.core.errors import UrdfError
from app.core.hand import HandModel
from app.core.kinematics import Kinematics, kinematics
from app.core.memo import PerHand

GEOMETRY_MIN = 0.2  # velocity-weighted cosine below which the geometry is weak evidence
RANGE_MIN = 0.2  # range asymmetry below which the joint range is weak evidence
EVIDENCE = ("hand.toml", "geometry", "joint range", "ambiguous", "held")


@dataclass(frozen=True)
class ClosingDirection:
    """How one actuated joint closes the hand, and why we think so."""

    joint: str  # actuated joint name
    direction: int  # +1: closing raises the joint value, −1: lowers it, 0: held (not a flexion joint)
    evidence: str  # one of EVIDENCE
    geometry: float | None  # velocity-weighted cosine in [−1, 1] for +dq (None: no other fingertip to aim at)
    range_asymmetry: float | None  # in [−1, 1]; > 0: more room above neutral (None: infinite range)

    @property
    def ambiguous(self) -> bool:
        return self.evidence == "ambiguous"


def read_stated(joints_meta: list[dict[str, Any]], actuated_names: tuple[str, ...]) -> dict[str, int]:
    """{actuated joint: ±1} from the `closing` keys of hand.toml's `[[joints]]`; UrdfError naming the joint
    for any other value, or for a `closing` on a joint that is not actuated."""
    stated: dict[str, int] = {}
    for entry in joints_meta:
        if "closing" not in entry:
            continue
        name, value = entry.get("name", "?"), entry["closing"]
        if isinstance(value, bool) or value not in (1, -1):
            raise UrdfError(
                f"joint '{name}': closing must be 1 or -1 (the sign of the joint value that closes "
                f"the finger), got {value!r}",
                field=f"joints.{name}.closing",
            )
        if name not in actuated_names:
            raise UrdfError(
                f"joint '{name}': closing is stated on actuated joints only; actuated: {', '.join(actuated_names)}",
                field=f"joints.{name}.closing",
            )
        stated[name] = int(value)
    return stated


def closing_directions(hand: HandModel) -> tuple[ClosingDirection, ...]:
    """Every actuated joint's closing direction, in the hand's actuated order (decided once per hand)."""
    return _directions(hand)


def _decide_all(hand: HandModel) -> tuple[ClosingDirection, ...]:
    from app.core.contact import flexion_joints  # contact imports this module lazily: no cycle

    stated = read_stated(hand.metadata.get("joints", []), hand.actuated_names)
    q = hand.q_neutral
    flexing: dict[int, list[str]] = {}  # actuated index -> fingers it flexes
    for f in hand.fingers:
        for i in flexion_joints(hand, f.name, q):
            flexing.setdefault(i, []).append(f.name)
    kin = kinematics(hand, q)
    tips = {f.name: kin.tip(f.name) for f in hand.fingers}
    out = []
    for i, name in enumerate(hand.actuated_names):
        if i not in flexing and name not in stated:
            out.append(ClosingDirection(name, 0, "held", None, None))
            continue
        g = _geometry(kin, tips, flexing.get(i, []), i)
        r = _range_asymmetry(hand.lower[i], hand.upper[i], q[i])
        if name in stated:
            out.append(ClosingDirection(name, stated[name], "hand.toml", g, r))
        else:
            out.append(ClosingDirection(name, *_decide(g, r), g, r))
    return tuple(out)


_directions: PerHand[tuple[ClosingDirection, ...]] = PerHand(_decide_all)  # hand -> its closing directions


def _decide(g: float | None, r: float | None) -> tuple[int, str]:
    """(direction, evidence) from the geometry cosine and the range asymmetry."""
    strong_g = g is not None and abs(g) >= GEOMETRY_MIN
    strong_r = r is not None and abs(r) >= RANGE_MIN
    if strong_g:
        assert g is not None
        sign = 1 if g > 0 else -1
        conflict = strong_r and r is not None and (r > 0) != (g > 0)
        return sign, "ambiguous" if conflict else "geometry"
    if strong_r:
        assert r is not None
        return (1 if r > 0 else -1), "joint range"
    return 1, "ambiguous"


def _geometry(kin: Kinematics, tips: dict[str, np.ndarray], fingers: list[str], i: int) -> float | None:
    """Σ_f v_f · d̂_f / Σ_f |v_f| over the fingers joint i flexes: v_f the tip velocity per +1 rad of joint i,
    d̂_f the unit direction from the tip to the other fingertips' centroid. None without such a direction."""
    num = den = 0.0
    for f in fingers:
        others = [p for name, p in tips.items() if name != f]
        if not others:
            continue
        d = np.mean(others, axis=0) - tips[f]
        length = float(np.linalg.norm(d))
        if length < 1e-9:
            continue
        v = kin.point_jacobian(f"{f}/tip")[:, i]
        num += float(v @ d) / length
        den += float(np.linalg.norm(v))
    return num / den if den > 1e-12 else None


def _range_asymmetry(lower: float, upper: float, neutral: float) -> float | None:
    """((u − n) − (n − l)) / (u − l): +1 all room above neutral, −1 all below, 0 symmetric."""
    if not (np.isfinite(lower) and np.isfinite(upper)) or upper <= lower:
        return None
    return float(((upper - neutral) - (neutral - lower)) / (upper - lower))
