"""The Plots tab's buttons: document 000's STEP torques and fingertip force map, computed on the worker.

The numbers come from `app.core.analyses` (the REST API serves the same); `app.workbench.plots` draws them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from app.core import analyses
from app.core.contact import close_until_contact
from app.core.errors import HandbenchError
from app.core.hand import HandModel
from app.core.kinematics import finger_actuated
from app.workbench import objects, plots
from app.workbench.jobs import Job
from app.workbench.pipeline import error_message

if TYPE_CHECKING:
    from app.workbench.session import Session


def _plot_inputs(session: Session) -> tuple[str, tuple[float, ...] | None] | None:
    """The tab's finger and motor torques (N·m), or None after saying why they do not parse."""
    try:
        return session.view.read_plot_inputs()
    except HandbenchError as exc:
        session.say("plots", exc.message)
        return None


def plot_torques(session: Session, hand: HandModel, _: Any) -> None:
    """Torques along the STEP motion from the open pose to the current one (closed on the object first if
    the finger is still open)."""
    read = _plot_inputs(session)
    if read is None:
        return
    finger = read[0]
    q, obj, settings, _requests = session.current(hand)
    choice = session.view.read_inputs().obj
    q_open = objects.open_pose(hand, choice.choice if choice else None)

    def run():
        q_closed = q
        moved = finger_actuated(hand, finger)
        if obj is not None and np.allclose(q_closed[moved], q_open[moved]):  # still open: close it first
            q_closed = close_until_contact(hand, q_open, obj)
        return plots.torque_figure(analyses.step_torques(hand, finger, q_open, q_closed, settings.gravity))

    _plot_job(session, hand, "torques", run, "Computing joint torques along the motion…")


def plot_force_map(session: Session, hand: HandModel, _: Any) -> None:
    """|F| at the fingertip over the swept joints for the tab's motor torques (default their limits)."""
    read = _plot_inputs(session)
    if read is None:
        return
    finger, tau = read
    q = session.current(hand)[0]
    run = lambda: plots.force_map_figure(analyses.force_map(hand, finger, tau, q))  # noqa: E731
    _plot_job(session, hand, "force_map", run, "Computing the fingertip force map…")


def _plot_job(session: Session, hand: HandModel, key: str, run: Callable[[], Any], label: str) -> None:
    def apply(figure: Any) -> None:
        session.say("plots", "")
        session.view.show_plot(key, figure)

    session.worker.submit(
        Job(
            f"plot_{key}",
            run=run,
            apply=apply,
            fail=lambda exc: session.say("plots", error_message(exc)),
            is_current=lambda: session.state.hand is hand,
            label=label,
        )
    )
