"""The Design tab's Run, Cancel, pick and export (issue 16): document 003's NSGA-II (`app.design.nsga.optimise`,
the REST job's code) as a job on the session's design thread (`Session.design_worker`: a run never holds up the
tab's closing, quality, plots or simulations, nor viser's callback threads), its progress per generation; a
picked design rebuilds the tab's hand (`app.core.hand.redesign.redesigned`), kept by the tab's library
(`DesignedHands`) and then picked like any other hand."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

from app.core.errors import HandbenchError, InvalidInputError
from app.core.hand import HandModel
from app.core.hand.redesign import redesigned
from app.design.export import result_csv, result_json
from app.design.nsga import optimise
from app.workbench import design_study as study
from app.workbench.jobs import Job
from app.workbench.pipeline import error_message

if TYPE_CHECKING:
    from app.workbench.session import Session

KIND = "design"
SLOT = "design"  # the status block's progress slot of the design thread


def run_design(session: Session, hand: HandModel, _: Any) -> None:
    """Start an NSGA-II run for the tab's linkage hand (a newer Run replaces a running one)."""
    view = session.view
    if not study.is_linkage_hand(hand):
        view.show_design(None, None, f"{hand.id} has no four-bar linkages to optimise")
        return
    try:
        settings, case = study.settings_of(view.read_design_inputs())
    except HandbenchError as exc:
        view.show_design(session.design_run, None, exc.message)
        return
    base, gens = study.base_of(hand), settings.generations
    session.design_runs += 1
    number = session.design_runs

    def report(fraction: float) -> None:
        view.show_design_progress(fraction)
        view.show_progress(f"Optimising {base}'s linkages: generation {round(fraction * gens)} of {gens}", SLOT)

    def apply(run: study.DesignRun) -> None:
        session.design_run = run
        view.show_design_progress(None)
        view.show_design(run, None, "")

    def fail(exc: Exception) -> None:
        view.show_design_progress(None)
        view.show_design(session.design_run, None, _failure(exc))

    view.show_design(session.design_run, None, "")
    view.show_design_progress(0.0)
    session.design_worker.submit(
        Job(
            KIND,
            run=lambda: study.DesignRun(base, optimise(settings, case, progress=report), number),
            apply=apply,
            fail=fail,
            label=f"Optimising {base}'s linkages: {settings.population} × {gens}…",
        )
    )


def cancel_design(session: Session, hand: HandModel, _: Any) -> None:
    """Stop the run (within one generation); its result is dropped."""
    if KIND in session.design_worker.busy:
        session.design_worker.cancel(KIND)
        session.view.show_design_progress(None)
        session.view.show_design(session.design_run, None, "run cancelled")
    else:
        session.view.show_design(session.design_run, None, "no run to cancel")


def pick_design(session: Session, hand: HandModel, index: int | None) -> None:
    """Rebuild the run's hand with its design `index` (None: 003's averaged design) and show that hand."""
    view, run = session.view, session.design_run
    if run is None:
        view.show_design(None, None, "run the optimisation first")
        return
    if index is not None and not 0 <= index < len(run.points):
        view.show_design(run, None, f"design #{index + 1} unknown; valid: #1 … #{len(run.points)}")
        return
    point = run.result.document if index is None else run.points[index]
    hand_id = study.designed_id(run, index)

    def rebuild() -> HandModel:
        return redesigned(session.library.library.get_hand(run.base_id), study.variables(point), hand_id)

    def apply(designed: HandModel) -> None:
        session.library.add(designed)
        view.show_design(run, index, f"the hand is now {hand_id}: close it on the object (Hand tab) to grasp")
        view.select_hand(hand_id)
        session.request_update()

    session.design_worker.submit(
        Job(
            "pick_design",
            run=rebuild,
            apply=apply,
            fail=lambda exc: view.show_design(run, None, _failure(exc)),
            label=f"Rebuilding {run.base_id} as {hand_id}…",
        )
    )


def export_design(session: Session, hand: HandModel, fmt: str) -> None:
    """The run as JSON or CSV, written by `app.design.export` (what REST answers for the same run)."""
    run = session.design_run
    if run is None:
        session.view.show_design(None, None, "nothing to export: run the optimisation first")
        return
    name = f"{run.base_id}-design-s{run.result.settings.seed}"
    if fmt == "json":
        session.view.send_file(f"{name}.json", json.dumps(result_json(run.result), indent=1).encode())
    else:
        session.view.send_file(f"{name}.csv", result_csv(run.result).encode())


def _failure(exc: Exception) -> str:
    if isinstance(exc, InvalidInputError):
        return exc.message
    return error_message(exc)
