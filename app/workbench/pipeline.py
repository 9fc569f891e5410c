"""One pass of a workbench session, as plain functions: inputs -> joint values -> link poses -> fast plan.

No state and no threads here: `Session` (its locking, its coalescing) calls `compute` once per
pass, and the jobs build their requests with `grasp_request`. The pass is the fast path: the core's
one pipeline, `plan_grasp`, with `quality=False` and `diagnose=False` (an infeasible plan says so
without the re-solves that name its cause; `undiagnosed`, `status_changed` tell when the quality
job's full plan must be drawn instead).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pinocchio as pin

from app.core.errors import HandbenchError
from app.core.gfo import UNDIAGNOSED
from app.core.hand import HandModel
from app.core.memo import PerHand
from app.core.objects import GraspObject
from app.core.plan import GraspPlan, GraspRequest, plan_grasp
from app.workbench.contract import PlanSettings, SessionResult
from app.workbench.drawing import visual_links

SLIDER_TOLERANCE = np.radians(0.0501)  # a slider within half a step of the exact value keeps the exact value
DEFAULT_SETTINGS = PlanSettings()


def grasp_request(
    hand: HandModel,
    q: np.ndarray,
    obj: GraspObject,
    settings: PlanSettings,
    *,
    quality: bool = False,
    diagnose: bool = True,
) -> GraspRequest:
    """The core request for this tab's state."""
    return GraspRequest(
        hand=hand,
        q=q,
        obj=obj,
        mu=obj.mu,
        margin=settings.margin,
        gravity=np.asarray(settings.gravity, dtype=float),
        external_wrench=np.asarray(settings.wrench, dtype=float),
        method=settings.method,
        quality=quality,
        diagnose=diagnose,
    )


def undiagnosed(plan: GraspPlan | None) -> bool:
    """An infeasible plan whose cause is not known yet (the fast path skips the diagnosis)."""
    return plan is not None and plan.forces is not None and plan.status == "infeasible" and plan.reason == UNDIAGNOSED


def status_changed(live: GraspPlan | None, full: GraspPlan) -> bool:
    """The full plan (quality, diagnosis) says something the fast one's status line did not: its cause, or
    a warning only quality finds (no force closure)."""
    return (
        live is None
        or undiagnosed(live)
        or (live.status, live.reason, live.warnings) != (full.status, full.reason, full.warnings)
    )


_visual_frames: PerHand[list[int]] = PerHand(lambda hand: [hand.frame_id(name) for name in visual_links(hand)])


def link_poses(hand: HandModel, q: np.ndarray, data: Any = None) -> np.ndarray:
    """(n_links, 4, 4) world poses of the links the drawing shows (the hand base is the world frame).

    `data`: a `pin.Data` of `hand.model` to compute in (default a new one, which costs more than the update).
    Joint placements, then only the drawn frames (reading `data.oMf[i]` costs more than updating it)."""
    ids = _visual_frames(hand)
    model, data = hand.model, data if data is not None else hand.create_data()
    pin.forwardKinematics(model, data, hand.q_joints(hand.check_q(q)))
    return np.array([pin.updateFramePlacement(model, data, i).homogeneous for i in ids]).reshape(-1, 4, 4)


class PoseMemo:
    """The last configuration's link poses: an object drag leaves q unchanged, so no kinematics."""

    def __init__(self) -> None:
        self._key: tuple[int, bytes] | None = None
        self._poses = np.zeros((0, 4, 4))
        self._data: tuple[HandModel | None, Any] = (None, None)  # the pin.Data it computes in, per hand

    def __call__(self, hand: HandModel, q: np.ndarray) -> np.ndarray:
        key = (id(hand), np.asarray(q, dtype=float).tobytes())
        if key != self._key:
            owner, data = self._data
            if owner is not hand:
                self._data = (hand, data := hand.create_data())
            self._poses, self._key = link_poses(hand, q, data), key
        return self._poses


def compute(
    hand: HandModel,
    q: np.ndarray,
    obj: GraspObject | None = None,
    settings: PlanSettings = DEFAULT_SETTINGS,
    *,
    object_error: str = "",
    pose_fn: Callable[[HandModel, np.ndarray], np.ndarray] = link_poses,
) -> SessionResult:
    """The per-pass computation: link poses, and (live, with an object) the fast plan: no quality, and
    an infeasible plan undiagnosed (`undiagnosed(plan)`; the quality job names the cause)."""
    start = time.perf_counter()
    joint_values = hand.joint_values(q)
    poses = pose_fn(hand, q)
    plan = request = None
    plan_error = ""
    if obj is not None and settings.live:
        request = grasp_request(hand, q, obj, settings, diagnose=False)
        try:
            plan = plan_grasp(request)
        except HandbenchError as exc:  # invalid settings: say so, keep drawing the hand
            plan_error, request = exc.message, None
    return SessionResult(
        hand.id,
        q,
        joint_values,
        time.perf_counter() - start,
        poses,
        obj,
        settings,
        plan,
        request,
        object_error,
        plan_error,
    )


def q_from_inputs(hand: HandModel, inputs: Mapping[str, float], current: np.ndarray) -> np.ndarray:
    """Actuated vector (rad) in `hand`'s order: `inputs` where named, else `current`, clipped to limits.

    A slider shows 0.1° steps; a value within half a step of `current` keeps `current` (e.g. the exact
    angle close-until-contact found)."""
    q = np.array(current, dtype=float, copy=True)
    for i, name in enumerate(hand.actuated_names):
        if name in inputs and abs(float(inputs[name]) - q[i]) > SLIDER_TOLERANCE:
            q[i] = float(inputs[name])
    return np.clip(q, hand.lower, hand.upper)


def error_message(exc: Exception) -> str:
    """What the tab shows for a failure: our own message, or "internal error" and the exception (a bug)."""
    return exc.message if isinstance(exc, HandbenchError) else f"internal error: {exc!r}"
