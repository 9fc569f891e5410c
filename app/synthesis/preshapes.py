"""The open hand shapes a search starts from, taken from the hand itself.

- `open`: the hand's neutral configuration (zero, clipped into the limits), every finger closing;
- `preset:<name>`: each document preset's open configuration, closing the preset's fingers (a precision
  preset names its pinch);
- for a hand with at least `SYNERGY_MIN_JOINTS` actuated joints, a small set of posture synergies built from
  the closing directions (`app.core.closing`): `curl` (every flexion joint a quarter of the way from neutral
  toward its closing limit), `spread+` / `spread-` (the joints closing holds — abduction, spread — halfway to
  either limit);
- `pinch:<thumb>+<finger>` for a hand with a thumb and another finger: the open hand closing those two
  (the thumb with the finger whose base is nearest to it).
A search that names its fingers closes those fingers in every preshape. A two-finger hand's `open` shape is a
pinch already.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core.closing import closing_directions
from app.core.hand import HandModel
from app.core.kinematics import kinematics
from app.core.presets import grasp_presets

SYNERGY_MIN_JOINTS = 8  # actuated joints from which a hand gets the synergy preshapes
CURL = 0.25  # fraction of the closing range the `curl` synergy flexes
SPREAD = 0.5  # fraction of the range toward a limit the `spread` synergies move the held joints


@dataclass(frozen=True, eq=False)
class Preshape:
    """An open configuration and the fingers closing flexes from it."""

    name: str
    q: np.ndarray  # (n_act,) rad (m for prismatic joints), within the limits
    fingers: tuple[str, ...]  # the fingers closed from q


def preshapes(hand: HandModel, fingers: tuple[str, ...] | None = None) -> tuple[Preshape, ...]:
    """The hand's preshapes in the order above; `fingers` (checked against the hand) overrides their fingers."""
    every = tuple(f.name for f in hand.fingers)
    if fingers is not None:
        for name in fingers:
            hand.finger(name)  # InvalidInputError listing the hand's fingers
    neutral = hand.q_neutral
    out = [Preshape("open", neutral, every)]
    out += [Preshape(f"preset:{p.name}", p.q_open(hand), p.fingers) for p in grasp_presets(hand)]
    if hand.n_act >= SYNERGY_MIN_JOINTS:
        out += _synergies(hand, neutral, every)
    pinch = _pinch(hand, neutral)
    if pinch is not None and len(every) > 2:
        out.append(Preshape(f"pinch:{'+'.join(pinch)}", neutral, pinch))
    if fingers is not None:
        out = [Preshape(p.name, p.q, fingers) for p in out]
    unique: list[Preshape] = []  # two presets with one open pose and fingers are one preshape (the first name)
    for p in out:
        if not any(u.fingers == p.fingers and np.array_equal(u.q, p.q) for u in unique):
            unique.append(p)
    return tuple(unique)


def _synergies(hand: HandModel, neutral: np.ndarray, every: tuple[str, ...]) -> list[Preshape]:
    sign = np.array([d.direction for d in closing_directions(hand)], dtype=float)
    flexion, held = sign != 0, sign == 0
    limit = np.where(sign > 0, hand.upper, hand.lower)
    curl = neutral + np.where(flexion & np.isfinite(limit), CURL * (limit - neutral), 0.0)
    out = [Preshape("curl", np.clip(curl, hand.lower, hand.upper), every)]
    if held.any():
        for name, bound in (("spread+", hand.upper), ("spread-", hand.lower)):
            q = neutral + np.where(held & np.isfinite(bound), SPREAD * (bound - neutral), 0.0)
            out.append(Preshape(name, np.clip(q, hand.lower, hand.upper), every))
    return out


def _pinch(hand: HandModel, q: np.ndarray) -> tuple[str, str] | None:
    """(thumb, the finger whose base is nearest the thumb's), or None without a thumb and another finger."""
    if hand.thumb is None or len(hand.fingers) < 2:
        return None
    kin = kinematics(hand, q)

    def base(name: str) -> np.ndarray:
        return np.asarray(kin.data.oMi[hand.model.getJointId(hand.finger(name).joints[0])].translation)

    others = [f.name for f in hand.fingers if f.name != hand.thumb and f.joints]
    if not others:
        return None
    nearest = min(others, key=lambda n: float(np.linalg.norm(base(n) - base(hand.thumb or ""))))
    return hand.thumb, nearest
