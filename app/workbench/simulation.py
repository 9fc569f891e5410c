"""A Simulate-tab run: the tab's scene (hand pose, object, Forces-tab gravity and wrench, μ, λ) simulated on
MuJoCo (`app.sim.run.simulate`) under one of three drives, and what the tab shows of it.

Drives (`DRIVES`):
- `document`: how the hand's design document closes it (`app.sim.documents.document_drive`: 001's STEP torques
  for quad4, 002's proximal → medial → distal sequence for tri9, else a servo toward the pose closing until
  contact finds), starting from the tab's current pose — the REST default drive for the same scene;
- `servo`: position servos from the hand's open pose to the tab's current pose, a STEP over `SERVO_CLOSE_S`;
- `plan`: the current static plan's torques (`app.sim.drives.plan_drive`), from the current pose: a hold test.

Gravity (`GRAVITY_MODES`, the Forces tab's vector): `on` from the start; `after closing` switched on by a STEP
over `GRAVITY_RAMP_S` once the drive stops changing (an object the open hand does not carry, e.g. dhmn5's bottle,
is grasped before it can fall); `off`.

Closed loop (`CONTROLLERS`, issue 17): document 004's CFFCA or the PI baseline (`app.sim.closed_loop`, the
function REST's `controller` goes through, with the controllers' default parameters) reads the hand's pads and
commands servos from the tab's current pose; the drive is then unused. Its setpoint F_q (`SETPOINTS`): the
document's printed value for a document object that has one (dhmn5's bottle and pencil, 004) — while the object's
mass and μ are the document's — else G / f = m |g| / μ (REST's default); or typed. Closed-loop runs step at
`CLOSED_LOOP_DT` (at REST's default 2 ms the bottle grasp chatters). A lift (any run): the object is held by a soft
holder without gravity until `lift_at` s, then let go as gravity comes in over `closed_loop.LIFT_RAMP` s (REST's
`lift_at`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import plotly.graph_objects as go

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.plan import GraspPlan
from app.core.presets import GraspPreset
from app.sim import closed_loop
from app.sim.cffca import ForceController, target_force
from app.sim.closed_loop import CONTROLLERS, ForceControl
from app.sim.documents import Scene, document_drive, document_setpoint
from app.sim.drives import Drive, Input, Step, plan_drive, servo_drive
from app.sim.phases import CONTACT_FORCE
from app.sim.result import SimResult
from app.sim.run import CLOSED_LOOP_DT, simulate
from app.sim.sensors import SensorSettings
from app.sim.settings import SimSettings
from app.workbench import sim_plots
from app.workbench.playback import Track

DRIVES = ("document", "servo", "plan")
DRIVE_LABELS = {  # the Drive menu's words (short: the menu is ~30 characters wide; the note below it says more)
    "document": "the hand's document drive",
    "servo": "servo to the current pose",
    "plan": "the plan's torques (hold test)",
}
GRAVITY_MODES = ("on", "after closing", "off")
CONTROLLER_LABELS = {  # the Controller menu's words, in `closed_loop.CONTROLLERS` order
    "none": "open loop (the drive)",
    "cffca": "CFFCA (document 004)",
    "pi": "PI force control (baseline)",
}
SETPOINTS = ("document", "typed")  # F_q: the document's (else G / f), or the typed value
GRAVITY_RAMP_S = 0.2  # s, gravity's STEP from 0 to full once the drive has settled ("after closing")
MAX_DURATION_S = 10.0  # s simulated at most from the tab (5,000 steps at 2 ms)
SERVO_CLOSE_S = 0.5  # s, the servo drive's STEP from the open to the current pose
PROGRESS_EVERY_S = 0.1  # s between two progress updates in the status block


@dataclass(frozen=True)
class SimInputs:
    """The Simulate tab's fields."""

    drive: str = "document"  # one of DRIVES
    duration: float = 3.0  # s simulated
    gravity: str = "on"  # one of GRAVITY_MODES: the Forces tab's gravity on the hand and the object, and when
    controller: str = "none"  # one of closed_loop.CONTROLLERS
    setpoint: str = "document"  # one of SETPOINTS
    target: float = 1.0  # N, the typed F_q (setpoint "typed")
    lift_at: float | None = None  # s: the object is held until then, then lifted (None: no holder)


@dataclass(frozen=True)
class Setpoint:
    """The F_q a closed-loop run regulates ΣF to, and where it comes from."""

    target: float  # N
    band: float | None  # N, the document's reported ± oscillation about it (None: none printed)
    source: str  # in words, for the panel


@dataclass(frozen=True, eq=False)
class SimRun:
    """A finished (or failed) run and what the tab shows of it."""

    hand: HandModel
    result: SimResult
    settings: SimSettings
    summary: str  # Markdown
    track: Track | None = None  # None: nothing to play (the run failed)
    figures: dict[str, go.Figure] = field(default_factory=dict)
    setpoint: Setpoint | None = None  # closed loop: F_q (None: open loop)
    lift_at: float | None = None  # s, the lift (None: none)
    sensor_range: float = SensorSettings.range  # N, the pads' full scale


def document_label(hand: HandModel) -> str:
    """What the document drive does for this hand, in words."""
    if "step_torques_001_Nm" in hand.metadata.get("extra", {}):
        return "document 001's STEP torques"
    if hand.id == "tri9":
        return "document 002's sequence: proximal → medial → distal"
    return "a servo toward the pose closing until contact finds (no document drive for this hand)"


def check_inputs(inputs: SimInputs) -> None:
    if inputs.drive not in DRIVES:
        raise InvalidInputError(f"unknown drive {inputs.drive!r}; valid: {', '.join(DRIVES)}", field="drive")
    if inputs.gravity not in GRAVITY_MODES:
        raise InvalidInputError(
            f"unknown gravity mode {inputs.gravity!r}; valid: {', '.join(GRAVITY_MODES)}", field="gravity"
        )
    if not (math.isfinite(inputs.duration) and 0 < inputs.duration <= MAX_DURATION_S):
        raise InvalidInputError(
            f"duration must be in (0, {MAX_DURATION_S:g}] s, got {inputs.duration:g}", field="duration"
        )
    if inputs.controller not in CONTROLLERS:
        raise InvalidInputError(
            f"unknown controller {inputs.controller!r}; valid: {', '.join(CONTROLLERS)}", field="controller"
        )
    if inputs.setpoint not in SETPOINTS:
        raise InvalidInputError(
            f"unknown setpoint {inputs.setpoint!r}; valid: {', '.join(SETPOINTS)}", field="setpoint"
        )
    if inputs.lift_at is not None:
        if not (math.isfinite(inputs.lift_at) and 0 <= inputs.lift_at < inputs.duration):
            raise InvalidInputError(
                f"the lift must come before the end of the run: lift at {inputs.lift_at:g} s, duration "
                f"{inputs.duration:g} s",
                field="lift_at",
            )
        if inputs.gravity == "after closing":
            raise InvalidInputError(
                f"a lift brings gravity in itself (at the lift, over {closed_loop.LIFT_RAMP:g} s): choose gravity on "
                "(or off) with a lift",
                field="gravity",
            )


def setpoint(
    hand: HandModel, inputs: SimInputs, obj: GraspObject, gravity: np.ndarray, preset: GraspPreset | None
) -> Setpoint:
    """The F_q of a closed-loop run: typed; or the document's for a document object with one, while its mass and μ
    are the document's; else G / f of the object (REST's default)."""
    if inputs.setpoint == "typed":  # checked where REST's is: GraspTask (app.sim.cffca), in force_controller
        return Setpoint(inputs.target, None, "typed")
    g_over_f = target_force(obj.mass, obj.mu, gravity)
    doc = document_setpoint(hand, preset.name) if preset is not None else None
    if doc is not None and preset is not None:
        same = math.isclose(obj.mass, preset.mass, rel_tol=1e-9) and math.isclose(obj.mu, preset.mu, rel_tol=1e-9)
        if same:
            return Setpoint(doc.target, doc.band, f"{doc.source}'s for the {preset.name} (G / f = {g_over_f:.4f} N)")
        return Setpoint(
            g_over_f,
            None,
            f"G / f = m |g| / μ: the object's mass or μ is not {doc.source}'s {preset.name} "
            f"({preset.mass * 1e3:g} g, μ {preset.mu:g})",
        )
    return Setpoint(g_over_f, None, "G / f = m |g| / μ of the object (document 004's rule)")


def force_controller(
    hand: HandModel,
    inputs: SimInputs,
    target: Setpoint,
    obj: GraspObject,
    gravity: np.ndarray,
    fingers: tuple[str, ...] | None,
) -> Callable[[], ForceController]:
    """The chosen controller's factory (`closed_loop.force_controller`, as REST builds it)."""
    control = ForceControl(inputs.controller, target.target)
    return closed_loop.force_controller(
        hand, control, mass=obj.mass, mu=obj.mu, gravity=gravity, timestep=CLOSED_LOOP_DT, closing=fingers
    )


def make_drive(
    hand: HandModel,
    inputs: SimInputs,
    q: np.ndarray,
    q_open: np.ndarray,
    obj: GraspObject,
    plan: GraspPlan | None,
    gravity: np.ndarray,
    fingers: tuple[str, ...] | None = None,
) -> tuple[Drive, np.ndarray]:
    """The drive and the start pose (rad) of a run from the tab's pose `q` (rad), open pose `q_open`; `fingers`:
    those the object's preset closes (None: every finger), as "Close until contact" and REST's `close_fingers`."""
    if inputs.drive == "document":
        return document_drive(hand, Scene(q, obj, fingers)), q
    if inputs.drive == "servo":
        targets: dict[str, Input] = {
            n: Step(0.0, float(q_open[i]), SERVO_CLOSE_S, float(q[i]))
            for i, n in enumerate(hand.actuated_names)
            if q[i] != q_open[i]
        }
        if not targets:
            raise InvalidInputError(
                "the current pose is the open pose: move the joints (or Close, Hand tab) to servo toward", field="drive"
            )
        return servo_drive(hand, targets, base=q_open, label="servo from the open to the current pose"), q_open
    if plan is None or plan.forces is None:
        raise InvalidInputError(
            "no plan with contacts to take torques from: close the hand on the object (Hand tab) with live "
            "planning on (Forces tab)",
            field="drive",
        )
    return plan_drive(hand, plan, gravity), q


def gravity_ramp(inputs: SimInputs, drive: Drive) -> tuple[float, float] | None:
    """(t0, t1) s of gravity's STEP for `after closing` (None: gravity as given from the start); InvalidInputError
    when the run ends before it."""
    if inputs.gravity != "after closing":
        return None
    if inputs.controller != "none":
        raise InvalidInputError(
            "gravity once closed follows the open-loop drive: with a controller, choose a lift (the object is held "
            "until then) or gravity on / off",
            field="gravity",
        )
    t0 = drive.settle_time
    if t0 + GRAVITY_RAMP_S >= inputs.duration:
        raise InvalidInputError(
            f"gravity after closing comes on at {t0:g} s (when the drive stops changing) over {GRAVITY_RAMP_S:g} s: "
            f"run longer than {t0 + GRAVITY_RAMP_S:g} s, or choose gravity on or off",
            field="duration",
        )
    return t0, t0 + GRAVITY_RAMP_S


def run(
    hand: HandModel,
    obj: GraspObject,
    drive: Drive,
    q0: np.ndarray,
    duration: float,
    *,
    gravity: np.ndarray,
    wrench: np.ndarray,
    margin: float,
    ramp: tuple[float, float] | None = None,
    progress: Callable[[float], None] | None = None,
    controller: Callable[[], ForceController] | None = None,
    target: Setpoint | None = None,
    lift_at: float | None = None,
) -> SimRun:
    """Simulate and prepare what the tab shows (on the tab's simulation thread, under its budget); closed loop
    with `controller` (a factory, `force_controller`) on `target`, a lift at `lift_at` s."""
    settings = closed_loop.closed_loop_physics() if controller is not None else SimSettings()
    control = controller() if controller is not None else None
    fixed_until, lift_ramp = closed_loop.lift(lift_at)
    result = simulate(
        hand,
        obj,
        drive,
        duration,
        settings=settings,
        q0=q0,
        gravity=gravity,
        object_wrench=wrench if np.any(wrench) else None,
        margin=margin,
        gravity_ramp=lift_ramp or ramp,
        progress=progress,
        controller=control,
        sensors=SensorSettings(),
        phases=control.task.phase_rules() if control is not None else None,
        fixed_until=fixed_until,
    )
    if result.status != "done" or result.series is None:
        return SimRun(hand, result, settings, failed_markdown(result), setpoint=target, lift_at=lift_at)
    track = Track.of(result.series)
    figures = sim_plots.figures(hand, result, settings, target, lift_at)
    summary = summary_markdown(result, target, lift_at)
    return SimRun(hand, result, settings, summary, track, figures, target, lift_at)


def throttled(report: Callable[[float], None], every_s: float = PROGRESS_EVERY_S) -> Callable[[float], None]:
    """`report(fraction)` at most every `every_s` s (and at 100 %)."""
    last = [0.0]

    def progress(fraction: float) -> None:
        now = time.monotonic()
        if now - last[0] >= every_s or fraction >= 1.0:
            last[0] = now
            report(fraction)

    return progress


def failed_markdown(result: SimResult) -> str:
    return f"✗ **run {result.status}** after {result.steps} steps: {result.reason}"


def _mm(x: float) -> str:
    return f"{x * 1e3:.2f} mm"


def closed_loop_lines(r: SimResult, target: Setpoint | None) -> list[str]:
    """F_q and where it comes from, the phases entered, and ΣF of the last sample as the controller read it."""
    if target is None or r.events is None or r.series is None:
        return []
    s = r.series
    last = s.sensors[-1] if s.sensors.size else np.zeros(0)
    total = float(last[last > CONTACT_FORCE].sum())
    band = f" ± {target.band:g} N" if target.band is not None else ""
    phases = ", ".join(f"{p.phase} {p.t:.2f} s" for p in r.events.phases) or "none"
    return [
        f"F_q = **{target.target:.5g} N**{band} ({target.source}); ΣF at the end {total:.3f} N "
        f"(ΔF {total - target.target:+.3f} N, pads above {CONTACT_FORCE * 1e3:g} mN)",
        f"phases: {phases}",
    ]


def summary_markdown(r: SimResult, target: Setpoint | None = None, lift_at: float | None = None) -> str:
    """Held / slipped / dropped, first touches, penetration, and the static plan beside the simulated forces;
    closed loop: F_q, the phases and the final ΣF."""
    assert r.events is not None and r.summary is not None
    e, m = r.events, r.summary
    if e.drop_t is not None:
        head = f"✗ **dropped** at t = {e.drop_t:.2f} s"
        if (not e.first_touch or e.first_touch[0].t > e.drop_t) and not r.controller:
            head += (
                " — it fell before the hand touched it: start closed (Close, Hand tab), or turn gravity on once "
                "the hand has closed"
            )
        elif r.controller and not any(p.phase == "holding" and p.t < e.drop_t for p in e.phases):
            head += " — the controller had not reached its holding phase (0 < ΔF < 0.1 F_q for 0.2 s)"
            if lift_at is None:
                head += ": hold the object until a lift (Hold until a lift) later than the grasp takes"
    elif e.slip_t is not None:
        head = f"⚠ **slipped** {_mm(m.slip)} relative to the palm (from t = {e.slip_t:.2f} s)"
    else:
        head = f"✓ **held** (moved {_mm(m.slip)} relative to the palm after {m.slip_from:.2f} s)"
    real = r.duration / r.wall_time if r.wall_time > 0 else math.inf
    lines = [
        head,
        f"{r.drive}; {r.duration:g} s in {r.wall_time:.2f} s ({real:.0f}× real time)",
        *closed_loop_lines(r, target),
        "first touch: " + (", ".join(f"{f.link} {f.t:.2f} s" for f in e.first_touch) or "none"),
        f"penetration: {_mm(m.max_penetration)} settled, {_mm(m.peak_penetration)} peak · object moved "
        f"{_mm(m.object_displacement)} · coupling residual {m.coupling_residual:.4f} rad",
    ]
    if m.slip_from >= 0.9 * r.duration:
        lines.append(
            f"⚠ the drive was still changing until {m.slip_from:.2f} s, near the end: run longer to judge the hold"
        )
    lines += [f"⚠ {w}" for w in r.warnings]
    text = "  \n".join(lines)
    sp = r.static_plan
    if sp is None:
        return text
    links = list(dict.fromkeys([*m.forces_per_link, *sp.forces_per_link]))
    rows = [
        f"| {link} | {m.forces_per_link.get(link, 0.0):.2f} | {sp.forces_per_link.get(link, 0.0):.2f} |"
        for link in links
    ]
    payload = f", max payload {sp.max_payload:.3g} kg" if sp.max_payload is not None else ""
    table = "\n".join(["| link | simulated (N) | static plan (N) |", "|---|---:|---:|", *rows])
    return (
        f"{text}\n\n**Steady normal forces** (last 10 % of the run) beside the static plan at the settled pose "
        f"({sp.status}{payload}):\n\n{table}\n\n*{sp.caveat}*"
    )
