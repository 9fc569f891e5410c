"""Grasp phases from the pads' readings: approach → contact → loading → holding → release (in that order only).

Document 004 reports four phases for its grasps — initial contact (low ΣF), rapid force increase (servos
forward), slowed adjustment (|ΔF| ≤ 0.5 F_q) and completion (0 < ΔF < 0.1 F_q) — with ΔF = ΣF_ij − F_q. Our
names and entry conditions (each from the readings a controller sees, never from the simulator's truth):

- approach: from t = 0, no pad reads.
- contact: any pad reads more than `contact_force` (004's initial contact).
- loading: every grasping finger has a pad above `contact_force`, or ΣF ≥ 0.5 F_q (004's slowed-adjustment
  boundary) — whichever comes first (a finger that never reaches the object must not block the later phases).
- holding: 0 < ΔF < 0.1 F_q held for `dwell` s without a break (004's completion).
- release: at `release_at` s, if given (004 does not release; the controllers then open the hand).
A phase is entered once; the log is a list of (phase, t).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core.errors import InvalidInputError

PHASES = ("approach", "contact", "loading", "holding", "release")
CONTACT_FORCE = 0.02  # N: a pad reading above this is a touch; ΣF sums only such pads (the default noise is
# σ 2 mN a pad: 20 untouched pads clipped at 0 would add ~16 mN of bias, 7 % of the pencil's F_q)
DWELL = 0.2  # s in the completion zone before `holding`


@dataclass(frozen=True)
class PhaseEvent:
    phase: str
    t: float  # s


@dataclass(frozen=True)
class PhaseRules:
    """When each phase begins (see the module docstring). SI units."""

    target: float  # N, F_q
    fingers: tuple[str, ...]  # the grasping fingers (whose touches make `loading`)
    contact_force: float = CONTACT_FORCE
    dwell: float = DWELL
    release_at: float | None = None  # s

    def __post_init__(self) -> None:
        if not (np.isfinite(self.target) and self.target > 0):
            raise InvalidInputError(f"the target force F_q must be > 0 N, got {self.target}", field="controller")
        if not (np.isfinite(self.contact_force) and self.contact_force >= 0):
            raise InvalidInputError(f"contact_force must be >= 0 N, got {self.contact_force}", field="controller")
        if not (np.isfinite(self.dwell) and self.dwell >= 0):
            raise InvalidInputError(f"dwell must be >= 0 s, got {self.dwell}", field="controller")


class PhaseTracker:
    """Follows the phases of one run; `update` at every controller call."""

    def __init__(self, rules: PhaseRules, site_fingers: tuple[str | None, ...]) -> None:
        self.rules = rules
        self.log: list[PhaseEvent] = [PhaseEvent("approach", 0.0)]
        self._finger_sites = {
            f: np.array([k for k, g in enumerate(site_fingers) if g == f], dtype=int) for f in rules.fingers
        }
        self._zone_since: float | None = None

    @property
    def phase(self) -> str:
        return self.log[-1].phase

    def _enter(self, phase: str, t: float) -> None:
        self.log.append(PhaseEvent(phase, t))

    def update(self, t: float, readings: np.ndarray) -> str:
        """The phase at time `t` given the pads' `readings` (N)."""
        r = self.rules
        total = float(readings[readings > r.contact_force].sum())
        e = total - r.target
        if r.release_at is not None and t >= r.release_at and self.phase != "release":
            self._enter("release", t)
        phase = self.phase
        if phase == "approach" and readings.max(initial=0.0) > r.contact_force:
            self._enter("contact", t)
        elif phase == "contact":
            touching = all(
                idx.size and readings[idx].max(initial=0.0) > r.contact_force for idx in self._finger_sites.values()
            )
            if touching or e >= -0.5 * r.target:
                self._enter("loading", t)
        elif phase == "loading":
            if 0.0 < e < 0.1 * r.target:
                self._zone_since = t if self._zone_since is None else self._zone_since
                if t - self._zone_since >= r.dwell - 1e-9:
                    self._enter("holding", t)
            else:
                self._zone_since = None
        return self.phase
