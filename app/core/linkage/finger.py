"""Document 003's underactuated finger: three phalanges driven by one motor through two four-bars.

Planar, in the finger's flexion plane: x along the palm (outward), y along the palm normal. θ1 is the
proximal phalanx's angle from the palm plane, θ2 and θ3 are relative (the medial from the proximal, the distal
from the medial), all positive in flexion (003's convention, as in `hands/linkage3`). The motor turns the
input link o1p1 about o1; θa is that link's angle from the palm plane.

The mechanism (Birglen, Laliberté & Gosselin's three-phalanx finger, which 003's J_n describes):
- linkage 1, o1o2p2p1, in the proximal phalanx's frame: crank o1p1 (a1) = the motor's input link, coupler
  p1p2 (b1), rocker o2p2 (c1), ground o1o2 = l1;
- the rocker o2p2 is one rigid ternary link with o2p3 (the crank of linkage 2), pivoting freely on o2:
  the direction of o2p3 is that of o2p2 turned by `ternary` (δ);
- linkage 2, o2o3p4p3, in the medial phalanx's frame: crank o2p3 (a2), coupler p3p4 (b2), rocker o3p4 (c2),
  ground o2o3 = l2; the rocker o3p4 is fixed to the distal phalanx at `distal_offset` (ψ3) from its axis.

003 names neither δ, ψ3 nor the assembly branches (nor its ψ2, β1): they are parameters here, and
`finger_003` states the values we chose and why.

The loop closes from the tip down: θ3 fixes the rocker of linkage 2 (φ4 = θ3 + ψ3), which fixes its crank
α2; the ternary link gives linkage 1's rocker, φ2 = α2 + θ2 − δ (in the proximal frame), which fixes its crank
α1; the motor angle is θa = θ1 + α1. Differentiating: θ̇a = θ̇1 + R1 θ̇2 + R1 R2 θ̇3 with the velocity ratios
R1 = dα1/dφ2 = d2/(d2 + l1), R2 = dα2/dφ4 = d3/(d3 + l2), so ω = [θ̇a, θ̇2, θ̇3] = T θ̇ and 003's J_n = T⁻¹.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from app.core.errors import InvalidInputError, SingularConfigurationError, UnassemblableError
from app.core.linkage import fourbar
from app.core.linkage.fourbar import Array, FourBar, Pose

SINGULAR_RATIO = 1e6  # |velocity ratio| above this: a dead point, reported as singular


@dataclass(frozen=True)
class JointSpring:
    """A torsional spring on one joint, pushing it toward its lower stop: τ = preload + stiffness·(θ − lower)."""

    stiffness: float = 0.0  # N·m/rad
    preload: float = 0.0  # N·m, at the lower stop


@dataclass(frozen=True)
class LinkageFinger:
    """Geometry of one finger. Lengths in m, angles in rad; the four-bars' lengths may be arrays (designs)."""

    phalanges: tuple[float, float, float]  # l1, l2, l3, m
    linkage1: FourBar  # o1o2p2p1 (ground = l1)
    linkage2: FourBar  # o2o3p4p3 (ground = l2)
    ternary: ArrayLike  # δ, rad: angle from o2p2 to o2p3 on the ternary link at o2 (float or per design)
    distal_offset: ArrayLike  # ψ3, rad: angle of o3p4 from the distal phalanx's axis (float or per design)
    lower: tuple[float, float, float] = (np.radians(70.0), 0.0, 0.0)  # joint stops θ1, θ2, θ3, rad
    upper: tuple[float, float, float] = (np.radians(120.0), np.radians(90.0), np.radians(90.0))  # rad
    springs: tuple[JointSpring, JointSpring, JointSpring] = field(
        default_factory=lambda: (JointSpring(), JointSpring(), JointSpring())
    )  # on θ1, θ2, θ3


@dataclass(frozen=True)
class LinkageState:
    """The closed loop at joint angles θ (shapes broadcast: designs × configurations)."""

    theta: Array  # (..., 3) θ1, θ2, θ3, rad
    motor: Array  # (...) θa, rad: the input link's angle from the palm plane
    pose1: Pose  # linkage 1 in the proximal frame (its rocker φ2 = o2p2's angle)
    pose2: Pose  # linkage 2 in the medial frame (its rocker φ4 = o3p4's angle)
    ratios: Array  # (..., 2) R1 = dα1/dφ2, R2 = dα2/dφ4 (003's d2/(d2 + l1), d3/(d3 + l2))
    margins: Array  # (..., 2) closure margins of linkage 1, 2 (≤ 0: closes; > 0: unassemblable)

    @property
    def assembled(self) -> Array:
        """True where both loops close (bool array)."""
        return np.asarray(np.all(self.margins <= 0.0, axis=-1))


def closure(finger: LinkageFinger, theta: ArrayLike) -> LinkageState:
    """Close both loops at joint angles θ (..., 3) rad, vectorised; NaN where a loop cannot close."""
    th = np.asarray(theta, dtype=float)
    delta, psi3 = np.asarray(finger.ternary, dtype=float), np.asarray(finger.distal_offset, dtype=float)
    pose2 = fourbar.pose(finger.linkage2, th[..., 2] + psi3)
    pose1 = fourbar.pose(finger.linkage1, pose2.alpha + th[..., 1] - delta)
    ratios = np.stack([fourbar.crank_rate(finger.linkage1, pose1), fourbar.crank_rate(finger.linkage2, pose2)], -1)
    margins = np.stack([pose1.margin, pose2.margin], -1)
    return LinkageState(th, th[..., 0] + pose1.alpha, pose1, pose2, ratios, margins)


def checked(finger: LinkageFinger, theta: ArrayLike) -> LinkageState:
    """`closure`, raising UnassemblableError where a loop cannot close and SingularConfigurationError at a
    dead point (a velocity ratio beyond SINGULAR_RATIO): the scalar API never returns a clamped answer."""
    state = closure(finger, theta)
    margins, thetas = state.margins.reshape(-1, 2), np.broadcast_to(state.theta, state.margins.shape[:-1] + (3,))
    bad = np.flatnonzero(np.any(margins > 0.0, axis=-1) | np.any(np.isnan(margins), axis=-1))
    if bad.size:
        m = margins[bad[0]]
        which = "linkage 1 (o1o2p2p1)" if not m[0] <= 0 else "linkage 2 (o2o3p4p3)"
        raise UnassemblableError(
            f"{which} cannot close at θ = {np.degrees(thetas.reshape(-1, 3)[bad[0]]).round(3)}°: "
            f"|cos| exceeds 1 by {np.nanmax(m):.3g} (a link is too short or too long for this configuration)",
            field="theta",
        )
    if np.any(~np.isfinite(state.ratios)) or np.any(np.abs(state.ratios) > SINGULAR_RATIO):
        raise SingularConfigurationError(
            f"the linkage is at a dead point (velocity ratios {np.ravel(state.ratios)[:2]}): the motor cannot "
            "drive the finger here",
            field="theta",
        )
    return state


def transmission_matrix(state: LinkageState) -> Array:
    """T (..., 3, 3) with [θ̇a, θ̇2, θ̇3] = T [θ̇1, θ̇2, θ̇3]; 003's J_n is its inverse."""
    r1, r2 = state.ratios[..., 0], state.ratios[..., 1]
    t = np.zeros(r1.shape + (3, 3))
    t[..., 0, 0] = t[..., 1, 1] = t[..., 2, 2] = 1.0
    t[..., 0, 1] = r1
    t[..., 0, 2] = r1 * r2
    return t


def motor_angle(finger: LinkageFinger, theta: ArrayLike) -> float:
    """θa (rad) for joint angles θ (3,), rad; raises if the loop cannot close."""
    return float(checked(finger, theta).motor)


def solve_joint(finger: LinkageFinger, motor: float, theta: ArrayLike, free: int) -> Array:
    """Joint angles (3,) rad with θ[free] solved so the motor is at `motor` (rad), the other two as given.

    Analytic: each four-bar's other direction (rocker from crank). `free` is 0, 1 or 2 (θ1, θ2, θ3)."""
    th = np.array(theta, dtype=float)
    delta, psi3 = float(np.asarray(finger.ternary)), float(np.asarray(finger.distal_offset))
    if free not in (0, 1, 2):
        raise InvalidInputError(f"free joint {free!r} unknown; valid: 0 (θ1), 1 (θ2), 2 (θ3)", field="free")
    if free == 0:
        th[0] = motor - (motor_angle(finger, th) - th[0])
    else:
        phi2 = fourbar.rocker_angle(finger.linkage1, motor - th[0])
        if free == 1:
            th[1] = phi2 - fourbar.crank_angle(finger.linkage2, th[2] + psi3) + delta
        else:
            th[2] = fourbar.rocker_angle(finger.linkage2, phi2 + delta - th[1]) - psi3
    th[free] = np.angle(np.exp(1j * th[free]))  # the loop fixes angles mod 2π: report them in (−π, π]
    if not np.all(np.isfinite(th)):
        raise UnassemblableError(
            f"no closed loop puts the motor at {np.degrees(motor):.3f}° with θ = {np.degrees(theta)}° "
            f"(θ{free + 1} free)",
            field="motor",
        )
    checked(finger, th)
    return th


def envelope(finger: LinkageFinger, motor: float, contacts: ArrayLike) -> Array:
    """003's enveloping sequence: joint angles (3,) rad for the motor at `motor` (rad), quasi-static.

    The springs hold θ2, θ3 on their lower stops while the finger swings as one body; the proximal phalanx
    stops at contacts[0] (rad, where it meets the object) or at its upper stop, whichever comes first (both are
    mechanical stops), then θ2 turns with θ1 held, then θ3. A motor angle below the open finger (θ1 under its
    lower stop) or past the full enveloping grasp (all three phalanges stopped) is refused, not clamped."""
    stops = np.minimum(np.asarray(contacts, dtype=float), finger.upper)
    th = solve_joint(finger, motor, [0.0, finger.lower[1], finger.lower[2]], 0)
    if th[0] < finger.lower[0]:
        raise InvalidInputError(
            f"the motor at {np.degrees(motor):.3f}° would open θ1 to {np.degrees(th[0]):.3f}°, below its stop at "
            f"{np.degrees(finger.lower[0]):.3f}°",
            field="motor",
        )
    for j in range(3):
        if th[j] <= stops[j]:
            return th
        if j == 2:
            break
        th[j] = stops[j]
        th = solve_joint(finger, motor, th, j + 1)
    raise InvalidInputError(
        f"the motor at {np.degrees(motor):.3f}° is past the enveloping grasp at θ = {np.degrees(stops).round(3)}°",
        field="motor",
    )
