"""Document 000's two finger analyses and the friction use of a contact force, for any hand.

- Dynamic analysis (`step_torques`): the finger moves from its open to its closed pose along ADAMS
  STEP profiles over 3 s (`app.core.dynamics.step`); `inverse_dynamics` gives each joint's motor
  torque vs time. The hand's other joints stay at the closed pose.
- Static analysis (`force_map`): |F| of the fingertip force that given motor torques produce, over
  two joints' operating ranges (`app.core.statics.fingertip_force_map`). For a hand whose metadata
  has a planar model (tri8: A ∈ [−30°, 0], B ∈ [30°, 60°], `[extra.planar_model]`) those ranges are
  used; otherwise the finger's first two actuated joints (flexion first) over their limits.
- Both are transmission-aware (`app.core.hand.transmission`): the inputs are the finger's motors
  (`finger_motors`). A linear hand's motors are its coordinates, so nothing changes there. A linkage finger
  (linkage3) has one motor for θ1, θ2, θ3: along the motion its torque is t = P (τ_req + τ_s) (θ1's balance),
  and what the passive joints need beyond their springs and the linkage, E (τ_req + τ_s), is reported as
  `passive_tau` (it must come from the stops or an object; the motor cannot supply it); the force map's
  coordinate torques are τ = Aᵀ t − τ_s, not independent motors.
- Friction use (`friction_use`, `margin_class_index`): ||f_t|| / (μ f_n) per contact, measured against
  the physical cone μ (not the λ-tightened one), and its class: inside, near the boundary, violated.

Pure numerics: the REST API serves these results and the workbench draws them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.core.contact import flexion_joints
from app.core.defaults import GRAVITY
from app.core.dynamics import inverse_dynamics, step
from app.core.errors import InvalidInputError, SingularConfigurationError, UnassemblableError
from app.core.hand import HandModel
from app.core.kinematics import finger_actuated
from app.core.statics import SINGULAR_RCOND, finger_jacobian, fingertip_force_map, tip_force

STEP_DURATION_S = 3.0  # s, document 000: the motion takes 3 s
STEP_SAMPLES = 151  # samples along the motion, both ends included
FORCE_MAP_GRID = 31  # angles per swept joint
DEFAULT_MAP_TORQUE = 0.1  # N·m, a motor whose limit is unknown pushes with this in the default force map

NEAR_USED = 0.9  # a force using more than 90 % of the friction is "near the cone's boundary"
VIOLATION_TOL = 1e-6  # relative: solver tolerance on ||f_t|| <= mu f_n
UNLOADED = 1e-6  # a contact force below this fraction of the largest one counts as none
MARGIN_CLASSES = ("inside", "near", "violated", "unknown")


# ---- dynamic analysis: torques along the STEP motion -------------------------------------------------


def finger_motors(hand: HandModel, finger: str) -> list[int]:
    """Indices (in `hand.transmission.motors`) of the motors that move a finger: a linear hand's are
    `finger_actuated`; a linkage finger's θ1, θ2, θ3 count as its one motor."""
    tr, cols = hand.transmission, set(finger_actuated(hand, finger))
    direct = [k for k, i in enumerate(tr.direct) if i in cols]
    linked = [len(tr.direct) + k for k, d in enumerate(tr.linkages) if cols & set(d.index)]
    return direct + linked


@dataclass(frozen=True)
class StepTorques:
    """Motor torques of one finger along STEP(t, 0, q_open, duration, q_closed)."""

    finger: str
    joints: tuple[str, ...]  # (k,) the finger's motors (`finger_motors`; a linear hand's: its actuated joints)
    t: np.ndarray  # (T,) s, from 0 to the duration
    q: np.ndarray  # (T, k) rad (m for prismatic), the motors' angles along the motion
    tau: np.ndarray  # (T, k) N·m (N), the torque each motor delivers
    limits: np.ndarray  # (k,) N·m (N), the motors' limits; NaN or inf where unknown
    passive: tuple[str, ...] = ()  # (p,) the finger's spring-loaded passive joints (linkage fingers)
    passive_tau: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (T, p) N·m: what each passive
    # joint needs beyond its spring and the linkage, E (τ_req + τ_s): from a stop (≥ 0 on its lower stop) or an
    # object, never from the motor. 0 everywhere: the motor alone drives this motion.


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
    tr = hand.transmission
    if tr.kind == "linear":
        names = tuple(hand.actuated_names[i] for i in cols)
        return StepTorques(finger, names, t, Q[:, cols], tau[:, cols], hand.torque_limits[cols])
    motors = finger_motors(hand, finger)
    rows = [i for d in tr.linkages if d.mode == "enveloping" for i in d.index[1:]]  # statics' E rows
    own = [r for r, i in enumerate(rows) if i in cols]
    theta, t_motor, passive = np.zeros((samples, len(motors))), np.zeros((samples, len(motors))), []
    for k in range(samples):
        P, E, _, tau_s = tr.statics(Q[k])
        theta[k] = tr.motor_angles(Q[k])[motors]
        t_motor[k] = (P @ (tau[k] + tau_s))[motors]
        passive.append((E @ (tau[k] + tau_s))[own])
    return StepTorques(
        finger,
        tuple(tr.motors[m] for m in motors),
        t,
        theta,
        t_motor,
        hand.motor_limits[motors],
        tuple(hand.actuated_names[rows[r]] for r in own),
        np.array(passive).reshape(samples, len(own)),
    )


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
    tau: np.ndarray  # (k,) N·m, the finger's motors (`joints`)
    joints: tuple[str, ...]  # (k,) the finger's motors (`finger_motors`; a linear hand's: its actuated joints)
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
    """(k,) N·m: the finger's motor limits (`finger_motors`), `DEFAULT_MAP_TORQUE` where a limit is unknown."""
    limits = hand.motor_limits[finger_motors(hand, finger)]
    return np.where(np.isfinite(limits), limits, DEFAULT_MAP_TORQUE)


def _linkage_force_map(
    hand: HandModel, finger: str, motors: list[int], tau: np.ndarray, swept: SweptJoints, q: np.ndarray
) -> np.ndarray:
    """|F| (N) over the grid for a finger with a linkage: the coordinates carry τ = Aᵀ t − τ_s (the finger's
    motors at `tau`, the hand's others at 0) and F = (Jᵀ)⁺ τ, least squares: a planar finger's tip Jacobian has
    rank 2 over its 3 joints, so one combination of the joint torques is not a tip force (the stops or the pinch
    lock carry it). NaN where the loop cannot close, is at a dead point, or J has rank < 2."""
    tr = hand.transmission
    t_all = np.zeros(tr.n_motors)
    t_all[motors] = tau
    out = np.full((swept.a.size, swept.b.size), np.nan)
    qq = np.array(q, dtype=float)
    for i, a in enumerate(swept.a):
        for j, b in enumerate(swept.b):
            qq[swept.index_a], qq[swept.index_b] = a, b
            try:
                coordinate = tr.coordinate_torques(qq, t_all)
            except (UnassemblableError, SingularConfigurationError):
                continue
            J, cols = finger_jacobian(hand, qq, finger)
            sv = np.linalg.svd(J, compute_uv=False)
            if sv.size < 2 or sv[1] < SINGULAR_RCOND * sv[0]:
                continue
            out[i, j] = np.linalg.norm(tip_force(J, coordinate[cols]).force)
    return out


def force_map(
    hand: HandModel, finger: str, tau: np.ndarray | tuple[float, ...] | None, q: np.ndarray, grid: int = FORCE_MAP_GRID
) -> ForceMap:
    """|F| over the swept joints for motor torques `tau` (N·m, the finger's actuated joints; default their
    limits), the hand's other joints at `q` (rad)."""
    motors = finger_motors(hand, finger)
    tau = default_map_torques(hand, finger) if tau is None else np.asarray(tau, dtype=float).reshape(-1)
    motor_names = tuple(hand.transmission.motors[m] for m in motors)
    if tau.size != len(motors):
        listed = ", ".join(motor_names)
        raise InvalidInputError(f"give {len(motors)} motor torques in mN·m ({listed}), got {tau.size}", field="torques")
    if grid < 2:
        raise InvalidInputError(f"the force map needs at least 2 angles per joint, got {grid}", field="grid")
    swept = swept_joints(hand, finger, q, grid)
    names = hand.actuated_names
    name_a, name_b = names[swept.index_a], names[swept.index_b]
    if hand.transmission.kind == "linear":
        force = fingertip_force_map(hand, finger, tau, {name_a: swept.a, name_b: swept.b}, q_base=q)
    else:
        force = _linkage_force_map(hand, finger, motors, tau, swept, q)
    return ForceMap(finger, name_a, name_b, swept.a, swept.b, force, tau, motor_names, swept.ranges_from)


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
