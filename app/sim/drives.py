"""Drives: what each actuated joint's actuator is told over time.

A `Drive` gives every actuated joint a mode — `torque` (a motor: the input is N·m, clipped to ± the torque limit)
or `servo` (a position servo: the input is the target angle, rad; gain kp N·m/rad, damping kv N·m·s/rad, force
clipped to ± the limit) — and an input: a constant, an ADAMS STEP profile (`Step`, documents 000 / 001 / 002,
evaluated with the core's `app.core.dynamics.step`), or a table of samples (linear interpolation, held past its
ends). Drives are open-loop in time, so `controls(t)` evaluates a whole run's inputs at once.

Constructors: `torque_drive`, `servo_drive`, `plan_drive` (a static plan's torques), `table_drive`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.core.dynamics import gravity_torques, step
from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.kinematics import kinematics
from app.core.plan import GraspPlan

MODES = ("torque", "servo")
SERVO_STIFFNESS = 10.0  # 1/rad: default kp = 10 × the torque limit (the servo saturates 0.1 rad off its target)
SERVO_TIME = 0.02  # s: default kv = kp × 20 ms
CLOSE_DAMPING = 0.001  # m/rad: damping of the least-squares solve that closes a plan's contact gaps (see `gap_closure`)


@dataclass(frozen=True)
class Step:
    """ADAMS STEP(t, t0, v0, t1, v1): v0 before t0, v1 after t1, a cubic blend between (N·m or rad)."""

    t0: float  # s
    v0: float
    t1: float  # s, > t0
    v1: float

    def __post_init__(self) -> None:
        if not all(np.isfinite([self.t0, self.v0, self.t1, self.v1])) or not self.t1 > self.t0:
            raise InvalidInputError(f"STEP needs finite values and t1 > t0, got {self}", field="drive")

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return np.asarray(step(t, self.t0, self.v0, self.t1, self.v1)[0], dtype=float)


Input = float | Step


@dataclass(frozen=True, eq=False)
class Drive:
    """Per actuated joint (the hand's actuated order): its mode and its input."""

    modes: tuple[str, ...]  # (n_act,) torque | servo
    inputs: tuple[Input, ...]  # (n_act,) N·m for torque joints, rad for servo joints: constant or Step
    kp: np.ndarray  # (n_act,) N·m/rad servo gains (unused on torque joints)
    kv: np.ndarray  # (n_act,) N·m·s/rad servo damping
    table_t: np.ndarray | None = field(default=None, repr=False)  # (T,) s: a table of samples replacing `inputs`
    table_values: np.ndarray | None = field(default=None, repr=False)  # (T, n_act)
    label: str = ""  # what this drive is, in words (shown with a result)

    @property
    def servo(self) -> tuple[bool, ...]:
        return tuple(m == "servo" for m in self.modes)

    @property
    def settle_time(self) -> float:
        """s after which every input is constant (the end of the last STEP or table sample)."""
        ends = [x.t1 for x in self.inputs if isinstance(x, Step)]
        if self.table_t is not None:
            ends.append(float(self.table_t[-1]))
        return max(ends, default=0.0)

    def controls(self, t: np.ndarray) -> np.ndarray:
        """(T, n_act) actuator inputs at times `t` (T,)."""
        t = np.asarray(t, dtype=float)
        if self.table_t is not None and self.table_values is not None:
            return np.stack(
                [np.interp(t, self.table_t, self.table_values[:, k]) for k in range(len(self.modes))], axis=1
            )
        cols = [x(t) if isinstance(x, Step) else np.full(t.shape, float(x)) for x in self.inputs]
        return np.stack(cols, axis=1) if cols else np.zeros((t.size, 0))


def _gains(hand: HandModel, kp: npt.ArrayLike | None, kv: npt.ArrayLike | None) -> tuple[np.ndarray, np.ndarray]:
    limits = hand.torque_limits
    limits = np.where(np.isfinite(limits), limits, 1.0)
    kp_a = SERVO_STIFFNESS * limits if kp is None else np.broadcast_to(np.asarray(kp, dtype=float), (hand.n_act,))
    kv_a = SERVO_TIME * kp_a if kv is None else np.broadcast_to(np.asarray(kv, dtype=float), (hand.n_act,))
    if not (np.all(np.isfinite(kp_a)) and np.all(kp_a >= 0) and np.all(np.isfinite(kv_a)) and np.all(kv_a >= 0)):
        raise InvalidInputError("servo gains kp, kv must be finite and >= 0", field="drive")
    return np.array(kp_a, dtype=float), np.array(kv_a, dtype=float)


def _per_joint(hand: HandModel, values: Mapping[str, Input], what: str) -> dict[int, Input]:
    index = {n: i for i, n in enumerate(hand.actuated_names)}
    out: dict[int, Input] = {}
    for name, value in values.items():
        if name not in index:
            raise InvalidInputError(
                f"'{name}' is not an actuated joint; actuated: {', '.join(hand.actuated_names)}", field=what
            )
        if not isinstance(value, Step) and not np.isfinite(float(value)):
            raise InvalidInputError(f"{what} for '{name}' must be finite", field=what)
        out[index[name]] = value
    return out


def torque_drive(
    hand: HandModel,
    torques: Mapping[str, Input],
    *,
    hold: npt.ArrayLike | None = None,
    kp: npt.ArrayLike | None = None,
    kv: npt.ArrayLike | None = None,
    label: str = "torques",
) -> Drive:
    """Motors on the named joints ({name: N·m or Step}); the other joints servo-hold `hold` (default neutral)."""
    given = _per_joint(hand, torques, "torques")
    q_hold = hand.q_neutral if hold is None else hand.check_q(np.asarray(hold, dtype=float), clip=True)
    kp_a, kv_a = _gains(hand, kp, kv)
    modes = tuple("torque" if i in given else "servo" for i in range(hand.n_act))
    inputs = tuple(given.get(i, float(q_hold[i])) for i in range(hand.n_act))
    return Drive(modes, inputs, kp_a, kv_a, label=label)


def servo_drive(
    hand: HandModel,
    targets: npt.ArrayLike | Mapping[str, Input],
    *,
    base: npt.ArrayLike | None = None,
    kp: npt.ArrayLike | None = None,
    kv: npt.ArrayLike | None = None,
    label: str = "servo",
) -> Drive:
    """Position servos on every joint: targets (n_act,) rad, or {name: rad or Step} over `base` (default neutral)."""
    kp_a, kv_a = _gains(hand, kp, kv)
    if isinstance(targets, Mapping):
        q_base = hand.q_neutral if base is None else hand.check_q(np.asarray(base, dtype=float), clip=True)
        given = _per_joint(hand, targets, "targets")
        inputs = tuple(given.get(i, float(q_base[i])) for i in range(hand.n_act))
    else:
        q = hand.check_q(np.asarray(targets, dtype=float), clip=True)
        inputs = tuple(float(x) for x in q)
    return Drive(("servo",) * hand.n_act, inputs, kp_a, kv_a, label=label)


def plan_torques(
    hand: HandModel, plan: GraspPlan, gravity: npt.ArrayLike, *, grip: float = 1.0
) -> tuple[np.ndarray, set[int]]:
    """(n_act,) N·m a static plan's motors deliver (its contact torques × `grip` + the hand's own gravity torques),
    and the actuated joints of the fingers its contacts load."""
    if plan.forces is None or plan.q is None:
        raise InvalidInputError("the plan has no forces to apply (no contacts)", field="plan")
    tau = np.asarray(plan.forces.joint_torque, dtype=float)
    if not np.all(np.isfinite(tau)):
        raise InvalidInputError("the plan's joint torques are not finite (an unsolved plan)", field="plan")
    loaded = {c.finger for c in plan.contacts if c.finger is not None}
    joints = {
        i for i, n in enumerate(hand.actuated_names) if any(n in f.joints for f in hand.fingers if f.name in loaded)
    }
    return grip * tau + gravity_torques(hand, plan.q, gravity), joints


def gap_closure(hand: HandModel, plan: GraspPlan, T_world_hand: npt.ArrayLike) -> np.ndarray:
    """(n_act,) rad: the joint motion that brings the plan's loaded contacts (normal force > 0) onto the object.

    A plan's contacts lie within the contact band: each has a gap (up to ~1 mm) the static model ignores. A servo at
    the plan's pose never crosses it (its preload τ/kp moves a fingertip ~0.1 mm), so the object falls onto the
    fingers (measured: tri8's best five grasps slipped 2.5–10.5 mm, none touching when gravity came on). The motion
    solves nᵢᵀ Jᵢ Δq = gapᵢ for every loaded contact i (Jᵢ its point Jacobian, nᵢ its normal into the object) by
    damped least squares (`CLOSE_DAMPING`): two contacts on one link whose gaps disagree (a link across a curved
    surface) asked for 1e11 rad undamped; at 1 mm/rad the largest motion on the search's best grasps of tri8, tri9
    and dhmn5 is 0.18 rad and the loaded finger contacts close to 0.06 mm. A contact on a link no joint moves (the
    palm) keeps its gap: the object settles onto it."""
    if plan.forces is None or plan.q is None:
        raise InvalidInputError("the plan has no forces to apply (no contacts)", field="plan")
    T = np.asarray(T_world_hand, dtype=float)
    R, o = T[:3, :3], T[:3, 3]
    kin = kinematics(hand, plan.q)
    rows, gaps = [], []
    for c, fn in zip(plan.contacts, plan.forces.normal_force, strict=True):
        if c.link is None or not fn > 0.0:
            continue
        J = kin.point_jacobian(c.link, R.T @ (c.p_world - o))  # base frame
        rows.append((R.T @ c.R_world_contact[:, 2]) @ J)
        gaps.append(max(c.gap, 0.0))
    if not rows:
        return np.zeros(hand.n_act)
    A, b = np.array(rows), np.array(gaps)
    return np.asarray(A.T @ np.linalg.solve(A @ A.T + CLOSE_DAMPING**2 * np.eye(b.size), b), dtype=float)


def plan_drive(
    hand: HandModel,
    plan: GraspPlan,
    gravity: npt.ArrayLike,
    *,
    servo: bool = False,
    ramp: float = 0.05,
    grip: float = 1.0,
    T_world_hand: npt.ArrayLike | None = None,
) -> Drive:
    """A static plan's torques, ramped in by a STEP over `ramp` s, on the fingers its contacts load; the other
    joints servo-hold the plan's pose.

    servo=False: pure torque motors (a finger not yet touching accelerates along M⁻¹τ, and may miss).
    servo=True: position servos at the plan's pose preloaded with its torques (target q + τ/kp), so at the planned
    pose each delivers the plan's torque and resists being moved (an impedance controller): a fingertip short of
    its contact moves by J K⁻¹ Jᵀ f, toward the planned force. With `T_world_hand` (the plan's hand pose) the
    targets also cross the contacts' gaps (`gap_closure`), so the preload is delivered at the touching pose.
    `grip` ≥ 1 scales the contact part of the torques (the hand's own gravity torques are not scaled): the grip
    safety factor of a real grasp controller, which squeezes harder than the least force that holds."""
    if not (math.isfinite(grip) and grip >= 1.0):
        raise InvalidInputError(f"grip must be a finite factor >= 1, got {grip}", field="grip")
    tau, loaded = plan_torques(hand, plan, gravity, grip=grip)
    assert plan.q is not None  # plan_torques checks it
    kp, kv = _gains(hand, None, None)
    if servo:
        close = gap_closure(hand, plan, T_world_hand) if T_world_hand is not None else np.zeros(hand.n_act)
        targets: dict[str, Input] = {
            n: Step(0.0, float(plan.q[i]), ramp, float(plan.q[i] + (close[i] + tau[i] / kp[i] if i in loaded else 0.0)))
            for i, n in enumerate(hand.actuated_names)
        }
        what = f"servo at the static plan's pose and torques ({plan.status})"
        return servo_drive(hand, targets, base=plan.q, label=what if grip == 1.0 else f"{what}, grip × {grip:g}")
    torques: dict[str, Input] = {hand.actuated_names[i]: Step(0.0, 0.0, ramp, float(tau[i])) for i in sorted(loaded)}
    what = f"the static plan's torques ({plan.status})"
    return torque_drive(hand, torques, hold=plan.q, label=what if grip == 1.0 else f"{what}, grip × {grip:g}")


def table_drive(
    hand: HandModel,
    t: npt.ArrayLike,
    values: npt.ArrayLike,
    mode: str = "torque",
    *,
    joints: tuple[str, ...] | None = None,
    hold: npt.ArrayLike | None = None,
    kp: npt.ArrayLike | None = None,
    kv: npt.ArrayLike | None = None,
) -> Drive:
    """A table of samples: t (T,) s increasing, values (T, k) N·m (torque) or rad (servo) for `joints` (default every
    actuated joint, k = n_act), linearly interpolated; joints not in the table servo-hold `hold` (default neutral)."""
    if mode not in MODES:
        raise InvalidInputError(f"drive mode {mode!r} unknown; valid: {', '.join(MODES)}", field="mode")
    names = tuple(hand.actuated_names) if joints is None else tuple(joints)
    columns = list(_per_joint(hand, dict.fromkeys(names, 0.0), "joints"))
    t_a, v_a = np.asarray(t, dtype=float).reshape(-1), np.atleast_2d(np.asarray(values, dtype=float))
    if v_a.shape != (t_a.size, len(columns)) or t_a.size < 1:
        raise InvalidInputError(
            f"a sample table needs values of shape ({t_a.size}, {len(columns)}): one row per time, one column per "
            f"joint ({', '.join(names)})",
            field="table",
        )
    if not (np.all(np.isfinite(t_a)) and np.all(np.isfinite(v_a)) and np.all(np.diff(t_a) > 0)):
        raise InvalidInputError("a sample table needs finite values and strictly increasing times", field="table")
    q_hold = hand.q_neutral if hold is None else hand.check_q(np.asarray(hold, dtype=float), clip=True)
    full = np.tile(q_hold, (t_a.size, 1))
    full[:, columns] = v_a
    modes = tuple(mode if i in columns else "servo" for i in range(hand.n_act))
    kp_a, kv_a = _gains(hand, kp, kv)
    inputs = tuple(float(x) for x in full[0])
    return Drive(modes, inputs, kp_a, kv_a, t_a, full, label=f"table of {t_a.size} samples ({mode})")
