"""The Simulate tab's Run and Cancel: a MuJoCo run of the tab's scene as a job on the session's simulation
thread (`Session.sim_worker`, its own `Worker`: a run never holds up the tab's closing, quality or plots, nor
viser's callback threads), under the job budget; progress in the status block, the outcome in the tab."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from app.core.errors import HandbenchError, InvalidInputError
from app.core.hand import HandModel
from app.sim.drives import servo_drive
from app.workbench import objects, simulation
from app.workbench.jobs import Job
from app.workbench.pipeline import error_message

if TYPE_CHECKING:
    from app.workbench.session import Session

KIND = "simulate"
SLOT = "sim"  # the status block's progress slot of the simulation thread


def simulate(session: Session, hand: HandModel, _: Any) -> None:
    """Run the tab's scene under the chosen drive or controller (a newer Run replaces a running one)."""
    try:
        inputs = session.view.read_sim_inputs()
        simulation.check_inputs(inputs)
    except HandbenchError as exc:
        session.view.show_simulation(None, exc.message)
        return
    q, obj, settings, _requests = session.current(hand)
    if obj is None:
        session.view.show_simulation(None, "no object to simulate: pick one (Object tab)")
        return
    choice = session.view.read_inputs().obj
    q_open = objects.open_pose(hand, choice.choice if choice else None)
    fingers = objects.closing_fingers(hand, choice.choice) if choice is not None else None
    preset = objects.document_preset(hand, choice.choice, choice.case) if choice is not None else None
    plan = session.result.plan if session.result is not None else None
    gravity = np.asarray(settings.gravity if inputs.gravity != "off" else (0.0, 0.0, 0.0), dtype=float)
    wrench = np.asarray(settings.wrench, dtype=float)
    target, controller = None, None
    if inputs.controller != "none":
        try:
            target = simulation.setpoint(hand, inputs, obj, np.asarray(settings.gravity, dtype=float), preset)
            controller = simulation.force_controller(hand, inputs, target, obj, gravity, fingers)
        except HandbenchError as exc:
            session.view.show_simulation(None, exc.message)
            return
    label = f"Simulating {hand.id}, {inputs.duration:g} s…"
    view = session.view

    def report(fraction: float) -> None:
        view.show_progress(f"Simulating {hand.id}, {inputs.duration:g} s: {fraction:.0%}", SLOT)

    def run() -> simulation.SimRun:
        if controller is not None:  # the controller moves the servos from the current pose (REST: `q`)
            drive, q0 = servo_drive(hand, q, label="servo gains for the controller"), q
        else:
            drive, q0 = simulation.make_drive(hand, inputs, q, q_open, obj, plan, gravity, fingers)
        ramp = simulation.gravity_ramp(inputs, drive)
        return simulation.run(
            hand,
            obj,
            drive,
            q0,
            inputs.duration,
            gravity=gravity,
            wrench=wrench,
            margin=settings.margin,
            ramp=ramp,
            progress=simulation.throttled(report),
            controller=controller,
            target=target,
            lift_at=inputs.lift_at,
        )

    view.show_simulation(None, "")
    session.sim_worker.submit(
        Job(
            KIND,
            run=run,
            apply=lambda r: view.show_simulation(r, ""),
            fail=lambda exc: view.show_simulation(None, _failure(exc)),
            is_current=lambda: session.state.hand is hand,
            label=label,
        )
    )


def cancel(session: Session, hand: HandModel, _: Any) -> None:
    """Stop the run (it stops within 50 steps); its result is dropped."""
    if KIND in session.sim_worker.busy:
        session.sim_worker.cancel(KIND)
        session.view.show_simulation(None, "run cancelled")
    else:
        session.view.show_simulation(None, "no run to cancel")


def _failure(exc: Exception) -> str:
    if isinstance(exc, InvalidInputError):
        return exc.message
    return error_message(exc)
