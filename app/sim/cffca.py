"""Document 004's Contact Force Feedback Control Algorithm (CFFCA), and a PI force controller on the same setpoint.

**What 004 prints.** ΔF = ΣF_ij − F_q with F_q = G / f (the lifting condition Σ f F_ij = G), and four rules on ΔF:
servos forward when ΔF < 0; reverse when ΔF > 0.1 F_q; slower when ΔF ≤ 0.5 F_q; stop when 0 < ΔF < 0.1 F_q. 004
prints no membership functions, no rule table over the change of the error and no defuzzification: the rules are
crisp, on ΔF alone, and the setpoint is the *total* force (it never splits F_q over the contacts).

**What we choose** (every choice a parameter of `CffcaParams`):
- The rules overlap ("ΔF ≤ 0.5 F_q" also covers every ΔF < 0 and the stop zone): read as "−0.5 F_q ≤ ΔF < 0 →
  slow forward"; the stop and reverse rules decide ΔF > 0.
- They leave gaps at ΔF = 0 and ΔF = 0.1 F_q (no rule): closed by the blending below.
- Four linguistic values of e = ΔF / F_q — FAR (e < −0.5), NEAR (−0.5 ≤ e < 0), DONE (0 < e < 0.1), OVER
  (e > 0.1) — with trapezoidal memberships whose edges are linear ramps `blend` wide, centred on the printed
  boundaries −0.5, 0 and 0.1; neighbouring ramps are complementary, so the memberships sum to 1 everywhere.
- Each rule's output is a servo speed as a fraction of `speed` (rad/s): FAR → +1, NEAR → +`slow`, DONE → 0,
  OVER → −`reverse`. Defuzzification: the membership-weighted mean (zero-order Sugeno), a continuous piecewise-linear
  function of e bounded by [−reverse, 1] (tested by a dense sweep).
- The change of the error ec = d(ΔF)/dt / F_q (1/s, from successive readings) enters as a prediction,
  e + `ec_gain`·ec; `ec_gain` = 0 (the default) is 004's rules as printed.
- Which servos move (004's grasp strategies): **power** grasp — per finger, MP first until the proximal pad
  touches, then PIP until the middle pad touches, then DIP (which then keeps regulating: 004 finds the distal
  phalanges carry most of the force); a joint at its limit hands over to the next. **Precision** grasp — every
  flexion joint of the finger at once. Joints whose closing direction is undefined (abduction) hold still.
The controllers command servo targets: each call moves the active joints' targets by direction × speed × period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.core.closing import closing_directions
from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.presets import GraspPreset
from app.sim.control import DEFAULT_RATE, ControlContext, Observation
from app.sim.phases import CONTACT_FORCE, PhaseRules

STRATEGIES = ("power", "precision")
RULE_EDGES = (-0.5, 0.0, 0.1)  # e = ΔF / F_q: 004's printed boundaries FAR | NEAR | DONE | OVER


@dataclass(frozen=True)
class CffcaParams:
    """The CFFCA's speeds and our reading of its rules (see the module docstring)."""

    speed: float = 0.5  # rad/s, servo speed "forward" (FAR)
    slow: float = 0.1  # fraction of `speed` in NEAR (004: "servo speed is reduced")
    reverse: float = 0.1  # fraction of `speed` backwards in OVER
    blend: float = 0.04  # width of each membership ramp, in units of F_q (< 0.1: the DONE zone stays)
    ec_gain: float = 0.0  # s, e + ec_gain · ec (0: 004 as printed)

    def __post_init__(self) -> None:
        _positive("speed", self.speed, 10.0)
        _positive("slow", self.slow, 1.0)
        _positive("reverse", self.reverse, 1.0)
        _positive("blend", self.blend, 0.1)
        if not (np.isfinite(self.ec_gain) and 0.0 <= self.ec_gain <= 10.0):
            raise InvalidInputError(f"ec_gain must be in [0, 10] s, got {self.ec_gain}", field="controller.ec_gain")


@dataclass(frozen=True)
class PiParams:
    """A PI force controller on the servo targets of the same joints: the integral part moves them at
    speed · clip(−ki·e, −1, 1) rad/s (the CFFCA's speed limit), the proportional part adds −kp·e rad on top
    (e = ΔF / F_q). A derivative term on ec was tried and dropped: at the pads' noise (σ 2 mN, differenced at
    100 Hz) it only shook the servos (README)."""

    speed: float = 0.5  # rad/s, the same saturation as the CFFCA's forward speed
    ki: float = 1.0  # on e (full speed at e ≤ −1; 2 made the pencil oscillate, 0.5 the bottle: README)
    kp: float = 0.0  # rad per unit e (0: integral only — kp = 0.01 lost the pencil, see the README)

    def __post_init__(self) -> None:
        _positive("speed", self.speed, 10.0)
        _positive("ki", self.ki, 100.0)
        if not (np.isfinite(self.kp) and 0.0 <= self.kp <= 1.0):
            raise InvalidInputError(f"kp must be in [0, 1] rad, got {self.kp}", field="controller.kp")


def _positive(name: str, value: float, cap: float) -> None:
    if not (np.isfinite(value) and 0.0 < value <= cap):
        raise InvalidInputError(f"{name} must be in (0, {cap:g}], got {value}", field=f"controller.{name}")


def memberships(e: npt.ArrayLike, blend: float = CffcaParams.blend) -> np.ndarray:
    """(..., 4) memberships of e = ΔF / F_q in FAR, NEAR, DONE, OVER; each row sums to 1."""
    e = np.asarray(e, dtype=float)
    # r_k: how far e is past boundary k, 0 below the ramp, 1 above it
    r = [np.clip((e - edge) / blend + 0.5, 0.0, 1.0) for edge in RULE_EDGES]
    return np.stack([1.0 - r[0], r[0] - r[1], r[1] - r[2], r[2]], axis=-1)


def cffca_speed(e: npt.ArrayLike, ec: npt.ArrayLike, params: CffcaParams = CffcaParams()) -> np.ndarray:
    """Servo speed as a fraction of `params.speed` (+ closes) for e = ΔF / F_q and ec = d(ΔF)/dt / F_q (1/s):
    the defuzzified rule outputs, in [−reverse, 1]."""
    outputs = np.array([1.0, params.slow, 0.0, -params.reverse])
    mu = memberships(np.asarray(e, dtype=float) + params.ec_gain * np.asarray(ec, dtype=float), params.blend)
    return np.asarray(mu @ outputs / mu.sum(axis=-1))


def cffca_speed_scalar(e: float, ec: float, params: CffcaParams = CffcaParams()) -> float:
    """`cffca_speed` for one (e, ec), in plain Python (the controller's path: ~20× faster than numpy on scalars)."""
    x = e + params.ec_gain * ec
    r0, r1, r2 = (min(1.0, max(0.0, (x - edge) / params.blend + 0.5)) for edge in RULE_EDGES)
    return (1.0 - r0) + (r0 - r1) * params.slow - r2 * params.reverse


def pi_speed(e: npt.ArrayLike, params: PiParams = PiParams()) -> np.ndarray:
    """Servo speed of the PI baseline's integral part as a fraction of `params.speed`."""
    return np.clip(-params.ki * np.asarray(e, dtype=float), -1.0, 1.0)


@dataclass(frozen=True)
class GraspTask:
    """What the force controllers regulate: ΣF_ij (every pad) toward `target`, with `fingers` closing."""

    target: float  # N, F_q
    fingers: tuple[str, ...]
    strategy: str = "power"  # power | precision
    release_at: float | None = None  # s: open the hand from then on

    def __post_init__(self) -> None:
        if not (np.isfinite(self.target) and 0.0 < self.target <= 1000.0):
            raise InvalidInputError(
                f"target force must be in (0, 1000] N, got {self.target} (F_q = m |g| / f is 0 without gravity: "
                "give the controller a target)",
                field="controller.target",
            )
        if self.strategy not in STRATEGIES:
            raise InvalidInputError(
                f"strategy {self.strategy!r} unknown; valid: {', '.join(STRATEGIES)}", field="controller.strategy"
            )

    def phase_rules(self) -> PhaseRules:
        """The phases of this task (app.sim.phases)."""
        return PhaseRules(self.target, self.fingers, release_at=self.release_at)


def target_force(mass: float, friction: float, gravity: npt.ArrayLike) -> float:
    """004's F_q = G / f (N), G = m |g|."""
    if not (np.isfinite(friction) and friction > 0):
        raise InvalidInputError(f"friction f must be > 0 for F_q = G / f, got {friction}", field="mu")
    return float(mass * np.linalg.norm(np.asarray(gravity, dtype=float)) / friction)


def preset_task(preset: GraspPreset, *, release_at: float | None = None) -> GraspTask:
    """A document preset's task: F_q = m |g| / mu, its fingers; power with more than two fingers, else precision."""
    fingers = tuple(preset.fingers)
    strategy = "power" if len(fingers) > 2 else "precision"
    return GraspTask(target_force(preset.mass, preset.mu, preset.gravity), fingers, strategy, release_at)


@dataclass
class _Stages:
    joints: list[int]  # actuated indices, proximal → distal
    sites: list[np.ndarray]  # per joint: the pads on the link it brings into contact
    current: int = 0


@dataclass(eq=False)
class ForceController:
    """Base of the CFFCA and the PI baseline: servo targets moved along the closing directions at a speed the
    subclass computes from e and ec (see the module docstring)."""

    task: GraspTask
    rate: float = DEFAULT_RATE
    mode: str = "servo"
    label: str = "force controller"
    contact_force: float = CONTACT_FORCE
    _ctx: ControlContext | None = field(default=None, init=False, repr=False)
    _target: np.ndarray = field(default_factory=lambda: np.zeros(0), init=False, repr=False)  # (n_act,) rad
    _dir: np.ndarray = field(default_factory=lambda: np.zeros(0), init=False, repr=False)  # (n_act,) ±1 / 0
    _stages: list[_Stages] = field(default_factory=list, init=False, repr=False)
    _previous: float | None = field(default=None, init=False, repr=False)  # N, the last call's ΣF

    def speed(self) -> float:
        raise NotImplementedError

    def fraction(self, e: float, ec: float) -> float:
        raise NotImplementedError

    def start(self, context: ControlContext) -> None:
        hand = context.hand
        self._ctx = context
        self._target = context.q0.astype(float).copy()
        self._previous = None
        self._dir = np.zeros(hand.n_act)
        for c in closing_directions(hand):
            if c.joint in hand.actuated_names:
                self._dir[hand.actuated_names.index(c.joint)] = c.direction
        self._stages = [_stages(hand, name, context) for name in self.task.fingers]
        self._stages = [s for s in self._stages if s.joints]
        if not self._stages:
            raise InvalidInputError(
                f"no joint of the fingers {', '.join(self.task.fingers)} has a closing direction",
                field="controller.fingers",
            )

    def command(self, obs: Observation) -> np.ndarray:
        ctx = self._ctx
        assert ctx is not None, "start() first"
        r = obs.sensors
        total = float(r[r > self.contact_force].sum())  # pads above the noise floor (see CONTACT_FORCE)
        e = (total - self.task.target) / self.task.target
        ec = 0.0 if self._previous is None else (total - self._previous) / ctx.period / self.task.target
        self._previous = total
        release = obs.phase == "release"
        v = -1.0 if release else self.fraction(e, ec)
        step = v * self.speed() * ctx.period
        offset = 0.0 if release else self.offset(e)
        out = np.zeros_like(self._target)
        for s in self._stages:
            active = s.joints if release or self.task.strategy == "precision" else self._active(s, obs.sensors)
            self._target[active] += self._dir[active] * step
            out[active] = self._dir[active] * offset
        self._target = np.clip(self._target, ctx.lower, ctx.upper)
        return self._target + out

    def offset(self, e: float) -> float:
        """rad added to the active joints' targets in this command only (a proportional part; 0 by default)."""
        return 0.0

    def _active(self, s: _Stages, readings: np.ndarray) -> list[int]:
        """The joint of a power grasp's finger that moves now (MP, then PIP, then DIP)."""
        ctx = self._ctx
        assert ctx is not None
        while s.current < len(s.joints) - 1:
            j = s.joints[s.current]
            touched = s.sites[s.current].size and readings[s.sites[s.current]].max() > self.contact_force
            at_limit = self._target[j] >= ctx.upper[j] - 1e-9 if self._dir[j] > 0 else self._target[j] <= ctx.lower[j]
            if not (touched or at_limit):
                break
            s.current += 1
        return [s.joints[s.current]]


def _stages(hand: HandModel, finger: str, ctx: ControlContext) -> _Stages:
    f = hand.finger(finger)
    dirs = {c.joint: c.direction for c in closing_directions(hand)}
    joints, sites = [], []
    for k, name in enumerate(f.joints):
        if name not in hand.actuated_names or not dirs.get(name):
            continue
        link = f.links[k] if k < len(f.links) else None
        joints.append(hand.actuated_names.index(name))
        sites.append(np.array([i for i, lk in enumerate(ctx.site_links) if lk == link], dtype=int))
    return _Stages(joints, sites)


@dataclass(eq=False)
class Cffca(ForceController):
    """Document 004's CFFCA (see the module docstring)."""

    params: CffcaParams = field(default_factory=CffcaParams)
    label: str = "CFFCA (document 004)"

    def speed(self) -> float:
        return self.params.speed

    def fraction(self, e: float, ec: float) -> float:
        return cffca_speed_scalar(e, ec, self.params)


@dataclass(eq=False)
class PiForce(ForceController):
    """PI force control on the same setpoint, joints and speed limit: the baseline."""

    params: PiParams = field(default_factory=PiParams)
    label: str = "PI force control (baseline)"

    def speed(self) -> float:
        return self.params.speed

    def fraction(self, e: float, ec: float) -> float:
        return float(pi_speed(e, self.params))

    def offset(self, e: float) -> float:
        return -self.params.kp * e
