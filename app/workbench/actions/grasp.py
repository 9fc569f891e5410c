"""The grasp's slow work: close the hand on the object, plan on demand, the quality of a pass's plan and its
pin check (document 001, `app.core.joint_loads`).

All run on the session's worker. Quality (ε, payload, and the cause of an infeasible plan)
waits for a pause in the updates (`QUALITY_DELAY_S`) and belongs to one pass (its generation): a
newer pass makes it stale.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from app.core.contact import close_until_contact
from app.core.errors import HandbenchError
from app.core.hand import HandModel
from app.core.joint_loads import plan_joint_loads
from app.core.plan import GraspPlan, GraspRequest, plan_grasp
from app.workbench import objects, plots
from app.workbench.contract import SessionResult
from app.workbench.jobs import Job
from app.workbench.pin_bars import pin_bars_html
from app.workbench.pipeline import error_message, grasp_request, status_changed

if TYPE_CHECKING:
    from app.workbench.session import Session

log = logging.getLogger(__name__)

QUALITY_DELAY_S = 0.15  # quality waits for this long a pause in the updates (e.g. a drag that stops)


def close(session: Session, hand: HandModel, _: Any) -> None:
    """Close the hand until contact (the object's preset says which fingers); the pass it triggers plans."""
    q, obj, _settings, requests = session.current(hand)
    if obj is None:
        session.say("object", "no object to close the hand on")
        return
    inputs = session.view.read_inputs().obj
    fingers = objects.closing_fingers(hand, inputs.choice) if inputs is not None else None
    session.worker.submit(
        Job(  # the closed q only: the pass it triggers plans the forces
            "close",
            run=lambda: close_until_contact(hand, q, obj, fingers=None if fingers is None else list(fingers)),
            apply=lambda q_closed: session.set_q(hand, q_closed),
            fail=lambda exc: session.say("object", f"closing failed: {error_message(exc)}"),
            is_current=session.state.unchanged(hand, requests),
            label="Closing the hand until contact…",
        )
    )


def plan(session: Session, hand: HandModel, _: Any) -> None:
    """Plan the grasp forces with quality now (the button; live planning may be off)."""
    q, obj, settings, requests = session.current(hand)
    if obj is None:
        session.say("object", "no object to plan a grasp on")
        return
    request = grasp_request(hand, q, obj, settings, quality=True)
    session.worker.submit(
        Job(
            "plan",
            run=lambda: plan_grasp(request),
            apply=lambda answer: show_plan(session, hand, answer, request),
            fail=lambda exc: session.say("object", f"planning failed: {error_message(exc)}"),
            is_current=session.state.unchanged(hand, requests),
            label="Planning grasp forces…",
        )
    )


def show_plan(session: Session, hand: HandModel, answer: GraspPlan, request: GraspRequest) -> None:
    """Draw the on-demand plan over the last pass, its quality, and its motors' utilisation."""
    state = session.state
    with state.draw_lock:
        with state.lock:
            base = state.result
        if base is None:
            return
        shown = replace(base, plan=answer, request=request, plan_error="")
        drawn = session.view.show_result(session.session_id, hand, shown)
        session.view.show_quality(answer)
        state.record_drawn(answer, drawn)
    check_pins(session, answer, request)
    if answer.forces is not None:
        session.view.show_plot(
            "utilisation", plots.utilisation_figure(answer.forces.joint_names, answer.forces.torque_utilisation)
        )


def after_pass(session: Session, hand: HandModel, result: SessionResult, generation: int) -> None:
    """Queue quality (and the cause of an infeasible plan) for this pass's plan, once the updates pause
    (not for a penetrating plan: its status line is final)."""
    live, request = result.plan, result.request
    check_pins(session, live, request, lambda: session.state.generation == generation)
    if live is None or live.forces is None or request is None or live.status == "penetrating":
        session.worker.cancel("quality")  # a penetrating plan has no quality (plan_grasp skips it)
        return

    def run() -> tuple[GraspPlan, GraspRequest]:  # the request is built here, off the pass's thread
        full = replace(request, quality=True, diagnose=True)
        return plan_grasp(full), full

    session.worker.submit(
        Job(
            "quality",
            run=run,
            apply=lambda answer: show_quality(session, hand, result, generation, *answer),
            fail=lambda exc: quality_failed(session, exc),
            is_current=lambda: session.state.generation == generation,
        ),
        delay=QUALITY_DELAY_S,
    )


def quality_failed(session: Session, exc: Exception) -> None:
    log.warning("session %d: quality failed: %s", session.session_id, exc)
    session.say("object", f"grasp quality (ε, payload, an infeasible plan's cause) failed: {error_message(exc)}")


def show_quality(
    session: Session, hand: HandModel, result: SessionResult, generation: int, full: GraspPlan, request: GraspRequest
) -> None:
    """Show the quality of pass `generation`'s plan; if the full plan's status line differs (an undiagnosed
    plan's cause, the least-relaxed forces as arrows; a warning only quality finds), draw the full one."""
    state = session.state
    with state.draw_lock:
        with state.lock:
            if state.generation != generation or state.closed:
                return
        drawn = None
        if status_changed(result.plan, full):
            drawn = session.view.show_result(session.session_id, hand, replace(result, plan=full, request=request))
        session.view.show_quality(full)
        state.record_drawn(full, drawn)


def check_pins(
    session: Session,
    plan: GraspPlan | None,
    request: GraspRequest | None,
    is_current: Callable[[], bool] = lambda: True,
) -> None:
    """The Forces tab's pin check of `plan` (its joint loads with the tab's pin), on the worker once the updates
    pause like quality; without a pin, forces or a valid size it says so at once."""
    view = session.view
    try:
        pin_ = view.read_pin()
    except HandbenchError as exc:
        view.show_pins(pin_bars_html(None, f"pins: {exc.message}"))
        return
    if pin_ is None or plan is None or plan.forces is None or request is None:
        view.show_pins("" if pin_ is None else pin_bars_html(None, "pins: no forces to check"))
        session.worker.cancel("pins")
        return
    session.worker.submit(
        Job(
            "pins",
            run=lambda: pin_bars_html(plan_joint_loads(plan, request, pin_)),
            apply=view.show_pins,
            fail=lambda exc: view.show_pins(pin_bars_html(None, f"pins: {error_message(exc)}")),
            is_current=is_current,
        ),
        delay=QUALITY_DELAY_S,
    )
