"""The "Design" tab (issue 16): document 003's NSGA-II synthesis of the tab's linkage hand, and its analysis.

Population, generations, seed and the transmission band; Run / Cancel (a job on the session's design thread,
a progress bar per generation); the Pareto front as a plotly scatter and as a ranked list of buttons (viser 1.1
sends no plotly click events to Python, so a point is picked by its button): pressing one rebuilds the tab's hand
with that design (`app.core.hand.redesign`), which is then drawn and analysed like any other hand; export of the
run as JSON / CSV (`app.design.export`, REST's writers). Below: the hand's four-bar design, its transmission
angles over the motor range, its ejection map and the current grasp's phalanx forces with their isotropy.

Hands without linkages show a short note instead.
"""

from __future__ import annotations

import math

import viser

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.memo import PerHand
from app.core.plan import GraspPlan
from app.design.nsga import MAX_GENERATIONS, MAX_POPULATION
from app.workbench import design_study as study
from app.workbench.guard import Guard
from app.workbench.plot_slots import PlotSlots

MAX_ROWS = 12  # designs listed at most (the front is sorted by total force)
# a linkage hand's transmission-angle and ejection figures (~0.1 s to make), once per hand for every tab
_analysis = PerHand(lambda hand: (study.transmission_figure(hand), study.ejection_figure(hand)))


class DesignPanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard, container: viser.GuiTabHandle):
        self._gui, self._guard = gui, guard
        d = study.DesignInputs()
        self.note = gui.add_markdown("")
        with gui.add_folder("NSGA-II (document 003)") as self.controls:
            self.population = gui.add_number("Population", d.population, min=2, max=MAX_POPULATION, step=1)
            self.generations = gui.add_number("Generations", d.generations, min=1, max=MAX_GENERATIONS, step=1)
            self.seed = gui.add_number("Seed", d.seed, min=0, max=2**31 - 1, step=1)
            self.band = gui.add_vector2(
                "μ band (deg)", d.transmission_deg, min=(0.0, 0.0), max=(180.0, 180.0), step=1.0,
                hint="transmission-angle bounds of both four-bars (003: 40°–130°, infeasible under this model)",
            )  # fmt: skip
            self.run = gui.add_button("Run optimisation", color="blue", icon=viser.Icon.PLAYER_PLAY)
            self.cancel = gui.add_button("Cancel", visible=False)
            self.progress = gui.add_progress_bar(0.0, visible=False)
        self.message = gui.add_markdown("")
        self.summary = gui.add_markdown("")
        self.rows = [gui.add_button(f"design {i + 1}", visible=False) for i in range(MAX_ROWS)]
        self.document = gui.add_button("003's averaged design", visible=False)
        self._plots = PlotSlots(gui, container)
        # the front below its list, the analysis below the hand's design line
        self._plots.reserve(("front",), here=True)
        with gui.add_folder("Export", expand_by_default=False) as self.exports:
            self.export_json = gui.add_button("Download front (JSON)", icon=viser.Icon.DOWNLOAD)
            self.export_csv = gui.add_button("Download front (CSV)", icon=viser.Icon.DOWNLOAD)
        self.exports.visible = False
        self.design = gui.add_markdown("")
        self.forces = gui.add_markdown("")
        self._plots.reserve(("transmission", "ejection"), here=True)
        self._labels = [""] * MAX_ROWS
        self._forces = ""
        self._shown: tuple[study.DesignRun | None, int | None] = (None, None)  # the run shown, the point picked
        self.run.on_click(guard.action("run_design"))
        self.cancel.on_click(guard.action("cancel_design"))
        for i, row in enumerate(self.rows):
            row.on_click(guard.action("pick_design", i))
        self.document.on_click(guard.action("pick_design", None))
        self.export_json.on_click(guard.action("export_design", "json"))
        self.export_csv.on_click(guard.action("export_design", "csv"))

    def read(self) -> study.DesignInputs:
        """The fields; InvalidInputError naming a bad one (the sizes are checked by `study.settings_of`)."""
        with self._guard.lock:
            values = (float(self.population.value), float(self.generations.value), float(self.seed.value))
            band = tuple(float(v) for v in self.band.value)
        for name, v in zip(("population", "generations", "seed"), values, strict=True):
            if not (math.isfinite(v) and v == int(v)):
                raise InvalidInputError(f"{name} must be a whole number, got {v:g}", field=name)
        return study.DesignInputs(int(values[0]), int(values[1]), int(values[2]), (band[0], band[1]))

    def show_hand(self, hand: HandModel) -> None:
        """A new hand: the tab for a linkage hand (its design, angles, ejection map; the run shown kept if it was
        for this hand or the one it was rebuilt from, with its message), or a note."""
        linkage = study.is_linkage_hand(hand)
        run, picked = self._shown
        keep = linkage and run is not None and run.base_id == study.base_of(hand)
        with self._guard.muted():
            self.controls.visible = linkage
            self.note.content = (
                ""
                if linkage
                else f"*{hand.id} has no four-bar linkages: the Design tab optimises and rebuilds hands built on "
                "document 003's linkage finger (hand.toml `[[linkages]]` and `[extra.four_bar_003]`, e.g. linkage3).*"
            )
            if not keep:
                self.message.content = ""
            self.design.content = study.design_markdown(hand) if linkage else ""
            self.forces.content = self._forces = ""
            if linkage:
                transmission, ejection = _analysis(hand)
                self._plots.show("transmission", transmission)
                self._plots.show("ejection", ejection)
            else:
                self._plots.hide_all()
        self.show_run(run, picked) if keep else self.show_run(None, None)

    def show_running(self, fraction: float | None) -> None:
        """The progress bar at `fraction` (0–1) while a run runs; None hides it."""
        with self._guard.lock:
            running = fraction is not None
            self.progress.visible = self.cancel.visible = self.run.disabled = running
            percent = round(100.0 * float(fraction)) if fraction is not None else 0
            if percent != self.progress.value:
                self.progress.value = percent  # type: ignore[misc]

    def show_message(self, message: str) -> None:
        with self._guard.lock:
            self.message.content = f"**{message}**" if message else ""

    def show_run(self, run: study.DesignRun | None, picked: int | None) -> None:
        """A finished run: its summary, the front (scatter and list, `picked` marked), the exports; None clears."""
        with self._guard.lock:
            self._shown = (run, picked)
            points = run.points[:MAX_ROWS] if run is not None else ()
            for i, button in enumerate(self.rows):
                label = study.point_label(i + 1, points[i], i == picked) if i < len(points) else ""
                if label != self._labels[i]:
                    self._labels[i] = label
                    if label:
                        button.label = label
                    button.visible = bool(label)
            self.document.visible = self.exports.visible = run is not None
            self.summary.content = study.summary(run) if run is not None else ""
            if run is None:
                self._plots.hide("front")
            else:
                self._plots.show("front", study.front_figure(run, picked))

    def show_forces(self, hand: HandModel, plan: GraspPlan | None) -> None:
        """The current grasp's phalanx forces and isotropy (sent only when the text changes)."""
        if not study.is_linkage_hand(hand):
            return
        text = study.forces_markdown(hand, plan)
        with self._guard.lock:
            if text != self._forces:
                self._forces = self.forces.content = text
