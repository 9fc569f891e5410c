"""Underactuated closing of a linkage finger: the motor turns, phalanges stop on the object, the rest wraps.

Quasi-static, the object fixed, one finger of a linkage transmission (`app.core.hand.transmission`):
the motor angle θa grows in steps of `contact.CLOSE_STEP`. Joints 1..k are frozen once phalanx k touches the
object (a contact within the band, found by bisection on θa so that no shape penetrates) or joint k reaches
its upper stop; the joints distal to k follow from the loop closure θa(θ) = θa and the springs:

- nothing frozen: the finger swings as one body (θ2, θ3 held on their lower stops by their preloads);
- θ1 frozen: θ2 and θ3 share the motion so that their springs balance the linkage, τ_s3 = R2 τ_s2 (from
  R1 t = τ_s2 and R1 R2 t = τ_s3, t the motor torque), θ3 staying on its stop while its spring holds more;
- θ1, θ2 frozen: θ3 alone (analytic, `app.core.linkage.finger.solve_joint`).

It ends when the distal phalanx touches or stops (the enveloping grasp, document 003's sequence) or when
the linkage cannot turn further (a loop that cannot close or a dead point: the finger stays where it was).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from scipy.optimize import brentq

from app.core.budget import checkpoint
from app.core.errors import SingularConfigurationError, UnassemblableError
from app.core.hand import HandModel
from app.core.hand.transmission import LinkageDrive
from app.core.kinematics import kinematics
from app.core.linkage import finger as linkage
from app.core.linkage.statics import spring_torques
from app.core.objects import GraspObject

MAX_STEPS = 2000  # motor steps per finger (2° each: far more than any finger's travel)
BISECTIONS = 40


@dataclass(frozen=True)
class Touch:
    """One event of the closing: a phalanx meets the object or a joint its upper stop."""

    phalanx: int  # 0 proximal, 1 medial, 2 distal
    motor: float  # rad, the motor angle at the event
    theta: tuple[float, float, float]  # rad, the finger's joint angles then
    stop: bool  # True: the joint reached its upper stop (no contact)


@dataclass(frozen=True)
class Enveloped:
    """A linkage finger closed onto the object."""

    finger: str
    motor: float  # rad, final motor angle
    theta: tuple[float, float, float]  # rad, final θ1, θ2, θ3
    touches: tuple[Touch, ...]  # in order
    ended: str  # 'enveloped' (distal touched or stopped) | 'linkage' (could not turn further) | 'steps'


def finger_configuration(drive: LinkageDrive, motor: float, theta: np.ndarray, frozen: int) -> np.ndarray:
    """θ (3,) rad at motor angle `motor` with joints 0..frozen held at `theta` (frozen = −1: none) and the
    others as the springs and loop put them (module docstring). Raises UnassemblableError /
    SingularConfigurationError where the loop cannot close."""
    f = drive.finger
    th = np.array(theta, dtype=float)
    if frozen < 0:
        return linkage.solve_joint(f, motor, th, 0)
    if frozen == 1:
        return linkage.solve_joint(f, motor, th, 2)
    if frozen >= 2:
        return th

    def with_theta3(t3: float) -> np.ndarray:
        trial = th.copy()
        trial[2] = t3
        return linkage.solve_joint(f, motor, trial, 1)

    def balance(t3: float) -> float:  # > 0: θ3's spring holds more than the linkage sends it
        at = with_theta3(t3)
        r2 = float(linkage.checked(f, at).ratios[1])
        tau = spring_torques(f, at)
        return float(tau[2] - r2 * tau[1])

    start = th[2]
    if balance(start) >= 0.0:
        return with_theta3(start)
    top = f.upper[2]
    if balance(top) < 0.0:
        return with_theta3(top)
    return with_theta3(float(brentq(balance, start, top, xtol=1e-12)))


def close_linkage_finger(
    hand: HandModel,
    q: np.ndarray,
    drive: LinkageDrive,
    obj: GraspObject,
    *,
    T_world_hand: np.ndarray,
    band: float,
    scene: Any,
    step: float,
) -> tuple[np.ndarray, Enveloped]:
    """Close one linkage finger of `hand` from coordinates q onto `obj` (see the module docstring); returns
    the new coordinates and what happened. `scene` is the hand–object ContactScene."""
    from app.core.contact import moved_shapes  # contact imports this module: import here

    data = hand.create_data()
    index = list(drive.index)
    moved = [set(moved_shapes(hand, i)) for i in index]
    owner = {s: (2 if s in moved[2] else 1 if s in moved[1] else 0) for s in moved[0]}  # shape -> its phalanx
    q = np.array(q, dtype=float)
    theta = q[index].copy()
    motor = float(linkage.motor_angle(drive.finger, theta))
    frozen, touches = -1, []

    def gaps(th: np.ndarray) -> dict[int, float]:
        checkpoint()
        trial = q.copy()
        trial[index] = th
        every = scene.gaps(kinematics(hand, trial, data, jacobians=False), obj, T_world_hand)
        return {s: every[s] for s in owner if owner[s] > frozen and not math.isnan(every[s])}

    def touched(g: dict[int, float]) -> int | None:
        close = [s for s, v in g.items() if v <= band]
        return max(owner[s] for s in close) if close else None

    ended = "steps"
    for _ in range(MAX_STEPS):
        if frozen >= 2:
            ended = "enveloped"
            break
        try:
            nxt = finger_configuration(drive, motor + step, theta, frozen)
        except (UnassemblableError, SingularConfigurationError):
            ended = "linkage"
            break
        j = frozen + 1
        if nxt[j] >= drive.finger.upper[j]:  # the next joint reaches its upper stop: it stays there
            at_stop = theta.copy()
            at_stop[j] = drive.finger.upper[j]
            with contextlib.suppress(UnassemblableError, SingularConfigurationError):
                if min(gaps(at_stop).values(), default=math.inf) >= 0.0:  # else it stops where it is, clear
                    theta = at_stop
                    motor = float(linkage.motor_angle(drive.finger, theta))
            touches.append(Touch(j, motor, _triple(theta), True))
            frozen = j
            continue
        g = gaps(nxt)
        if min(g.values(), default=math.inf) > band:
            theta, motor = nxt, motor + step
            continue
        if min(g.values()) >= 0.0:
            theta, motor = nxt, motor + step
        else:  # penetrating: back off (bisection on the motor) to the first touch within the band
            configure = partial(_configure, drive, theta, frozen)
            theta, motor, g = _bisect(configure, gaps, motor, step, band, g)
        phalanx = touched(g)
        assert phalanx is not None  # _bisect ends within the band or on the side of its touching gap
        touches.append(Touch(phalanx, motor, _triple(theta), False))
        frozen = phalanx
    q[index] = theta
    return q, Enveloped(drive.motor, motor, _triple(theta), tuple(touches), ended)


def _configure(drive: LinkageDrive, theta: np.ndarray, frozen: int, motor: float) -> np.ndarray:
    return finger_configuration(drive, motor, theta, frozen)


def _bisect(
    configure: Any, gaps: Any, lo: float, step: float, band: float, g_hi: dict[int, float]
) -> tuple[np.ndarray, float, dict[int, float]]:
    """(θ, motor, gaps) at the first motor angle in (lo, lo + step] where the smallest gap is in [0, band], given
    the gaps `g_hi` at lo + step (some shape inside the object); after BISECTIONS halvings without one, the
    clear side (gaps > band, within 2^-40 step of the touch) with the touching side's gaps (so the phalanx
    that touches is known)."""
    hi = lo + step
    th_lo = configure(lo)
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        th_mid = configure(mid)
        gm = gaps(th_mid)
        low = min(gm.values(), default=math.inf)
        if 0.0 <= low <= band:
            return th_mid, mid, gm
        if low > band:
            lo, th_lo = mid, th_mid
        else:
            hi, g_hi = mid, gm
    return th_lo, lo, {s: min(v, band) for s, v in g_hi.items()}


def _triple(theta: np.ndarray) -> tuple[float, float, float]:
    return float(theta[0]), float(theta[1]), float(theta[2])
