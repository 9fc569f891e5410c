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
from app.sim.documents import Scene, document_drive
from app.sim.drives import Drive, Input, Step, plan_drive, servo_drive
from app.sim.result import SimResult
from app.sim.run import simulate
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


@dataclass(frozen=True, eq=False)
class SimRun:
    """A finished (or failed) run and what the tab shows of it."""

    hand: HandModel
    result: SimResult
    settings: SimSettings
    summary: str  # Markdown
    track: Track | None = None  # None: nothing to play (the run failed)
    figures: dict[str, go.Figure] = field(default_factory=dict)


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
) -> SimRun:
    """Simulate and prepare what the tab shows (on the tab's simulation thread, under its budget)."""
    settings = SimSettings()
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
        gravity_ramp=ramp,
        progress=progress,
    )
    if result.status != "done" or result.series is None:
        return SimRun(hand, result, settings, failed_markdown(result))
    track = Track.of(result.series)
    return SimRun(hand, result, settings, summary_markdown(result), track, sim_plots.figures(hand, result, settings))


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


def summary_markdown(r: SimResult) -> str:
    """Held / slipped / dropped, first touches, penetration, and the static plan beside the simulated forces."""
    assert r.events is not None and r.summary is not None
    e, m = r.events, r.summary
    if e.drop_t is not None:
        head = f"✗ **dropped** at t = {e.drop_t:.2f} s"
        if not e.first_touch or e.first_touch[0].t > e.drop_t:
            head += (
                " — it fell before the hand touched it: start closed (Close, Hand tab), or turn gravity on once "
                "the hand has closed"
            )
    elif e.slip_t is not None:
        head = f"⚠ **slipped** {_mm(m.slip)} relative to the palm (from t = {e.slip_t:.2f} s)"
    else:
        head = f"✓ **held** (moved {_mm(m.slip)} relative to the palm after {m.slip_from:.2f} s)"
    real = r.duration / r.wall_time if r.wall_time > 0 else math.inf
    lines = [
        head,
        f"{r.drive}; {r.duration:g} s in {r.wall_time:.2f} s ({real:.0f}× real time)",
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
