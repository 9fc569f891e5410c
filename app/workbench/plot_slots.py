"""A panel's plotly plots, one slot per figure key: created on first show inside the panel's tab, then updated
in place (viser re-sends only the figure) and hidden or shown, so a panel never stacks stale plots."""

from __future__ import annotations

import contextlib

import plotly.graph_objects as go
import viser

PLOT_ASPECT = 1.1  # height / width of a plot (viser's `aspect`), in the panel and in its expanded window


class PlotSlots:
    def __init__(self, gui: viser.GuiApi, container: viser.GuiTabHandle):
        self._gui, self._container = gui, container
        self._plots: dict[str, viser.GuiPlotlyHandle] = {}

    def show(self, key: str, figure: go.Figure, aspect: float = PLOT_ASPECT) -> None:
        """Draw `figure` in the slot `key` (the caller holds the panel's lock); `aspect` when the slot is made."""
        plot = self._plots.get(key)
        if plot is None:
            with self._container:
                self._plots[key] = self._gui.add_plotly(figure, aspect=aspect)
        else:
            plot.figure = figure
            plot.visible = True

    def reserve(self, keys: tuple[str, ...], aspects: dict[str, float] | None = None, *, here: bool = False) -> None:
        """Make the slots `keys` not made yet, hidden, in this order, at the end of the panel's tab as it is now
        (so a figure shown later keeps its place, e.g. between the panel's other rows). `here`: the caller is
        building the tab inside its `with` block (viser refuses a second one), so add where the GUI adds now."""
        for key in keys:
            if key not in self._plots:
                aspect = (aspects or {}).get(key, PLOT_ASPECT)
                with contextlib.nullcontext() if here else self._container:
                    self._plots[key] = self._gui.add_plotly(go.Figure(), aspect=aspect, visible=False)

    def hide(self, key: str) -> None:
        if key in self._plots:
            self._plots[key].visible = False

    def hide_all(self) -> None:
        for plot in self._plots.values():
            plot.visible = False
