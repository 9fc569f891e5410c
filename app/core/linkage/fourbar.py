"""One planar four-bar, solved in closed form: crank angle from rocker angle and back, velocity ratio, angles.

The four-bar lives in the frame of its ground link (a phalanx): the crank pivot O at the origin, the rocker
pivot G at (ground, 0). The crank tip is P = crank·e(α), the rocker tip Q = G + rocker·e(φ), the coupler
joins them, |P − Q| = coupler; e(x) = (cos x, sin x). Document 003's first linkage o1o2p2p1 is O = o1,
G = o2, P = p1, Q = p2 with crank a1 = |o1p1|, coupler b1 = |p1p2|, rocker c1 = |o2p2|, ground l1; its second
linkage o2o3p4p3 is O = o2, G = o3, P = p3, Q = p4 with a2, b2, c2 and ground l2.

For a given rocker angle the loop closes in two ways, P on either side of the line O→Q: `branch` = +1 puts P
to the left of O→Q (cross(Q, P) > 0), −1 to the right. The same branch is kept when solving the other way
(rocker from crank), so the two maps are inverses of each other.

Every function broadcasts over numpy arrays (designs × configurations) and returns NaN where the loop cannot
close; `Pose.margin` says by how much it fails (> 0 = unassemblable), so the vectorised design code can
turn it into a constraint, and the scalar callers raise `UnassemblableError` (never clamped).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.core.errors import InvalidInputError

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FourBar:
    """Link lengths (m, > 0; floats, or arrays of one value per design) and the assembly branch (+1 or −1)."""

    ground: ArrayLike  # |OG|, m: the phalanx between the two pivots
    crank: ArrayLike  # |OP|, m: the driving link
    coupler: ArrayLike  # |PQ|, m
    rocker: ArrayLike  # |GQ|, m: the driven link
    branch: int = 1  # +1: P left of the line O→Q; −1: right of it

    def __post_init__(self) -> None:
        if self.branch not in (1, -1):
            raise InvalidInputError(f"four-bar branch {self.branch!r} unknown; valid: +1, -1", field="branch")
        for name in ("ground", "crank", "coupler", "rocker"):
            value = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(value) & (value > 0.0)):
                raise InvalidInputError(f"four-bar {name} length must be finite and > 0 m, got {value}", field=name)


def grashof(bar: FourBar) -> Array:
    """True where shortest + longest ≤ the sum of the other two (Grashof: the shortest link turns fully)."""
    lengths = np.sort(np.stack(np.broadcast_arrays(*_lengths(bar)), axis=-1), axis=-1)
    return np.asarray(lengths[..., 0] + lengths[..., 3] <= lengths[..., 1] + lengths[..., 2])


def _lengths(bar: FourBar) -> tuple[Array, Array, Array, Array]:
    return tuple(np.asarray(x, dtype=float) for x in (bar.ground, bar.crank, bar.coupler, bar.rocker))  # type: ignore[return-value]


def rocker_tip(bar: FourBar, phi: ArrayLike) -> Array:
    """Q = G + rocker·e(φ), shape (..., 2), m."""
    g, _, _, c = _lengths(bar)
    phi = np.asarray(phi, dtype=float)
    return np.stack(np.broadcast_arrays(g + c * np.cos(phi), c * np.sin(phi)), axis=-1)


def crank_tip(bar: FourBar, alpha: ArrayLike) -> Array:
    """P = crank·e(α), shape (..., 2), m."""
    _, a, _, _ = _lengths(bar)
    alpha = np.asarray(alpha, dtype=float)
    return np.stack(np.broadcast_arrays(a * np.cos(alpha), a * np.sin(alpha)), axis=-1)


@dataclass(frozen=True)
class Pose:
    """The closed loop at one rocker angle (arrays broadcast over designs × configurations)."""

    phi: Array  # rocker angle φ, rad
    alpha: Array  # crank angle α, rad (NaN where the loop cannot close)
    p: Array  # (..., 2) crank tip P, m
    q: Array  # (..., 2) rocker tip Q, m
    cosine: Array  # cos of the angle at O between O→Q and O→P; |cosine| > 1: the loop cannot close

    @property
    def margin(self) -> Array:
        """|cosine| − 1: ≤ 0 where the loop closes, > 0 (dimensionless) by how much it does not."""
        return np.asarray(np.abs(self.cosine) - 1.0, dtype=float)


def pose(bar: FourBar, phi: ArrayLike) -> Pose:
    """Close the loop for the rocker at φ (rad): the crank on `bar.branch`, by the law of cosines (P is O→Q
    turned by ±η and scaled to the crank, so no trigonometry beyond φ's and one arctan2)."""
    _, a, b, _ = _lengths(bar)
    phi = np.asarray(phi, dtype=float)
    q = rocker_tip(bar, phi)
    r = np.hypot(q[..., 0], q[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        cosine = np.asarray((a * a + r * r - b * b) / (2.0 * a * r), dtype=float)
        sine = bar.branch * np.sqrt(1.0 - cosine * cosine)  # NaN where |cosine| > 1
        scale = a / r
    ux, uy = q[..., 0] * scale, q[..., 1] * scale
    p = np.stack([cosine * ux - sine * uy, cosine * uy + sine * ux], axis=-1)
    return Pose(phi, np.asarray(np.arctan2(p[..., 1], p[..., 0]), dtype=float), p, q, cosine)


def crank_angle(bar: FourBar, phi: ArrayLike) -> Array:
    """α (rad) of the crank for the rocker at φ (rad), in the ground frame; NaN where the loop cannot close."""
    return pose(bar, phi).alpha


def rocker_angle(bar: FourBar, alpha: ArrayLike) -> Array:
    """φ (rad) of the rocker for the crank at α (rad), on the same branch and where dα/dφ > 0; NaN if none.

    A crank angle is met at two rocker angles (mirror images about the line G→P): on a Grashof linkage whose
    rocker turns fully both can lie on one branch, once on the way out and once on the way back. We take the
    one where the crank advances with the rocker (the finger's working half: the motor flexes the joint)."""
    g, _, b, c = _lengths(bar)
    p = crank_tip(bar, alpha)
    sx, sy = p[..., 0] - g, p[..., 1]
    r = np.hypot(sx, sy)
    with np.errstate(divide="ignore", invalid="ignore"):
        cos_zeta = (c * c + r * r - b * b) / (2.0 * c * r)
        zeta = np.arccos(np.where(np.abs(cos_zeta) <= 1.0, cos_zeta, np.nan))
    base = np.arctan2(sy, sx)
    candidates = np.stack([base + zeta, base - zeta], axis=-1)
    q = rocker_tip(bar, candidates)  # (..., 2 candidates, 2)
    at = Pose(
        candidates,
        np.asarray(alpha, dtype=float)[..., None] + 0 * candidates,
        p[..., None, :] + 0 * q,
        q,
        np.zeros_like(candidates),
    )
    side = q[..., 0] * p[..., None, 1] - q[..., 1] * p[..., None, 0]  # cross(Q, P) per candidate
    good = (bar.branch * side > 0) & (crank_rate(bar, at) > 0)
    pick = np.argmax(good, axis=-1)[..., None]
    chosen = np.take_along_axis(candidates, pick, axis=-1)[..., 0]
    return np.asarray(np.where(np.any(good, axis=-1), chosen, np.nan), dtype=float)


def crank_rate(bar: FourBar, at: Pose) -> Array:
    """dα/dφ: crank rate per unit rocker rate, from the derivative of |P − Q|² = coupler² (implicit function).

    Infinite at a dead point (coupler along the crank: the rocker does not move when the crank turns)."""
    g = np.asarray(bar.ground, dtype=float)
    (px, py), (qx, qy) = (at.p[..., 0], at.p[..., 1]), (at.q[..., 0], at.q[..., 1])
    # (P − Q)·dQ/dφ over (P − Q)·dP/dα, with dP/dα = (−Py, Px) and dQ/dφ = (−Qy, Qx − g)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(((qx - px) * qy + (py - qy) * (qx - g)) / ((qx - px) * py + (py - qy) * px), dtype=float)


def instant_centre_offset(bar: FourBar, at: Pose) -> Array:
    """d (m): signed distance from G to where the coupler line meets the ground line O→G, positive beyond G.

    By Kennedy's three-centre theorem dα/dφ = d / (d + ground) (document 003's d2, d3); infinite when the
    coupler is parallel to the ground."""
    p, q = at.p, at.q
    with np.errstate(divide="ignore", invalid="ignore"):
        x = q[..., 0] - q[..., 1] * (p[..., 0] - q[..., 0]) / (p[..., 1] - q[..., 1])
    return np.asarray(x - np.asarray(bar.ground, dtype=float), dtype=float)


def transmission_angle(bar: FourBar, at: Pose) -> Array:
    """μ (rad, in [0, π]): the angle at Q between the coupler Q→P and the rocker Q→G (90° is ideal)."""
    g, _, b, c = _lengths(bar)
    (px, py), (qx, qy) = (at.p[..., 0], at.p[..., 1]), (at.q[..., 0], at.q[..., 1])
    cos_mu = ((px - qx) * (g - qx) - (py - qy) * qy) / (b * c)  # (P − Q)·(G − Q) / (|PQ| |QG|)
    return np.asarray(np.arccos(np.clip(cos_mu, -1.0, 1.0)), dtype=float)  # |cos| ≤ 1 up to rounding


def ground_angle(phi: ArrayLike) -> Array:
    """∠OGQ (rad, in [0, π]) for the rocker at φ: the angle at the rocker pivot between G→O and G→Q (document
    003's γ = ∠o1o2p2)."""
    return np.asarray(np.abs(np.angle(-np.exp(1j * np.asarray(phi, dtype=float)))), dtype=float)
