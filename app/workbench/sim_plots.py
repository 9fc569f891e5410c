"""A finished simulation as plotly figures (the Simulate tab), in the Plots tab's layout (`plots.LAYOUT`: title
above, legend below, axes with units; viser's expand button opens a wide view):
- `force_figure`: the normal force each hand link (phalanx, palm) pushes the object with, against time, with
  a marker at each link's first touch;
- `displacement_figure`: how far the object moved from its start, and relative to the palm after the drive
  settled (what slip is judged on), with the slip threshold;
- `torque_figure`: each motor's torque against time with its ± limit dashed.
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from app.core.hand import HandModel
from app.sim.result import SimResult
from app.sim.settings import SimSettings
from app.workbench.plots import COLORS, LAYOUT, TITLE

FIGURES = ("forces", "displacement", "torques")  # the Simulate tab's plots, in panel order


def figures(hand: HandModel, result: SimResult, settings: SimSettings) -> dict[str, go.Figure]:
    """The tab's three figures of a run with a series."""
    return {
        "forces": force_figure(result),
        "displacement": displacement_figure(result, settings),
        "torques": torque_figure(hand, result, settings),
    }


def force_figure(result: SimResult) -> go.Figure:
    """Per-link normal force (N) vs t (s); links that never touch are left out; ◆ marks first touch."""
    s = result.series
    assert s is not None
    fig = go.Figure()
    touch = {f.link: f.t for f in result.events.first_touch} if result.events is not None else {}
    shown = [k for k, link in enumerate(s.links) if link in touch or s.link_normal_force[:, k].max() > 0]
    for n, k in enumerate(shown):
        link, color = s.links[k], COLORS[n % len(COLORS)]
        fig.add_trace(go.Scatter(x=s.t, y=s.link_normal_force[:, k], mode="lines", name=link, line_color=color))
        if link in touch:
            i = int(np.searchsorted(s.t, touch[link]))
            fig.add_trace(
                go.Scatter(
                    x=[touch[link]],
                    y=[s.link_normal_force[min(i, len(s.t) - 1), k]],
                    mode="markers",
                    marker=dict(symbol="diamond", size=9, color=color, line=dict(width=1, color="#222")),
                    name=f"{link} touches at {touch[link]:.2f} s",
                    legendgroup=link,
                    showlegend=False,
                    hovertemplate=f"{link} first touch<br>t = %{{x:.3f}} s<extra></extra>",
                )
            )
    fig.update_layout(
        title=dict(text="Normal force per link<br><sub>◆ first touch</sub>", **TITLE),
        xaxis_title="t (s)",
        yaxis_title="normal force (N)",
        **LAYOUT,
    )
    return fig


def displacement_figure(result: SimResult, settings: SimSettings) -> go.Figure:
    """|object position − its start| (mm) vs t (s), and the slip threshold after the drive settled."""
    s = result.series
    assert s is not None
    moved = np.linalg.norm(s.object_position - s.object_position[0], axis=1) * 1e3
    fig = go.Figure(go.Scatter(x=s.t, y=moved, mode="lines", name="from its start", line_color=COLORS[0]))
    if result.summary is not None:
        m = result.summary
        after = s.t >= m.slip_from
        if after.any():
            start = int(np.argmax(after))
            rel = np.linalg.norm(s.object_position[after] - s.object_position[start], axis=1) * 1e3
            fig.add_trace(
                go.Scatter(x=s.t[after], y=rel, mode="lines", name=f"since {m.slip_from:.2f} s", line_color=COLORS[1])
            )
            fig.add_trace(
                go.Scatter(
                    x=[m.slip_from, s.t[-1]],
                    y=[settings.slip_threshold * 1e3] * 2,
                    mode="lines",
                    line=dict(color="#e02d2d", dash="dash", width=1),
                    name=f"slip threshold {settings.slip_threshold * 1e3:g} mm",
                )
            )
    fig.update_layout(
        title=dict(text="Object displacement", **TITLE), xaxis_title="t (s)", yaxis_title="|Δp| (mm)", **LAYOUT
    )
    return fig


def torque_figure(hand: HandModel, result: SimResult, settings: SimSettings) -> go.Figure:
    """Each motor's torque (mN·m) vs t (s), its ± limit dashed (an unknown limit: the default the run used)."""
    s = result.series
    assert s is not None
    fig = go.Figure()
    limits = [x if np.isfinite(x) else settings.default_torque_limit for x in hand.torque_limits.tolist()]
    for k, name in enumerate(hand.actuated_names):
        color = COLORS[k % len(COLORS)]
        fig.add_trace(go.Scatter(x=s.t, y=s.tau[:, k] * 1e3, mode="lines", name=name, line_color=color))
        for sign in (1.0, -1.0):
            fig.add_trace(
                go.Scatter(
                    x=[s.t[0], s.t[-1]],
                    y=[sign * limits[k] * 1e3] * 2,
                    mode="lines",
                    line=dict(color=color, dash="dash", width=1),
                    name=f"{name} ±{limits[k] * 1e3:.3g}",
                    legendgroup=name,
                    showlegend=False,
                    hoverinfo="skip",
                )
            )
    fig.update_layout(
        title=dict(text="Motor torques<br><sub>dashed: ± each motor's limit</sub>", **TITLE),
        xaxis_title="t (s)",
        yaxis_title="τ (mN·m)",
        **LAYOUT,
    )
    return fig
