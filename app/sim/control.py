"""The controller interface of a closed-loop simulation.

At `Controller.rate` Hz (default 100) `app.sim.run.simulate` hands the controller an `Observation` — time, the
actuated joints' angles and velocities, the pads' readings as the sensors deliver them (`app.sim.sensors`) and the
grasp phase (`app.sim.phases`) — and writes the commands it returns to the actuators until the next call: servo
targets (rad) when `mode` is "servo", motor torques (N·m) when it is "torque". Commands are clipped to the motors'
limits first (targets to the joint range, torques to ± the torque limit; servo forces are clipped to ± the limit by
the actuator itself). Before the first call `start(context)` tells it the hand, the sites and the control period.

Document 004's CFFCA and a PI baseline implement it (`app.sim.cffca`); a user's own is any object with `rate`,
`mode`, `start` and `command` (see the README's "Closed-loop control").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from app.core.errors import InvalidInputError
from app.core.hand import HandModel

CONTROL_MODES = ("servo", "torque")
DEFAULT_RATE = 100.0  # Hz


@dataclass(frozen=True, eq=False)
class ControlContext:
    """What a controller knows before the run starts."""

    hand: HandModel = field(repr=False)
    sites: tuple[str, ...]  # sensor sites, the order of Observation.sensors
    site_links: tuple[str, ...]  # the link of each site
    site_fingers: tuple[str | None, ...]  # the finger of each site (None: palm)
    q0: np.ndarray  # (n_act,) rad, the starting pose
    period: float  # s between two calls
    lower: np.ndarray  # (n_act,) rad, joint range
    upper: np.ndarray  # (n_act,) rad
    torque_limit: np.ndarray  # (n_act,) N·m


@dataclass(frozen=True, eq=False)
class Observation:
    """What a controller sees at one call."""

    t: float  # s
    q: np.ndarray  # (n_act,) rad, actuated joints (the hand's actuated order)
    dq: np.ndarray  # (n_act,) rad/s
    sensors: np.ndarray  # (n_sites,) N, pad readings (delayed, noisy, quantised)
    phase: str  # the grasp phase (app.sim.phases.PHASES), "" without phase rules


class Controller(Protocol):
    """A closed-loop controller (see the module docstring)."""

    rate: float  # Hz
    mode: str  # servo | torque
    label: str  # what it is, in words

    def start(self, context: ControlContext) -> None: ...

    def command(self, obs: Observation) -> npt.ArrayLike: ...


def check_controller(controller: Controller, hand: HandModel, timestep: float) -> int:
    """Steps between two controller calls; InvalidInputError for a bad rate or mode."""
    rate = float(getattr(controller, "rate", DEFAULT_RATE))
    if not (np.isfinite(rate) and 0 < rate <= 1.0 / timestep):
        raise InvalidInputError(
            f"controller rate must be in (0, {1.0 / timestep:g}] Hz (one call per step at most), got {rate}",
            field="controller.rate",
        )
    mode = getattr(controller, "mode", None)
    if mode not in CONTROL_MODES:
        raise InvalidInputError(
            f"controller mode {mode!r} unknown; valid: {', '.join(CONTROL_MODES)}", field="controller.mode"
        )
    return max(1, int(round(1.0 / (rate * timestep))))


def clip_command(u: npt.ArrayLike, mode: str, context: ControlContext) -> np.ndarray:
    """(n_act,) the command within the motors' limits; InvalidInputError when it has the wrong shape or NaN."""
    a = np.asarray(u, dtype=float).reshape(-1)
    n = context.lower.size
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(
            f"a controller must return {n} finite {'targets (rad)' if mode == 'servo' else 'torques (N·m)'}, "
            f"one per actuated joint; got shape {np.shape(u)}",
            field="controller",
        )
    if mode == "servo":
        return np.clip(a, context.lower, context.upper)
    return np.clip(a, -context.torque_limit, context.torque_limit)


@dataclass(frozen=True)
class ForceMetrics:
    """How a total-force history met its target (document 004's ΣF_ij against F_q)."""

    target: float  # N, F_q
    settling_time: float | None  # s, from the first touch until |ΣF − F_q| stays within `band` (None: never)
    band: float  # N, the settling band
    overshoot: float  # N, max(ΣF − F_q, 0) after the first touch
    steady_error: float  # N, mean ΣF − F_q over the steady window
    steady_std: float  # N, standard deviation of ΣF over the steady window (its variance is this squared)
    amplitude: float  # N, max |ΣF − F_q| over the steady window (004: ±0.2 N bottle, ±0.03 N pencil)
    window: tuple[float, float]  # s, the steady window


def force_metrics(
    t: np.ndarray, total: np.ndarray, target: float, window: tuple[float, float], band: float | None = None
) -> ForceMetrics:
    """Metrics of the total force `total` (T,) N sampled at `t` (T,) s; `band` default 10 % of the target
    (004's completion zone is 0 < ΔF < 0.1 F_q)."""
    band = 0.1 * target if band is None else band
    e = total - target
    touched = np.nonzero(total > 0)[0]
    first = int(touched[0]) if touched.size else len(t)
    outside = np.nonzero(np.abs(e[first:]) > band)[0]
    if first >= len(t):
        settling = None
    elif not outside.size:
        settling = 0.0
    elif outside[-1] + first + 1 < len(t):
        settling = float(t[outside[-1] + first + 1] - t[first])
    else:
        settling = None
    w = (t >= window[0]) & (t <= window[1])
    ew = e[w] if w.any() else e[-1:]
    return ForceMetrics(
        target=target,
        settling_time=settling,
        band=band,
        overshoot=float(max(e[first:].max(initial=0.0), 0.0)),
        steady_error=float(ew.mean()),
        steady_std=float(ew.std()),
        amplitude=float(np.abs(ew).max()),
        window=window,
    )
