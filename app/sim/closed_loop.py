"""A force controller chosen by name, as REST's `controller` and the workbench's Simulate tab both choose it: one
`ForceControl` (kind, setpoint, fingers, strategy, rate, parameters) turned into a fresh controller per run, and
the lift (`lift_at`) as `simulate`'s holder and gravity ramp. Both surfaces call these, so the tab runs exactly
what the same REST request runs.

Defaults are the controllers' own (`CffcaParams()`, `PiParams()`, `control.DEFAULT_RATE`): REST's schema reads
them from here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.sim.cffca import Cffca, CffcaParams, ForceController, GraspTask, PiForce, PiParams, target_force
from app.sim.control import DEFAULT_RATE
from app.sim.run import CLOSED_LOOP_DT
from app.sim.settings import SimSettings

CONTROLLERS = ("none", "cffca", "pi")  # open loop, document 004's CFFCA, the PI baseline
LIFT_RAMP = 0.2  # s: after `lift_at` gravity comes in over this
PAD_TORSION = 0.0004  # m: (2/3) μ a for a pad pressed into a 3 mm radius patch at 004's f = 0.2


def closed_loop_physics(timestep: float = CLOSED_LOOP_DT) -> SimSettings:
    """The physics a sensor-driven grasp needs (the 004 experiments, the Simulate tab's closed loop): 1 ms steps
    (at 2 ms the bottle grasp chatters), geared servos that hold the fingers' own weight (without: the pinch sags
    7 mm), soft-finger pads with torsional friction (without: the pencil pivots 13° in 1.3 s). REST's request sets
    the same through `dt` and `physics` (gravity_compensation, contact_condim, torsional_friction)."""
    return SimSettings(timestep=timestep, gravity_compensation=True, contact_condim=4, torsional_friction=PAD_TORSION)


@dataclass(frozen=True)
class ForceControl:
    """Which force controller, on which setpoint (SI units)."""

    kind: str  # cffca | pi
    target: float | None = None  # N, F_q; None: G / f = m |g| / μ of the object (004)
    fingers: tuple[str, ...] | None = None  # fingers that close; None: the run's closing fingers, else all
    strategy: str | None = None  # power | precision; None: power with more than two fingers
    rate: float = DEFAULT_RATE  # Hz, controller calls
    release_at: float | None = None  # s, open the hand from then on
    cffca: CffcaParams = field(default_factory=CffcaParams)
    pi: PiParams = field(default_factory=PiParams)


def force_controller(
    hand: HandModel,
    control: ForceControl,
    *,
    mass: float,
    mu: float,
    gravity: npt.ArrayLike,
    timestep: float,
    closing: tuple[str, ...] | None = None,
) -> Callable[[], ForceController]:
    """A factory of the controller (controllers keep state: one per run), its task checked now; errors name
    `controller.<field>`. `mass` kg and `mu` of the object, `gravity` m/s² (for the default F_q), `closing`: the
    fingers the scene closes (REST's `close_fingers`, a document preset's)."""
    if control.kind not in CONTROLLERS[1:]:
        raise InvalidInputError(
            f"controller {control.kind!r} unknown; valid: {', '.join(CONTROLLERS)}", field="controller.kind"
        )
    if not hand.sensors:
        raise InvalidInputError(
            f"hand '{hand.id}' declares no sensor sites (hand.toml [[sensors]]): a force controller has nothing "
            "to read; use controller kind 'none'",
            field="controller.kind",
        )
    if control.rate * timestep > 1.0:
        raise InvalidInputError(f"rate must be at most 1 / dt = {1 / timestep:g} Hz", field="controller.rate")
    names = control.fingers or closing or tuple(f.name for f in hand.fingers)
    for name in names:
        try:
            hand.finger(name)
        except InvalidInputError as exc:
            raise InvalidInputError(exc.message, field=f"controller.fingers.{exc.field}") from None
    target = control.target if control.target is not None else target_force(mass, mu, gravity)
    strategy = control.strategy or ("power" if len(names) > 2 else "precision")
    task = GraspTask(target, tuple(names), strategy, control.release_at)
    if control.kind == "cffca":
        return lambda: Cffca(task, rate=control.rate, params=control.cffca)
    return lambda: PiForce(task, rate=control.rate, params=control.pi)


def lift(lift_at: float | None) -> tuple[float | None, tuple[float, float] | None]:
    """`simulate`'s (fixed_until, gravity_ramp) for a lift at `lift_at` s (None: no holder, gravity as given)."""
    if lift_at is None:
        return None, None
    if not (np.isfinite(lift_at) and lift_at >= 0):
        raise InvalidInputError(f"lift_at must be >= 0 s, got {lift_at}", field="lift_at")
    return lift_at, (lift_at, lift_at + LIFT_RAMP)
