"""Document 000's two finger analyses and the friction use of a contact force, for any hand.

- Dynamic analysis (`step_torques`): the finger moves from its open to its closed pose along ADAMS
  STEP profiles over 3 s (`app.core.dynamics.step`); `inverse_dynamics` gives each joint's motor
  torque vs time. The hand's other joints stay at the closed pose.
- Static analysis (`force_map`): |F| of the fingertip force that given motor torques produce, over
  two joints' operating ranges (`app.core.statics.fingertip_force_map`). For a hand whose metadata
  has a planar model (tri8: A ∈ [−30°, 0], B ∈ [30°, 60°], `[extra.planar_model]`) those ranges are
  used; otherwise the finger's first two actuated joints (flexion first) over their limits.
- Friction use (`friction_use`, `margin_class_index`): ||f_t|| / (μ f_n) per contact, measured against
  the physical cone μ (not the λ-tightened one), and its class: inside, near the boundary, violated.

Pure numerics: the REST API serves these results and the workbench draws them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.core.contact import flexion_joints
from app.core.defaults import GRAVITY
from app.core.dynamics import inverse_dynamics, step
from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.kinematics import finger_actuated
from app.core.statics import fingertip_force_map

STEP_DURATION_S = 3.0  # s, document 000: the motion takes 3 s
STEP_SAMPLES = 151  # samples along the motion, both ends included
FORCE_MAP_GRID = 31  # angles per swept joint
DEFAULT_MAP_TORQUE = 0.1  # N·m, a motor whose limit is unknown pushes with this in the default force map

NEAR_USED = 0.9  # a force using more than 90 % of the friction is "near the cone's boundary"
VIOLATION_TOL = 1e-6  # relative: solver tolerance on ||f_t|| <= mu f_n
UNLOADED = 1e-6  # a contact force below this fraction of the largest one counts as none
MARGIN_CLASSES = ("inside", "near", "violated", "unknown")


# ---- dynamic analysis: torques along the STEP motion -------------------------------------------------


@dataclass(frozen=True)
class StepTorques:
    """Motor torques of one finger along STEP(t, 0, q_open, duration, q_closed)."""

    finger: str
    joints: tuple[str, ...]  # (k,) the finger's actuated joints, in the hand's actuated order
    t: np.ndarray  # (T,) s, from 0 to the duration
    q: np.ndarray  # (T, k) rad (m for prismatic), the joints' values along the motion
    tau: np.ndarray  # (T, k) N·m (N), the torque each motor delivers
    limits: np.ndarray  # (k,) N·m (N), the motors' limits; NaN or inf where unknown


def step_torques(
    hand: HandModel,
    finger: str,
    q_open: np.ndarray,
    q_closed: np.ndarray,
    gravity: npt.ArrayLike = GRAVITY,
    *,
    duration: float = STEP_DURATION_S,
    samples: int = STEP_SAMPLES,
) -> StepTorques:
    """Torques of `finger`'s joints along STEP(t, 0, q_open, duration, q_closed); other joints stay at q_closed.

    `q_open`, `q_closed`: (n_act,) rad in the hand's actuated order; `gravity`: m/s^2, hand base frame."""
    cols = finger_actuated(hand, finger)
    if not cols:
        raise InvalidInputError(f"finger '{finger}' has no actuated joint", field="finger")
    if not (np.isfinite(duration) and duration > 0.0) or samples < 2:
        raise InvalidInputError("the motion needs a positive duration (s) and at least 2 samples", field="duration")
    q_open, q_closed = hand.check_q(q_open), hand.check_q(q_closed)
    t = np.linspace(0.0, duration, samples)
    Q = np.tile(q_closed, (samples, 1))
    V, A = np.zeros_like(Q), np.zeros_like(Q)
    for i in cols:
        Q[:, i], V[:, i], A[:, i] = step(t, 0.0, float(q_open[i]), duration, float(q_closed[i]))
    tau = inverse_dynamics(hand, Q, V, A, gravity)
    names = tuple(hand.actuated_names[i] for i in cols)
    return StepTorques(finger, names, t, Q[:, cols], tau[:, cols], hand.torque_limits[cols])


# ---- static analysis: the fingertip force map --------------------------------------------------------


@dataclass(frozen=True)
class SweptJoints:
    """The two joints a force map sweeps and their angle grids."""

    index_a: int  # actuated index of the first swept joint (the map's rows)
    index_b: int  # actuated index of the second (the map's columns)
    a: np.ndarray  # (na,) rad
    b: np.ndarray  # (nb,) rad
    ranges_from: str  # where the angle ranges come from, in words


@dataclass(frozen=True)
class ForceMap:
    """|F| at a fingertip over two joints' angles, for fixed motor torques."""

    finger: str
    joint_a: str  # the rows' joint
    joint_b: str  # the columns' joint
    a: np.ndarray  # (na,) rad
    b: np.ndarray  # (nb,) rad
    force: np.ndarray  # (na, nb) N, NaN where the Jacobian is singular
    tau: np.ndarray  # (k,) N·m, the finger's actuated joints (`joints`)
    joints: tuple[str, ...]  # (k,) the finger's actuated joints, in the hand's actuated order
    ranges_from: str  # where the angle ranges come from


def _planar_ranges(hand: HandModel, finger: str, grid: int) -> SweptJoints | None:
    """The document's operating ranges, if the hand's metadata has a planar model naming this finger's joints."""
    planar = hand.metadata.get("extra", {}).get("planar_model")
    if not planar or "A_joint" not in planar:
        return None
    a_name, b_name = f"{finger}_{planar['A_joint']}", f"{finger}_{planar['B_joint']}"
    if a_name not in hand.actuated_names or b_name not in hand.actuated_names:
        return None
    (a0, a1), (b0, b1) = planar["A_operational"], planar["B_operational"]
    return SweptJoints(
        hand.actuated_names.index(a_name),
        hand.actuated_names.index(b_name),
        np.linspace(a0, a1, grid),
        np.linspace(b0, b1, grid),
        "the document's operating ranges",
    )


def swept_joints(hand: HandModel, finger: str, q: np.ndarray, grid: int = FORCE_MAP_GRID) -> SweptJoints:
    """The two joints a force map of `finger` sweeps (at configuration `q`, rad) and their angle grids."""
    planar = _planar_ranges(hand, finger, grid)
    if planar is not None:
        return planar
    flex = flexion_joints(hand, finger, q)
    swept = flex + [i for i in finger_actuated(hand, finger) if i not in flex]  # flexion first, then spread
    if len(swept) < 2:
        raise InvalidInputError(f"finger '{finger}' has fewer than two actuated joints to sweep", field="finger")
    ia, ib = swept[0], swept[1]
    a, b = (np.linspace(hand.lower[i], hand.upper[i], grid) for i in (ia, ib))
    return SweptJoints(ia, ib, a, b, "the joint limits")


def default_map_torques(hand: HandModel, finger: str) -> np.ndarray:
    """(k,) N·m: the finger's motor limits, `DEFAULT_MAP_TORQUE` where a limit is unknown."""
    limits = hand.torque_limits[finger_actuated(hand, finger)]
    return np.where(np.isfinite(limits), limits, DEFAULT_MAP_TORQUE)


def force_map(
    hand: HandModel, finger: str, tau: np.ndarray | tuple[float, ...] | None, q: np.ndarray, grid: int = FORCE_MAP_GRID
) -> ForceMap:
    """|F| over the swept joints for motor torques `tau` (N·m, the finger's actuated joints; default their
    limits), the hand's other joints at `q` (rad)."""
    cols = finger_actuated(hand, finger)
    tau = default_map_torques(hand, finger) if tau is None else np.asarray(tau, dtype=float).reshape(-1)
    if tau.size != len(cols):
        listed = ", ".join(hand.actuated_names[i] for i in cols)
        raise InvalidInputError(f"give {len(cols)} motor torques in mN·m ({listed}), got {tau.size}", field="torques")
    if grid < 2:
        raise InvalidInputError(f"the force map needs at least 2 angles per joint, got {grid}", field="grid")
    swept = swept_joints(hand, finger, q, grid)
    names = hand.actuated_names
    name_a, name_b = names[swept.index_a], names[swept.index_b]
    force = fingertip_force_map(hand, finger, tau, {name_a: swept.a, name_b: swept.b}, q_base=q)
    return ForceMap(
        finger, name_a, name_b, swept.a, swept.b, force, tau, tuple(names[i] for i in cols), swept.ranges_from
    )


# ---- friction use of contact forces ------------------------------------------------------------------


def friction_use(f_contact: np.ndarray, mu: float) -> np.ndarray:
    """(m,) ||f_t|| / (mu f_n) per contact (dimensionless): the share of the available (untightened)
    friction a force uses. 0 for no force (or solver noise on an unloaded contact) and for a purely
    normal push; inf for a force pulling on the object; NaN where the force is unknown.

    `f_contact`: (m, 3+) N, per contact in its frame (f_x, f_y, f_n[, m_n])."""
    f = np.asarray(f_contact, dtype=float).reshape(len(f_contact), -1)
    tangential, normal = np.linalg.norm(f[:, :2], axis=1), f[:, 2]
    magnitude = np.hypot(tangential, normal)
    finite = magnitude[np.isfinite(magnitude)]
    negligible = UNLOADED * (finite.max() if finite.size else 0.0)  # solver noise on an unloaded contact
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # inf and NaN are sorted out below
        used = tangential / (mu * normal)
    used = np.where(magnitude <= negligible, 0.0, used)  # no force (or only noise): nothing to slip
    used = np.where((tangential == 0.0) & (normal >= 0.0), 0.0, used)  # a purely normal force
    return np.where((normal < -negligible), np.inf, used)  # pulling on the object: never allowed


def margin_class_index(f_contact: np.ndarray, mu: float) -> np.ndarray:
    """Per contact 0 inside (uses <= 90 % of the friction), 1 near (90 .. 100 %), 2 violated (slips),
    3 unknown (no force: NaN, e.g. an infeasible plan whose relaxed forces are not computed yet).

    Measured against the physical cone mu, not the lambda-tightened one drawn: a minimum-force plan
    with lambda = 1.2 sits on the tightened boundary, 83 % of the friction, and is shown inside."""
    f = np.asarray(f_contact, dtype=float).reshape(len(f_contact), -1)
    used = friction_use(f, mu)
    violated = ~np.isfinite(used) | (used > 1.0 + VIOLATION_TOL)
    index = np.where(violated, 2, np.where(used > NEAR_USED, 1, 0))
    return np.where(np.isnan(f).any(axis=1), 3, index)


def margin_classes(f_contact: np.ndarray, mu: float) -> list[str]:
    """The names of `margin_class_index`: 'inside', 'near', 'violated' or 'unknown' per contact."""
    return [MARGIN_CLASSES[i] for i in margin_class_index(f_contact, mu)]
