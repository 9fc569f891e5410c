"""The "Forces" tab: live re-planning or plan on demand (method, λ, gravity, extra wrench), arrow scale;
and the joint-torque utilisation bars |τ| / τ_max (red past 100 %), which the status block shows.

The bars are HTML rebuilt each pass (part of the status block's one message), not a plot: a plotly figure
costs far more to build than the live path can spend (`bench_update`). The on-demand plan adds a plotly
bar chart here.
"""

from __future__ import annotations

import html
import math
from functools import lru_cache

import numpy as np
import plotly.graph_objects as go
import viser

from app.core import defaults  # a tab's load case until a preset states one
from app.core.errors import InvalidInputError
from app.core.gfo import METHODS
from app.core.joint_loads import MATERIALS, Pin
from app.workbench.contract import PlanSettings
from app.workbench.guard import Guard

NEAR_LIMIT = 0.8
PIN_DIAMETER_MM, PIN_LENGTH_MM = 3.0, 8.0  # the pin check's default pin (assumed; 001 gives none: README)
SHEAR = {"double shear": 2, "single shear": 1}


def bar_color(u: float) -> str:
    if not math.isfinite(u):
        return "#9aa0a6"
    return "#e02d2d" if u > 1.0 else ("#f0b41e" if u > NEAR_LIMIT else "#2eb85c")


@lru_cache(maxsize=512)
def _row_head(name: str) -> str:
    """A row's start; `data-hb-joint` makes a click on it highlight the joint in the scene (the page's script,
    app/workbench/page.py)."""
    return (
        f'<div data-hb-joint="{html.escape(name, quote=True)}" title="click: highlight {html.escape(name)} in the'
        ' scene" style="display:flex;align-items:center;gap:4px;margin:1px 0;cursor:pointer">'
        '<span style="width:38%;overflow:hidden;text-overflow:ellipsis;white-space:nowrap">'
        f"{html.escape(name)}</span>"
        '<span style="flex:1;height:9px;background:#e8eaed;position:relative;border-radius:2px">'
    )


_BAR = '<span style="position:absolute;left:0;top:0;bottom:0;width:{:.1f}%;background:{};border-radius:2px"></span>'
_ROW_TAIL = (
    '<span style="position:absolute;left:66.7%;top:-2px;bottom:-2px;border-left:1px dashed #e02d2d"></span>'
    '</span><span style="width:22%;text-align:right;font-variant-numeric:tabular-nums">{}</span></div>'
)
_HEAD = (
    '<div class="hb-torques" style="font-size:0.8em">'
    '<div style="opacity:0.7">joint torques |τ| / τ_max (dashed: the limit, 100 %)</div>'
    '<div style="max-height:112px;overflow-y:auto;padding-right:4px">'
)
PASSIVE = "passive"  # the row of a joint no motor drives (it carries no motor torque)


def torque_bars_html(names, utilisation: np.ndarray, passive: frozenset[str] = frozenset(), note: str = "") -> str:
    """One row per joint: name, a bar of |τ| / τ_max (capped at 150 %, red past 100 %), the percentage (from
    1,000 % the multiple of the limit: an infeasible pose's least-squares torques read "4687× τmax", not a
    seven-digit percentage that pushes the row out of the panel);
    a joint in `passive` (no motor: springs or the linkage hold it) says so instead of "0 %"; a `note`
    ("no forces") replaces every bar."""
    rows = [_HEAD]
    for name, u in zip(names, np.asarray(utilisation, dtype=float).tolist(), strict=True):
        if name in passive or note:
            rows.append(_row(name, None, "", PASSIVE if name in passive else note))
            continue
        known = math.isfinite(u)
        rows.append(_row(name, round(u * 100) if known else None, bar_color(u)))
    rows.append("</div></div>")
    return "".join(rows)


@lru_cache(maxsize=4096)
def _row(name: str, percent: int | None, color: str, label: str = "") -> str:
    """One joint's row; the bar shows the percentage written beside it (None: the limit is unknown, or
    `label` says what the joint is instead)."""
    width = min(percent, 150) / 1.5 if percent is not None else 0.0
    if label or percent is None:
        text = label or "limit ?"
    else:
        text = f"{percent} %" if percent < 1000 else f"{percent / 100:.0f}× τmax"
    return _row_head(name) + (_BAR.format(width, color) if not label else "") + _ROW_TAIL.format(text)


class ForcesPanel:
    def __init__(self, gui: viser.GuiApi, guard: Guard, container: viser.GuiTabHandle):
        self._gui, self._guard, self._container = gui, guard, container
        self.live = gui.add_checkbox("Live", True, hint="re-plan the forces on every joint or object change")
        self.method = gui.add_dropdown("Method", METHODS, initial_value=defaults.METHOD)
        self.margin = gui.add_number(
            "Margin λ", defaults.MARGIN, step=0.05, hint="friction cones tightened to μ/λ (document 000: 1.2)"
        )
        self.gravity = gui.add_vector3("Gravity (m/s²)", defaults.GRAVITY, step=0.01)
        self.force = gui.add_vector3("Extra force (N)", (0.0, 0.0, 0.0), step=0.01)
        self.moment = gui.add_vector3("Extra moment (N·m)", (0.0, 0.0, 0.0), step=0.001)
        self.scale = gui.add_number("Arrows: N per cm (0 = auto)", 0.0, min=0.0, step=0.01)
        self.scale_note = gui.add_markdown("")
        self.plan = gui.add_button("Plan grasp forces", color="blue", hint="with quality (ε, payload)")
        gui.add_markdown(
            "Arrows: the force each contact applies to the object. Cones: half-angle atan(μ/λ) "
            "(μ and the mass: Object tab); green uses ≤ 90 % of the friction, amber 90–100 %, red slips, "
            "grey: forces not known yet."
        )
        with gui.add_folder("Pin check (document 001)"):
            self.pin_check = gui.add_checkbox("Check pins", True, hint="joint pins' shear and bearing vs [σ]")
            self.pin_diameter = gui.add_number("Pin diameter (mm)", PIN_DIAMETER_MM, min=0.1, step=0.1)
            self.pin_length = gui.add_number("Pin length (mm)", PIN_LENGTH_MM, min=0.1, step=0.1)
            self.pin_shear = gui.add_dropdown("Pin shear", tuple(SHEAR), initial_value="double shear")
            self.pin_material = gui.add_dropdown("Pin material", tuple(MATERIALS), initial_value="LY12")
            self.pins = gui.add_html("")
        self._chart: viser.GuiPlotlyHandle | None = None
        pin_inputs = (self.pin_check, self.pin_diameter, self.pin_length, self.pin_shear, self.pin_material)
        for handle in (self.live, self.method, self.margin, self.gravity, self.force, self.moment, self.scale):
            handle.on_update(guard.changed)
        for handle in pin_inputs:
            handle.on_update(guard.changed)
        self.plan.on_click(guard.action("plan"))

    def read(self) -> dict:
        with self._guard.lock:
            return dict(
                live=bool(self.live.value),
                method=self.method.value,
                margin=float(self.margin.value),
                gravity=tuple(float(v) for v in self.gravity.value),
                wrench=tuple(float(v) for v in (*self.force.value, *self.moment.value)),
                newtons_per_cm=float(self.scale.value),
            )

    def read_pin(self) -> Pin | None:
        """The pin every revolute joint is checked with (None: the check is off); InvalidInputError naming the
        field for a size out of range."""
        with self._guard.lock:
            if not self.pin_check.value:
                return None
            d, L = float(self.pin_diameter.value) * 1e-3, float(self.pin_length.value) * 1e-3
            shear, material = SHEAR[self.pin_shear.value], MATERIALS[self.pin_material.value]
        if not (math.isfinite(d) and math.isfinite(L)):
            raise InvalidInputError("pin diameter and length must be numbers (mm)", field="pin_diameter")
        return Pin(d, L, shear, material)

    def show_pins(self, content: str) -> None:
        with self._guard.lock:
            if self.pins.content != content:
                self.pins.content = content

    def set_load_case(self, margin: float, gravity: tuple[float, float, float]) -> None:
        """A preset's λ and gravity (m/s², world), not reported as a user edit."""
        with self._guard.muted():
            self.margin.value = float(margin)  # type: ignore[misc]  # viser's setter
            gx, gy, gz = (float(g) for g in gravity)
            self.gravity.value = (gx, gy, gz)  # type: ignore[misc]

    def set_settings(self, s: PlanSettings) -> None:
        """Every field at `s` (a scene opened), not reported as a user edit."""
        with self._guard.muted():
            self.live.value = bool(s.live)  # type: ignore[misc]  # viser's setters
            self.method.value = s.method  # type: ignore[misc]
            self.set_load_case(s.margin, s.gravity)
            fx, fy, fz, mx, my, mz = (float(w) for w in s.wrench)
            self.force.value = (fx, fy, fz)  # type: ignore[misc]
            self.moment.value = (mx, my, mz)  # type: ignore[misc]
            self.scale.value = float(s.newtons_per_cm)  # type: ignore[misc]

    def show_scale(self, newtons_per_cm: float | None, *, auto: bool, forces: bool = False) -> None:
        """The arrows' scale drawn now (None: no arrows; with `forces`, a plan whose forces are all below
        what can be drawn, under 1 µN)."""
        if newtons_per_cm is None:
            text = "arrows: no force to draw" if forces else ""
        else:
            text = f"arrows: {newtons_per_cm:.3g} N per cm{' (auto)' if auto else ''}"
        with self._guard.lock:
            if self.scale_note.content != text:
                self.scale_note.content = text

    def show_chart(self, figure: go.Figure) -> None:
        with self._guard.lock:
            if self._chart is None:
                with self._container:  # created on first use: viser sends plotly.js (~3.5 MB) with the first plot
                    self._chart = self._gui.add_plotly(figure, aspect=1.4)
            else:
                self._chart.figure = figure
