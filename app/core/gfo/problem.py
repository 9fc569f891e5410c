"""The grasp-force problem: contacts, external wrench and hand limits as plain arrays (`ForceProblem`).

Sign conventions (see grasp.py): f is the force the hand applies to the object, in contact frames;
equilibrium is G f = -w_ext, w_ext the external wrench on the object (weight + disturbance) about
`p_world_ref`; the motor torques are tau = tau_offset + J_h^T f, tau_offset e.g. the hand's own gravity
torques, and must satisfy |tau| <= tau_max on joints with a known (finite) limit.

An underactuated hand (a linkage transmission, `app.core.hand.transmission`) adds passive rows: each
passive joint's balance leaves a stop reaction s = J_p^T f + tau_p that must be 0 (the spring and the
linkage fix the joint's torque: an equality, not a free motor), >= 0 on its lower stop, <= 0 on its upper.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from app.core import defaults
from app.core.errors import InvalidInputError
from app.core.grasp import Contact, check_friction, grasp_matrix


@dataclass(frozen=True, eq=False)
class ForceProblem:
    """Everything the solvers need, as plain arrays (m contacts, k = 3 point / 4 soft, n joints).

    Immutable: the masks below are computed once per problem; build a new problem (`dataclasses.replace`)
    rather than writing into its arrays."""

    G: np.ndarray
    """(6, k m) grasp matrix about the reference point."""
    w_ext: np.ndarray
    """(6,) external wrench on the object (N, N m about the reference point); equilibrium G f = -w_ext."""
    mu: np.ndarray
    """(m,) friction coefficients."""
    R_world_contact: np.ndarray
    """(m, 3, 3) contact frames, to report forces in the world frame."""
    p_world_ref: np.ndarray
    """(3,) m, the point moments are taken about."""
    margin: float = 1.0
    """lambda >= 1: cones tightened to ||f_t|| <= (mu / lambda) f_n."""
    model: str = "point"
    """'point' (k = 3) or 'soft' (k = 4, torsional moment about the normal)."""
    torsion_mu: float = 0.0
    """m, soft model: |m_n| <= torsion_mu f_n (elliptic cone with the tangential force)."""
    J_h: np.ndarray | None = None
    """(k m, n) hand Jacobian in contact frames, or None (no torque limits)."""
    tau_max: np.ndarray | None = None
    """(n,) N m; NaN or inf = unknown, unconstrained."""
    tau_offset: np.ndarray | None = None
    """(n,) N m added to J_h^T f (e.g. the hand's gravity torques); zeros if None."""
    f_max: np.ndarray | None = None
    """(m,) N, maximum normal force per contact (inf = none)."""
    normal_budget: float | None = None
    """N, bound on the total normal force; needed by 'max_margin' unless every contact has f_max."""
    joint_names: tuple[str, ...] = ()
    """Names of the n actuated joints (defaults to q0, q1, ...)."""
    J_p: np.ndarray | None = None
    """(k m, e) passive rows: a passive joint's stop reaction is J_p^T f + tau_p (N m); None = none."""
    tau_p: np.ndarray | None = None
    """(e,) N m, the reactions' constant part (springs, gravity)."""
    stops: np.ndarray | None = None
    """(e,) 0: reaction = 0 (equality), +1: >= 0 (on the lower stop), -1: <= 0 (on the upper stop)."""
    passive_names: tuple[str, ...] = ()
    """Names of the e passive joints."""

    @property
    def n_passive(self) -> int:
        return 0 if self.J_p is None else self.J_p.shape[1]

    def passive_reaction(self, f: np.ndarray) -> np.ndarray:
        """(e,) N m, each passive joint's stop reaction J_p^T f + tau_p for forces f (k m,)."""
        if self.J_p is None or self.tau_p is None:
            return np.zeros(0)
        return cast(np.ndarray, self.J_p.T @ np.asarray(f, dtype=float).reshape(-1) + self.tau_p)

    def passive_violation(self, f: np.ndarray) -> float:
        """N m, how far forces f break the passive rows (0: every passive joint is balanced)."""
        if self.stops is None:
            return 0.0
        s = self.passive_reaction(f)
        bad = np.where(self.stops == 0, np.abs(s), np.maximum(0.0, -self.stops * s))
        return float(np.max(bad, initial=0.0))

    @property
    def n_contacts(self) -> int:
        return self.mu.size

    @property
    def k(self) -> int:
        """Force components per contact: 3 point, 4 soft."""
        return 3 if self.model == "point" else 4

    @property
    def n_joints(self) -> int:
        return 0 if self.J_h is None else self.J_h.shape[1]

    @cached_property
    def torque_mask(self) -> np.ndarray:
        """(n,) bool, joints with a finite limit."""
        return np.zeros(0, bool) if self.tau_max is None else np.isfinite(self.tau_max)

    @cached_property
    def touched_mask(self) -> np.ndarray:
        """(n,) bool, joints whose torque depends on the contact forces (non-zero column of J_h)."""
        return np.zeros(0, bool) if self.J_h is None else np.any(self.J_h != 0, axis=0)

    @cached_property
    def limited_mask(self) -> np.ndarray:
        """(n,) bool, joints with a finite limit whose torque depends on the contact forces."""
        return cast(np.ndarray, self.torque_mask & self.touched_mask)

    @cached_property
    def stuck_mask(self) -> np.ndarray:
        """(n,) bool, joints over their limit whatever the contact forces (untouched, |tau_offset| > tau_max)."""
        if self.J_h is None:
            return np.zeros(0, bool)
        assert self.tau_offset is not None and self.tau_max is not None  # force_problem sets them with J_h
        return cast(np.ndarray, self.torque_mask & ~self.touched_mask & (np.abs(self.tau_offset) > self.tau_max))

    @cached_property
    def torque_limit(self) -> np.ndarray:
        """(n,) N m, tau_max with NaN where unknown."""
        limit = np.zeros(0) if self.tau_max is None else np.where(self.torque_mask, self.tau_max, np.nan)
        limit.setflags(write=False)  # shared by every solution of this problem
        return limit

    @cached_property
    def cap_mask(self) -> np.ndarray:
        """(m,) bool, contacts with a finite normal-force cap."""
        return np.zeros(self.n_contacts, bool) if self.f_max is None else np.isfinite(self.f_max)


def object_wrench(
    mass: float,
    p_world_com: npt.ArrayLike,
    p_world_ref: npt.ArrayLike,
    gravity: npt.ArrayLike = defaults.GRAVITY,
    disturbance: npt.ArrayLike | None = None,
) -> np.ndarray:
    """(6,) external wrench on the object about p_world_ref: weight m g at the centre of mass + disturbance.

    `gravity` (3,) m/s^2 sets the direction (and g); `disturbance` (6,) N, N m about p_world_ref.
    """
    force = float(mass) * np.asarray(gravity, dtype=float).reshape(3)
    r = np.asarray(p_world_com, dtype=float).reshape(3) - np.asarray(p_world_ref, dtype=float).reshape(3)
    moment = [r[1] * force[2] - r[2] * force[1], r[2] * force[0] - r[0] * force[2], r[0] * force[1] - r[1] * force[0]]
    w = np.concatenate([force, moment])
    return w if disturbance is None else w + _vector(disturbance, 6, "disturbance")


def force_problem(
    contacts: Sequence[Contact],
    w_ext: npt.ArrayLike,
    *,
    p_world_ref: npt.ArrayLike,
    mu: npt.ArrayLike,
    margin: float = 1.0,
    model: str = "point",
    torsion_mu: float = 0.0,
    J_h: npt.ArrayLike | None = None,
    tau_max: npt.ArrayLike | None = None,
    tau_offset: npt.ArrayLike | None = None,
    f_max: npt.ArrayLike | None = None,
    normal_budget: float | None = None,
    joint_names: Sequence[str] | None = None,
    J_p: npt.ArrayLike | None = None,
    tau_p: npt.ArrayLike | None = None,
    stops: npt.ArrayLike | None = None,
    passive_names: Sequence[str] = (),
) -> ForceProblem:
    """Validate inputs and build a ForceProblem from contacts (see ForceProblem for the fields)."""
    m = len(contacts)
    if m == 0:
        raise InvalidInputError("no contacts: a grasp needs at least one contact", field="contacts")
    G = grasp_matrix(contacts, p_world_ref, model)
    if model == "soft" and not torsion_mu > 0:
        raise InvalidInputError("the soft-finger model needs torsion_mu > 0 (m)", field="torsion_mu")
    J, tmax, toff, names = _joint_data(J_h, tau_max, tau_offset, joint_names, G.shape[1])
    fcap = None if f_max is None else np.broadcast_to(np.asarray(f_max, dtype=float), (m,)).copy()
    if fcap is not None and np.any(fcap < 0):
        raise InvalidInputError("f_max must be >= 0 (N)", field="f_max")
    return ForceProblem(
        G=G,
        w_ext=_vector(w_ext, 6, "w_ext"),
        mu=check_friction(mu, margin, m),
        R_world_contact=np.stack([c.R_world_contact for c in contacts]),
        p_world_ref=_vector(p_world_ref, 3, "p_world_ref"),
        margin=float(margin),
        model=model,
        torsion_mu=float(torsion_mu),
        J_h=J,
        tau_max=tmax,
        tau_offset=toff,
        f_max=fcap,
        normal_budget=normal_budget,
        joint_names=names,
        **_passive_data(J_p, tau_p, stops, passive_names, G.shape[1]),
    )


def _passive_data(
    J_p: npt.ArrayLike | None,
    tau_p: npt.ArrayLike | None,
    stops: npt.ArrayLike | None,
    names: Sequence[str],
    n_rows: int,
) -> dict[str, Any]:
    if J_p is None:
        return {}
    J = np.asarray(J_p, dtype=float)
    if J.ndim != 2 or J.shape[0] != n_rows or not np.all(np.isfinite(J)):
        raise InvalidInputError(f"J_p must be a finite ({n_rows}, e) matrix, got shape {J.shape}", field="J_p")
    e = J.shape[1]
    if e == 0:
        return {}
    s = np.zeros(e) if stops is None else _vector(stops, e, "stops")
    if not np.all(np.isin(s, (-1.0, 0.0, 1.0))):
        raise InvalidInputError("stops must be 0, 1 or -1 per passive joint", field="stops")
    labels = tuple(names) if names else tuple(f"p{j}" for j in range(e))
    if len(labels) != e:
        raise InvalidInputError(f"passive_names must name all {e} passive joints", field="passive_names")
    t = np.zeros(e) if tau_p is None else _vector(tau_p, e, "tau_p")
    return {"J_p": J, "tau_p": t, "stops": s, "passive_names": labels}


def _joint_data(
    J_h: npt.ArrayLike | None,
    tau_max: npt.ArrayLike | None,
    tau_offset: npt.ArrayLike | None,
    joint_names: Sequence[str] | None,
    n_rows: int,
) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, tuple[str, ...]]:
    if J_h is None:
        if tau_max is not None:
            raise InvalidInputError("tau_max needs the hand Jacobian J_h", field="J_h")
        return None, None, None, ()
    J = np.asarray(J_h, dtype=float)
    if J.ndim != 2 or J.shape[0] != n_rows or not np.all(np.isfinite(J)):
        raise InvalidInputError(f"J_h must be a finite ({n_rows}, n) matrix, got shape {J.shape}", field="J_h")
    n = J.shape[1]
    tmax = np.full(n, np.inf) if tau_max is None else _vector(tau_max, n, "tau_max", finite=False)
    tmax = np.where(np.isnan(tmax), np.inf, tmax)
    if np.any(tmax < 0):
        raise InvalidInputError("tau_max must be >= 0 (N m); use NaN or inf for unknown", field="tau_max")
    toff = np.zeros(n) if tau_offset is None else _vector(tau_offset, n, "tau_offset")
    names = tuple(joint_names) if joint_names is not None else tuple(f"q{j}" for j in range(n))
    if len(names) != n:
        raise InvalidInputError(f"joint_names must name all {n} joints, got {len(names)}", field="joint_names")
    return J, tmax, toff, names


def _vector(v: npt.ArrayLike, n: int, name: str, finite: bool = True) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (n,) or (finite and not np.all(np.isfinite(a))):
        raise InvalidInputError(f"{name} must be {n} finite numbers, got shape {a.shape}", field=name)
    return a
