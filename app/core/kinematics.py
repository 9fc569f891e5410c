"""Forward kinematics, point Jacobians in actuated coordinates (couplings folded in), fingertip IK."""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from app.core.budget import checkpoint
from app.core.errors import InvalidInputError, UnreachableError
from app.core.hand import HandModel

WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors: np.cross's axis handling costs ~10 x this on one pair (~50 against ~4 µs here),
    and the grasp search and the live pass call it per candidate and per contact."""
    a0, a1, a2 = np.asarray(a, dtype=float).tolist()
    b0, b1, b2 = np.asarray(b, dtype=float).tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


@dataclass
class Kinematics:
    """The hand at one configuration: frame poses and Jacobians, all in the hand base frame."""

    hand: HandModel
    q: np.ndarray  # (n_act,) actuated configuration, rad
    data: Any = field(repr=False)  # pin.Data with placements (and joint Jacobians) computed

    def pose(self, frame: str) -> np.ndarray:
        """T_base_frame (4, 4) of a link or frame."""
        return cast(np.ndarray, self.data.oMf[self.hand.frame_id(frame)].homogeneous)

    def position(self, frame: str) -> np.ndarray:
        return cast(np.ndarray, self.data.oMf[self.hand.frame_id(frame)].translation.copy())

    def tip(self, finger: str) -> np.ndarray:
        """Fingertip point of a finger, m."""
        return self.position(f"{self.hand.finger(finger).name}/tip")

    def frame_jacobian(self, frame: str) -> np.ndarray:
        """(6, n_act) spatial Jacobian of a frame's origin, linear rows first, base-frame axes."""
        J = pin.getFrameJacobian(self.hand.model, self.data, self.hand.frame_id(frame), WORLD_ALIGNED)
        return cast(np.ndarray, J @ self.hand.transmission.S)

    def point_jacobian(self, frame: str, p_world: np.ndarray | None = None) -> np.ndarray:
        """(3, n_act) Jacobian of a point rigidly attached to `frame` (default its origin), base axes."""
        J6 = self.frame_jacobian(frame)
        if p_world is None:
            return J6[:3]
        r = np.asarray(p_world, dtype=float) - self.position(frame)
        return cast(np.ndarray, J6[:3] - skew(r) @ J6[3:])

    def point_jacobians(self, frames: list[str], points: np.ndarray) -> np.ndarray:
        """(m, 3, n_act) Jacobians of m points (base frame, m), point i rigidly attached to frames[i].

        The same as stacking `point_jacobian` calls, in one batch (the pipeline calls it once per plan).
        """
        model, data = self.hand.model, self.data
        ids = [self.hand.frame_id(f) for f in frames]
        J = np.stack([pin.getFrameJacobian(model, data, i, WORLD_ALIGNED) for i in ids])  # (m, 6, nv)
        r = np.asarray(points, dtype=float).reshape(-1, 3) - np.stack([data.oMf[i].translation for i in ids])
        # v_p = v_o + w x r = J_lin q' - r x (J_ang q'): column-wise cross products, written out (half
        # np.cross's time on these (m, 3, n) stacks)
        w, rx, ry, rz = J[:, 3:], r[:, 0, None], r[:, 1, None], r[:, 2, None]
        r_x_w = (ry * w[:, 2] - rz * w[:, 1], rz * w[:, 0] - rx * w[:, 2], rx * w[:, 1] - ry * w[:, 0])
        lin = J[:, :3] - np.stack(r_x_w, axis=1)
        return cast(np.ndarray, lin @ self.hand.transmission.S)


_local = threading.local()


SCRATCH_MODELS = 8  # (model, slot) pairs each thread keeps a scratch Data for (least recently used forgotten)


def scratch_data(model: pin.Model, slot: str = "") -> Any:
    """A pin.Data for `model` owned by this thread, reused across calls (Data is scratch space).

    For callers that finish with the result before their next call on the same thread (the pipeline,
    dynamics); anything that keeps a Kinematics around passes its own Data. A caller that runs inside
    another scratch user (closing inside the pipeline) names its own `slot`: each slot is a Data of its
    own. Each thread keeps the Data of its `SCRATCH_MODELS` most recently used (model, slot) pairs
    (pin.Model cannot be weakly referenced, so the cache holds the model: bounded, a stream of uploaded
    hands cannot grow it).
    """
    cache = getattr(_local, "data", None)
    if cache is None:
        cache = _local.data = OrderedDict()
    key = (id(model), slot)
    entry = cache.get(key)
    if entry is None or entry[0] is not model:
        entry = cache[key] = (model, model.createData())
        while len(cache) > SCRATCH_MODELS:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return entry[1]


def kinematics(hand: HandModel, q_act: np.ndarray, data: Any = None, *, jacobians: bool = True) -> Kinematics:
    """Forward kinematics of every joint and frame at `q_act`, and (unless told not to) the joint Jacobians."""
    q = hand.check_q(q_act)
    data = data if data is not None else hand.create_data()
    if jacobians:
        pin.computeJointJacobians(hand.model, data, hand.q_joints(q))
        pin.updateFramePlacements(hand.model, data)
    else:
        pin.framesForwardKinematics(hand.model, data, hand.q_joints(q))
    return Kinematics(hand, q, data)


def finger_actuated(hand: HandModel, finger: str) -> list[int]:
    """Indices (in actuated order) of the actuated joints that move a finger's tip."""
    names = set(hand.finger(finger).joints)
    cols = hand.transmission.S[[hand.joint_names.index(n) for n in names]] if names else np.zeros((0, hand.n_act))
    return [i for i in range(hand.n_act) if np.any(cols[:, i] != 0.0)]


def solve_fingertip_ik(
    hand: HandModel,
    finger: str,
    p_target: np.ndarray,
    *,
    q0: np.ndarray | None = None,
    coupling: dict[str, tuple[str, float]] | None = None,
    tol: float = 1e-7,
    restarts: int = 8,
    seed: int = 0,
) -> np.ndarray:
    """Actuated configuration placing `finger`'s tip at `p_target` (base frame, m), within joint limits.

    `coupling` adds linear couplings between the finger's actuated joints used only for this solve,
    e.g. document 004's {"index_dip": ("index_pip", 2/3)} for theta4 = 2/3 theta3. Other joints keep `q0`.
    Raises UnreachableError when no solution within `tol` (m) exists inside the limits.
    """
    target = np.asarray(p_target, dtype=float).reshape(-1)
    if target.size != 3 or not np.all(np.isfinite(target)):
        raise InvalidInputError("IK target must be 3 finite numbers (m)", field="target")
    base = hand.q_neutral if q0 is None else hand.check_q(q0, clip=True)
    free, C = _reduced_coordinates(hand, finger, coupling or {})
    lo, hi = _reduced_bounds(hand, free, C)
    data = hand.create_data()
    tip = f"{finger}/tip"

    def full(z: np.ndarray) -> np.ndarray:
        q = base.copy()
        q[free] = C @ z
        return q

    def residual(z: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, kinematics(hand, full(z), data).position(tip) - target)

    def jac(z: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, kinematics(hand, full(z), data).point_jacobian(tip)[:, free] @ C)

    rng = np.random.default_rng(seed)
    best = None
    starts = [np.clip(np.linalg.lstsq(C, base[free], rcond=None)[0], lo, hi)]
    starts += [rng.uniform(lo, hi) for _ in range(restarts)]
    for z0 in starts:
        checkpoint()
        sol = least_squares(residual, z0, jac=jac, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        err = float(np.linalg.norm(sol.fun))
        if best is None or err < best[0]:
            best = (err, sol.x)
        if err <= tol:
            return full(sol.x)
    assert best is not None  # starts is never empty
    raise UnreachableError(
        f"target {np.round(target, 6).tolist()} m is out of reach of finger '{finger}' within its joint limits "
        f"(closest tip point is {best[0] * 1e3:.3f} mm away)",
        field="target",
    )


def _reduced_coordinates(
    hand: HandModel, finger: str, coupling: dict[str, tuple[str, float]]
) -> tuple[list[int], np.ndarray]:
    """Free actuated indices of a finger and the map C (len(free), n_z) with extra couplings applied."""
    free = finger_actuated(hand, finger)
    names = [hand.actuated_names[i] for i in free]
    dependent = {}
    for joint, (source, ratio) in coupling.items():
        if joint not in names or source not in names:
            raise InvalidInputError(
                f"coupling {joint} = {ratio} * {source}: both must be actuated joints of "
                f"finger '{finger}' ({', '.join(names)})",
                field="coupling",
            )
        dependent[joint] = (source, float(ratio))
    independent = [n for n in names if n not in dependent]
    C = np.zeros((len(names), len(independent)))
    for row, name in enumerate(names):
        src, ratio = dependent.get(name, (name, 1.0))
        C[row, independent.index(src)] = ratio
    return free, C


def _reduced_bounds(hand: HandModel, free: list[int], C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on the independent coordinates so that every coupled joint stays within its limits."""
    lo_q, hi_q = hand.lower[free], hand.upper[free]
    lo, hi = np.full(C.shape[1], -np.inf), np.full(C.shape[1], np.inf)
    for row in range(C.shape[0]):
        col = int(np.flatnonzero(C[row])[0])
        r = C[row, col]
        a, b = sorted((lo_q[row] / r, hi_q[row] / r))
        lo[col], hi[col] = max(lo[col], a), min(hi[col], b)
    if np.any(lo > hi):
        raise InvalidInputError("the requested coupling is incompatible with the joint limits", field="coupling")
    return lo, hi + 1e-12 * (hi == lo)
