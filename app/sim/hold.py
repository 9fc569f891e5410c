"""The hold test: does a static plan hold its object when the motors push and gravity pulls?

Start from the plan's pose (its joints, the object where the plan put it, at rest in a soft holder, gravity on), drive
the motors for `SETTLE` s, let the holder go (a lift) and watch for `duration` s: held, slipped (by how many mm,
relative to the palm) or dropped. The drive (`app.sim.drives.plan_drive`) is the plan's torques (plus the hand's own
gravity torques, ramped in over `RAMP` s) as pure motors (`torques`, the default), or as servos at the plan's pose
preloaded with them (`servo`, the grasp search's physics check), their contact part scaled by `grip`.

Why this protocol (measured on the grasp search's best five grasps of tri8, quad4, tri9 and dhmn5; README
"Grasp search", the physics check):
- A plan's contacts lie within the contact band, up to ~1 mm from the object. A servo at the plan's pose crosses
  only τ/kp (~0.1 mm at a fingertip), so the object fell onto the fingers when gravity came on: every tri8 grasp
  slipped 2.5–10.5 mm. The servo targets now also cross the gaps (`plan_drive(T_world_hand=)`, `gap_closure`).
- The plans are minimum-force grasps: the SOCP puts the contacts on the boundary of the tightened cone (μ/λ,
  λ = 1.2), which leaves no margin for the servos' compliance or for MuJoCo's soft contacts. A grasp controller
  squeezes with a safety factor; `GRIP` = 3 scales the servos' preload of the plan's contact torques (they clip at
  the motors' limits, so a plan with less torque margin gets less): at 1 × tri9's five grasps dropped (four) or
  slipped, at 2 × they slipped 2.5–3.0 mm, at 3 × all held. The servo is an impedance, so the squeeze's excess over
  the weight is taken up by a small deflection; pure torque motors have none, so they keep the plan's torques
  (scaled 3 ×, tri8's sphere60 pinch slipped 4.4 mm instead of holding within 0.13 mm).
- The object waits in a holder with gravity on while the fingers close: the plan's forces balance its weight, so
  nothing is out of balance when the holder lets go. The earlier protocol (no gravity while closing, then gravity)
  left the preloaded fingers' push unopposed: dhmn5's bottle was shoved 3 mm off its pose, then fell back through it.
- 1 ms steps (`HOLD_TIMESTEP`): MuJoCo's implicit integrators are implicit in velocity (the servo's kv, damping),
  not in position (its kp), and a light distal phalanx under kp = 10 × its torque limit has ω = √(kp / M) with
  ω·dt 1.2–1.4 at 2 ms on tri9 and tri8 (0.6–0.7 at 1 ms): at 2 ms tri9's contacts chattered (10 ↔ 2.5 N between
  samples) and the cylinder crept out at 2.8 mm/s.
- Not the cause: `impratio` 10, noslip iterations, pyramidal cones and contact softness changed the slips by
  < 0.5 mm with the gaps open (README table).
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
GRIP = 3.0  # the plan's contact torques × this (`plan_drive(grip=)`): the grip safety factor (module docstring)
HOLD_TIMESTEP = 0.001  # s, the step when no settings are given (module docstring)
RAMP = 0.05  # s, the plan's torques are ramped in by a STEP over this time
HOLD_DURATION = 1.0  # s after the holder lets go
SETTLE = 0.2  # s in the holder first (gravity on): the drive closes the plan's gaps and loads the contacts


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
    grip: float | None = None,
) -> HoldResult:
    """Simulate `plan` (made from `request`: same hand, object, gravity) for `duration` s and judge it. `grip`
    (>= 1, default `GRIP`) scales the servos' preload; pure torque motors take the plan's torques unscaled."""
    if mode not in HOLD_MODES:
        raise InvalidInputError(f"hold mode {mode!r} unknown; valid: {', '.join(HOLD_MODES)}", field="mode")
    if mode == "torques" and grip not in (None, 1.0):
        raise InvalidInputError(
            "a grip factor applies to the servo mode only: scaled pure torques push the object with (grip − 1) × the "
            "forces that balance its weight, and nothing resists",
            field="grip",
        )
    grip = (GRIP if mode == "servo" else 1.0) if grip is None else grip
    hand, obj = request.hand, request.obj
    if hand is None or obj is None or plan.q is None:
        raise InvalidInputError("a hold test needs a plan of a hand and an object", field="plan")
    gravity = np.asarray(request.gravity, dtype=float)
    settings = settings or SimSettings(timestep=HOLD_TIMESTEP)
    T_world_hand = np.asarray(request.T_world_hand, dtype=float)
    drive = plan_drive(hand, plan, gravity, servo=mode == "servo", ramp=RAMP, grip=grip, T_world_hand=T_world_hand)
    result = simulate(
        hand,
        obj,
        drive,
        SETTLE + duration,
        settings=settings,
        q0=plan.q,
        T_world_hand=T_world_hand,
        gravity=gravity,
        object_wrench=_wrench(request.external_wrench),
        margin=request.margin,
        slip_from=SETTLE,
        fixed_until=SETTLE,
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
