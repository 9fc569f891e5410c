"""Grasp matrix, hand Jacobian and friction cones: hand-independent grasp statics on plain arrays.

Conventions.
- A contact frame has columns x, y (tangents) and z = the inward surface normal, pointing INTO the object.
  Without a tangent hint the tangents follow one deterministic rule (`frame_from_normal`): a = the world
  axis least aligned with z (on ties the later axis: z before y before x), x = z × a / |z × a|, y = z × x.
  For a normal within 54.7° of horizontal a is world z, so x is the horizontal tangent and y the tangent
  pointing down (−world z projected on the tangent plane): on document 000's great circle x is the in-plane
  tangent (counter-clockwise seen from +z) and y = −world z, the frames its printed forces are written in.
- The contact force f_i (contact frame, N) is the force the hand applies to the object; with the
  soft-finger model a fourth component m_i (N m) is the torsional moment about the normal.
- G f is the wrench (force N, moment N m about `p_world_ref`) the contacts apply to the object, so
  static equilibrium under an external wrench w_ext is G f = -w_ext (document 000: G F_p = -F_0).
- The motor torques that realise f are tau = J_h^T f, J_h the hand Jacobian in contact frames.
- Friction margin lambda >= 1 (document 000) tightens every cone to ||f_t|| <= (mu / lambda) f_n.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from app.core.errors import InvalidInputError

MODELS = ("point", "soft")
_NO_LABELS = {"link": None, "finger": None, "phalanx": None, "gap": 0.0}


@dataclass(frozen=True, eq=False)
class Contact:
    """One contact between a hand link and the object."""

    p_world: np.ndarray
    """(3,) m, contact point in the world frame."""
    R_world_contact: np.ndarray
    """(3, 3) rotation; columns x, y = tangents, z = inward normal (into the object)."""
    link: str | None = None
    """Hand link touching the object, if known."""
    finger: str | None = None
    """Finger the link belongs to, if known."""
    phalanx: int | None = None
    """Phalanx index along the finger, 0 = proximal."""
    gap: float = 0.0
    """m, signed distance: > 0 separation, < 0 penetration."""

    def __post_init__(self) -> None:
        p = np.array(self.p_world, dtype=float).reshape(-1)
        R = np.array(self.R_world_contact, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidInputError(f"contact p_world must be 3 finite numbers, got {self.p_world!r}", field="p_world")
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise InvalidInputError("contact R_world_contact must be a finite 3x3 matrix", field="R_world_contact")
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise InvalidInputError("contact R_world_contact must be a right-handed rotation", field="R_world_contact")
        p.setflags(write=False)
        R.setflags(write=False)
        object.__setattr__(self, "p_world", p)
        object.__setattr__(self, "R_world_contact", R)

    @classmethod
    def unchecked(cls, p_world: np.ndarray, R_world_contact: np.ndarray, **labels: Any) -> Contact:
        """A contact from values the caller built and knows to be valid (finite p, rotation R): no checks.

        For the contact detector's hot path; everything a user gives goes through the checked constructor.
        """
        contact = object.__new__(cls)
        fields = {"p_world": p_world, "R_world_contact": R_world_contact, **_NO_LABELS, **labels}
        contact.__dict__.update(fields)  # frozen: fill the fields directly, as object.__setattr__ would
        return contact

    @classmethod
    def batch(
        cls, p_world: np.ndarray, R_world_contact: np.ndarray, labels: Sequence[dict[str, Any]], gaps: Sequence[float]
    ) -> list[Contact]:
        """`unchecked` contacts from stacked values: p_world (m, 3), R_world_contact (m, 3, 3), per-contact
        labels (link, finger, phalanx) and gaps (m). The rows become the contacts' (read-only) arrays."""
        p_world, R_world_contact = np.asarray(p_world, dtype=float), np.asarray(R_world_contact, dtype=float)
        p_world.setflags(write=False)
        R_world_contact.setflags(write=False)
        out: list[Contact] = []
        for p, R, label, gap in zip(p_world, R_world_contact, labels, gaps, strict=True):
            contact = object.__new__(cls)
            contact.__dict__.update(label, p_world=p, R_world_contact=R, gap=gap)
            out.append(contact)
        return out

    @property
    def normal(self) -> np.ndarray:
        """(3,) inward unit normal in the world frame."""
        return self.R_world_contact[:, 2]


def contact_from_normal(
    p_world: npt.ArrayLike, n_inward: npt.ArrayLike, tangent_hint: npt.ArrayLike | None = None, **labels: Any
) -> Contact:
    """A contact at `p_world` whose z axis is `n_inward` (normalised).

    x is `tangent_hint` projected on the tangent plane; without a hint, the deterministic rule of
    `frame_from_normal`. y = z x x (right-handed).
    `labels` are passed to Contact (link, finger, phalanx, gap).
    """
    z = np.asarray(n_inward, dtype=float).reshape(-1)
    norm = np.linalg.norm(z) if z.shape == (3,) else 0.0
    if not (math.isfinite(norm) and norm > 1e-12):
        raise InvalidInputError(f"contact normal must be a non-zero 3-vector, got {n_inward!r}", field="normal")
    hint = None if tangent_hint is None else np.asarray(tangent_hint, float).reshape(3)
    R = frame_from_normal(z / norm, hint)
    if R is None:
        raise InvalidInputError(
            "tangent_hint is parallel to the normal; give a direction across it", field="tangent_hint"
        )
    if hint is not None:  # a tiny hint's projection can lose its length to underflow: check the frame
        try:
            return Contact(cast(np.ndarray, p_world), R, **labels)
        except InvalidInputError as exc:
            if exc.field != "R_world_contact":
                raise
            raise InvalidInputError(
                f"tangent_hint {tangent_hint!r} gives no frame (too small or nearly parallel to the normal); "
                "give a direction across it",
                field="tangent_hint",
            ) from None
    p = np.array(p_world, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"contact p_world must be 3 finite numbers, got {p_world!r}", field="p_world")
    p.setflags(write=False)
    R.setflags(write=False)
    return Contact.unchecked(p, R, **labels)  # without a hint R is a rotation by construction (|z x a| >= 0.8)


def frame_from_normal(z: np.ndarray, hint: np.ndarray | None = None) -> np.ndarray | None:
    """(3, 3) right-handed frame with z = the unit normal `z` and y = z x x; None if `hint` is parallel to z.

    x = `hint` projected on the tangent plane; without a hint x = z x a / |z x a|, a = the world axis least
    aligned with z, the later axis on ties (z before y before x), so y = -a projected on the tangent plane:
    a horizontal x and a downward y whenever a is world z (see the module docstring).
    Plain float arithmetic: the contact detector calls this for every contact of every live update.
    """
    z0, z1, z2 = float(z[0]), float(z[1]), float(z[2])
    if hint is None:
        a = (abs(z0), abs(z1), abs(z2))
        i = 2 if a[2] <= a[0] and a[2] <= a[1] else (1 if a[1] <= a[0] else 0)
        h0, h1, h2 = (1.0 if i == 0 else 0.0), (1.0 if i == 1 else 0.0), (1.0 if i == 2 else 0.0)
        x0, x1, x2 = z1 * h2 - z2 * h1, z2 * h0 - z0 * h2, z0 * h1 - z1 * h0  # z x a
    else:
        h0, h1, h2 = float(hint[0]), float(hint[1]), float(hint[2])
        d = h0 * z0 + h1 * z1 + h2 * z2
        x0, x1, x2 = h0 - d * z0, h1 - d * z1, h2 - d * z2
    n = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if n < 1e-9:
        return None
    x0, x1, x2 = x0 / n, x1 / n, x2 / n
    y0, y1, y2 = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0
    return np.array([[x0, y0, z0], [x1, y1, z1], [x2, y2, z2]])


def frames_from_normals(Z: np.ndarray) -> np.ndarray:
    """(m, 3, 3) `frame_from_normal(z)` (no hint) for each unit normal row of `Z` (m, 3), in one batch.

    The same float operations as frame_from_normal, so the frames agree with it to the last bit (up to
    the sign of exact zeros).
    """
    Z = np.asarray(Z, dtype=float).reshape(-1, 3)
    m = len(Z)
    axis = 2 - np.abs(Z[:, ::-1]).argmin(axis=1)  # the world axis least aligned with z, the later one on ties
    A = _EYE3[axis]
    C = Z[:, _CROSS_Z] * A[:, _CROSS_X]
    X = C[:, :3] - C[:, 3:]  # z x a
    X2 = X * X
    X /= np.sqrt(X2[:, 0] + X2[:, 1] + X2[:, 2])[:, None]  # >= sqrt(2/3): the axis is >= 54.7 deg from z
    R = np.empty((m, 3, 3))
    R[:, :, 0] = X
    C = Z[:, _CROSS_Z] * X[:, _CROSS_X]
    np.subtract(C[:, :3], C[:, 3:], out=R[:, :, 1])  # y = z x x
    R[:, :, 2] = Z
    return R


_EYE3 = np.eye(3)
_CROSS_Z, _CROSS_X = np.array([1, 2, 0, 2, 0, 1]), np.array([2, 0, 1, 1, 2, 0])  # (z x x)_i = z_j x_k - z_k x_j


def _check_model(model: str) -> int:
    if model not in MODELS:
        raise InvalidInputError(f"unknown contact model {model!r}; valid: {', '.join(MODELS)}", field="model")
    return 3 if model == "point" else 4


def grasp_matrix(contacts: Sequence[Contact], p_world_ref: npt.ArrayLike, model: str = "point") -> np.ndarray:
    """(6, 3m) point contact with friction or (6, 4m) soft finger; rows force (N) then moment about p_world_ref.

    The torsional-friction coefficient of the soft model bounds the fourth component in the cone
    (see `cone_margin`); it does not enter G.
    """
    k = _check_model(model)
    ref = np.asarray(p_world_ref, dtype=float).reshape(3)
    m = len(contacts)
    if not m:
        return np.zeros((6, 0))
    R = np.stack([c.R_world_contact for c in contacts])  # (m, 3, 3)
    r = np.stack([c.p_world for c in contacts]) - ref  # (m, 3)
    blocks = np.zeros((6, m, k))
    blocks[:3, :, :3] = R.transpose(1, 0, 2)
    r0, r1, r2 = r[:, 0, None], r[:, 1, None], r[:, 2, None]
    R0, R1, R2 = R[:, 0], R[:, 1], R[:, 2]  # rows of each frame, (m, 3)
    blocks[3, :, :3] = r1 * R2 - r2 * R1  # r x (each column of R): skew(r) @ R
    blocks[4, :, :3] = r2 * R0 - r0 * R2
    blocks[5, :, :3] = r0 * R1 - r1 * R0
    if k == 4:
        blocks[3:, :, 3] = R[:, :, 2].T
    return blocks.reshape(6, k * m)


def hand_jacobian(
    contacts: Sequence[Contact],
    J_points: np.ndarray | Sequence[np.ndarray],
    J_angular: Sequence[np.ndarray] | None = None,
) -> np.ndarray:
    """(3m, n) hand Jacobian in contact frames: block i = R_world_contact_i^T J_points[i].

    J_points[i] is the (3, n) world-frame linear Jacobian of contact point i on the hand, in actuated
    coordinates. With `J_angular` (the (3, n) angular Jacobians of the touching links) a fourth row per
    contact, n_i^T J_angular[i], maps the soft-finger torsional moment: the result is (4m, n).
    """
    if isinstance(J_points, np.ndarray) and J_points.ndim == 3:  # already stacked (m, 3, n)
        J_stack = J_points.astype(float, copy=False)
        if J_stack.shape[:2] != (len(contacts), 3):
            raise InvalidInputError(
                f"J_points must hold one (3, n) Jacobian per contact ({len(contacts)})", field="J_points"
            )
        n = J_stack.shape[2]
    else:
        J_points = [np.asarray(J, dtype=float) for J in J_points]
        if len(J_points) != len(contacts) or any(J.ndim != 2 or J.shape[0] != 3 for J in J_points):
            raise InvalidInputError(
                f"J_points must hold one (3, n) Jacobian per contact ({len(contacts)})", field="J_points"
            )
        n = J_points[0].shape[1] if J_points else 0
        if any(J.shape[1] != n for J in J_points):
            raise InvalidInputError(
                "all J_points must have the same number of columns (actuated joints)", field="J_points"
            )
        J_stack = np.stack(J_points) if J_points else np.zeros((0, 3, n))
    if not contacts:
        return np.zeros((0, n))
    R = np.stack([c.R_world_contact for c in contacts])
    blocks = R.transpose(0, 2, 1) @ J_stack  # (m, 3, n): R_i^T J_i, one batched product
    if J_angular is None:
        return cast(np.ndarray, blocks.reshape(-1, n))
    J_angular = [np.asarray(J, dtype=float).reshape(3, n) for J in J_angular]
    rows = [np.vstack([b, c.normal @ Jw]) for b, c, Jw in zip(blocks, contacts, J_angular, strict=True)]
    return np.vstack(rows)


# --- friction cones -------------------------------------------------------------------------------


def check_margin(margin: float, where: str = "") -> float:
    """Document 000's stability margin lambda: a finite number >= 1 (the one statement of that rule)."""
    if not (math.isfinite(margin) and margin >= 1.0):
        raise InvalidInputError(f"{where}margin λ must be >= 1, got {margin}", field="margin")
    return float(margin)


def check_friction(mu: npt.ArrayLike, margin: float = 1.0, n_contacts: int | None = None) -> np.ndarray:
    """Validate mu (scalar or one per contact, >= 0) and lambda >= 1; return mu as an (m,) array."""
    check_margin(margin)
    mu = np.asarray(mu, dtype=float).reshape(-1)
    if n_contacts is not None:
        if mu.size == 1:
            mu = np.full(n_contacts, mu[0])
        elif mu.size != n_contacts:
            raise InvalidInputError(f"mu must be a scalar or one per contact ({n_contacts}), got {mu.size}", field="mu")
    if not np.all(np.isfinite(mu)) or np.any(mu < 0):
        raise InvalidInputError("friction coefficient μ must be finite and >= 0", field="mu")
    return mu


def cone_half_angle(mu: float, margin: float = 1.0) -> float:
    """rad, half-angle of the margin-tightened cone: atan(mu / lambda)."""
    check_friction(mu, margin)
    return math.atan(mu / margin)


def cone_margin(
    f_contact: npt.ArrayLike,
    mu: npt.ArrayLike,
    margin: float = 1.0,
    torsion_mu: float = 0.0,
    *,
    checked: bool = True,
) -> np.ndarray:
    """N, (mu/lambda) f_n - ||f_t||, per contact (>= 0 inside the tightened cone).

    `f_contact` is (m, 3) point forces or (m, 4) soft-finger forces (fx, fy, fn, m_n); for the soft
    model the tangential norm is ||(fx, fy, mu m_n / torsion_mu)||, i.e. the elliptic cone
    (f_t / mu)^2 + (m_n / torsion_mu)^2 <= (f_n / lambda)^2, with torsion_mu in m.
    `checked=False` skips validating mu and lambda (callers holding validated (m,) arrays: gfo).
    """
    f = np.atleast_2d(np.asarray(f_contact, dtype=float))
    mu_m = check_friction(mu, margin, f.shape[0]) if checked else cast(np.ndarray, mu)  # unchecked: (m,) arrays
    tangential = np.hypot(f[:, 0], f[:, 1])
    if f.shape[1] == 4:
        if torsion_mu <= 0:
            raise InvalidInputError("soft-finger forces need torsion_mu > 0 (m)", field="torsion_mu")
        tangential = np.hypot(tangential, mu_m * f[:, 3] / torsion_mu)
    return cast(np.ndarray, (mu_m / margin) * f[:, 2] - tangential)


def cone_edges(mu: float, n_edges: int = 8, margin: float = 1.0) -> np.ndarray:
    """(n_edges, 3) edges of the polyhedral cone inscribed in the tightened cone, unit normal component.

    Edge j = ((mu/lambda) cos(2 pi j / k), (mu/lambda) sin(2 pi j / k), 1) in the contact frame: the
    polyhedral cone lies inside the circular one (a conservative approximation).
    """
    check_friction(mu, margin)
    if n_edges < 3:
        raise InvalidInputError(f"a polyhedral cone needs n_edges >= 3, got {n_edges}", field="n_edges")
    theta = 2 * np.pi * np.arange(n_edges) / n_edges
    s = mu / margin
    return np.column_stack([s * np.cos(theta), s * np.sin(theta), np.ones(n_edges)])
