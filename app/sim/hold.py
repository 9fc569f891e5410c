"""The hold test: does a static plan hold its object when the motors push and gravity pulls?

Start from the plan's pose (its joints, the object where the plan put it, at rest), drive the motors with the plan's
torques (plus the hand's own gravity torques, ramped in over `RAMP` s) as pure motors (the default), or as servos at
the plan's pose preloaded with those torques (`app.sim.drives.plan_drive`), let gravity act
for `duration` s, and judge: held, slipped (by how many mm, relative to the palm), or dropped. A plan's contacts lie
within a band (gaps up to a millimetre or so), so the drive first closes them for `SETTLE` s without gravity, then
gravity comes in over `GRAVITY_RAMP` s; the object's motion is judged from `SETTLE` on.
This is how a plan's "feasible" is checked against physics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from app.core.errors import InvalidInputError
from app.core.plan import GraspPlan, GraspRequest
from app.sim.drives import plan_drive
from app.sim.result import SimResult
from app.sim.run import simulate
from app.sim.settings import SimSettings

HOLD_MODES = ("torques", "servo")  # torques: pure motors; servo: at the plan's pose, preloaded with its torques
RAMP = 0.05  # s, the plan's torques are ramped in by a STEP over this time
HOLD_DURATION = 1.0  # s, with gravity fully on
SETTLE = 0.1  # s without gravity first: the servos close the plan's gaps (contacts found within the band)
GRAVITY_RAMP = 0.1  # s, then gravity comes in by a STEP


@dataclass(frozen=True, eq=False)
class HoldResult:
    verdict: str  # held | slipped | dropped | failed
    slip: float  # m, largest object displacement relative to the palm
    plan_status: str  # the static plan's status (feasible | infeasible | penetrating)
    result: SimResult


def hold_test(
    request: GraspRequest,
    plan: GraspPlan,
    *,
    mode: str = "torques",
    duration: float = HOLD_DURATION,
    settings: SimSettings | None = None,
) -> HoldResult:
    """Simulate `plan` (made from `request`: same hand, object, gravity) for `duration` s and judge it."""
    if mode not in HOLD_MODES:
        raise InvalidInputError(f"hold mode {mode!r} unknown; valid: {', '.join(HOLD_MODES)}", field="mode")
    hand, obj = request.hand, request.obj
    if hand is None or obj is None or plan.q is None:
        raise InvalidInputError("a hold test needs a plan of a hand and an object", field="plan")
    gravity = np.asarray(request.gravity, dtype=float)
    drive = plan_drive(hand, plan, gravity, servo=mode == "servo", ramp=RAMP)
    result = simulate(
        hand,
        obj,
        drive,
        SETTLE + GRAVITY_RAMP + duration,
        settings=settings,
        q0=plan.q,
        T_world_hand=np.asarray(request.T_world_hand, dtype=float),
        gravity=gravity,
        object_wrench=_wrench(request.external_wrench),
        margin=request.margin,
        slip_from=SETTLE,
        gravity_ramp=(SETTLE, SETTLE + GRAVITY_RAMP),
        static_plan=False,
    )
    if result.status != "done" or result.summary is None or result.events is None:
        return HoldResult("failed", float("nan"), plan.status, result)
    s, e = result.summary, result.events
    verdict = "dropped" if e.drop_t is not None else "slipped" if e.slip_t is not None else "held"
    return HoldResult(verdict, s.slip, plan.status, result)


def _wrench(w: npt.ArrayLike) -> np.ndarray | None:
    w_a = np.asarray(w, dtype=float).reshape(6)
    return None if not np.any(w_a) else w_a
