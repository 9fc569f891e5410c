"""Document 000's two analyses (`app.core.analyses`) and the on-demand plan's motor loads as plotly figures.

The numbers come from the core (the REST API serves the same ones); this module only draws them:
- `torque_figure`: each joint's motor torque along the 3 s STEP motion from the open to the closed pose;
- `force_map_figure`: |F| of the fingertip force that given motor torques produce, as a heat map over
  the two swept joints (the document's operating ranges where the hand's metadata has them), or as a
  curve when it depends on one of them only;

Every figure: the title left-aligned above the plot, the plotly toolbar down the right edge (it covered
the titles), the legend below the x axis, axes with units; viser's own expand button (hover, bottom right)
opens a plot in a wide window.
- `utilisation_figure`: |τ| / τ_max per motor.
"""

from __future__ import annotations

import math

import numpy as np
import plotly.graph_objects as go

from app.core.analyses import ForceMap, StepTorques

LAYOUT = dict(
    margin=dict(l=56, r=12, t=64, b=96),  # the title above the plot, the legend below the x axis
    # no height: viser sizes a figure to its box (height = width x the element's aspect, `panel_plots`)
    template="plotly_white",
    legend=dict(orientation="h", x=0.0, y=-0.22, yanchor="top"),
    font=dict(size=11),
    modebar=dict(orientation="v"),  # the toolbar down the right edge: it never covers the title
)
TITLE = dict(x=0.0, xanchor="left", y=0.98, yanchor="top")  # left-aligned, clear of the toolbar
COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
FLAT = 1e-9  # relative spread of |F| along a joint below which the map does not depend on that joint


def torque_figure(curves: StepTorques) -> go.Figure:
    """One line per joint: τ (mN·m) vs t (s), and each motor's limit ±τ_max as dashed lines of its colour."""
    fig = go.Figure()
    for k, name in enumerate(curves.joints):
        color = COLORS[k % len(COLORS)]
        fig.add_trace(go.Scatter(x=curves.t, y=curves.tau[:, k] * 1e3, mode="lines", name=name, line_color=color))
        limit = float(curves.limits[k])
        if math.isfinite(limit):
            for sign in (1.0, -1.0):
                fig.add_trace(
                    go.Scatter(
                        x=[curves.t[0], curves.t[-1]],
                        y=[sign * limit * 1e3] * 2,
                        mode="lines",
                        line=dict(color=color, dash="dash", width=1),
                        name=f"{name} limit ±{limit:.3g} N·m",
                        legendgroup=name,
                        showlegend=sign > 0,
                    )
                )
    fig.update_layout(
        title=dict(text=f"τ, finger {curves.finger}, open → closed ({curves.t[-1]:g} s STEP)", **TITLE),
        xaxis_title="t (s)",
        yaxis_title="τ (mN·m)",
        **LAYOUT,
    )
    return fig


def flat_axis(force: np.ndarray) -> int | None:
    """The axis (0: rows, joint a; 1: columns, joint b) along which |F| does not change (within `FLAT` of its
    range, NaN ignored), or None: then |F| depends on both joints. A map over one value of a joint is flat
    along it."""
    f = np.asarray(force, dtype=float)
    scale = float(np.nanmax(np.abs(f))) if np.isfinite(f).any() else 0.0
    for axis in (0, 1):
        if f.shape[axis] == 1:
            return axis
        spread = np.nanmax(f, axis=axis) - np.nanmin(f, axis=axis) if np.isfinite(f).any() else np.zeros(1)
        if scale == 0.0 or np.all(np.nan_to_num(spread) <= FLAT * scale):
            return axis
    return None


def force_map_figure(fmap: ForceMap) -> go.Figure:
    """|F| (N) over the two swept joints (deg): a heat map, or a curve over the one joint it depends on."""
    tau = ", ".join(f"{t * 1e3:.3g}" for t in fmap.tau)
    title = dict(text=f"|F| at the tip of {fmap.finger}<br><sub>τ = ({tau}) mN·m; {fmap.ranges_from}</sub>", **TITLE)
    flat = flat_axis(fmap.force)
    if flat is not None:  # a 1-D dependence: a curve, not a heat map of stripes
        along, joint, other = (
            (fmap.b, fmap.joint_b, fmap.joint_a) if flat == 0 else (fmap.a, fmap.joint_a, fmap.joint_b)
        )
        force = fmap.force[0, :] if flat == 0 else fmap.force[:, 0]
        fig = go.Figure(go.Scatter(x=np.degrees(along), y=force, mode="lines+markers", name="|F|"))
        fig.update_layout(
            title=title,
            xaxis_title=f"{joint} (deg)",
            yaxis_title="|F| (N)",
            annotations=[
                dict(
                    text=f"independent of {other}",
                    x=1,
                    y=1.02,
                    xref="paper",
                    yref="paper",
                    xanchor="right",
                    showarrow=False,
                )
            ],
            **LAYOUT,
        )
        return fig
    fig = go.Figure(
        go.Heatmap(
            x=np.degrees(fmap.b),
            y=np.degrees(fmap.a),
            z=fmap.force,
            colorscale="Viridis",
            colorbar=dict(title="|F| (N)"),
        )
    )
    fig.update_layout(title=title, xaxis_title=f"{fmap.joint_b} (deg)", yaxis_title=f"{fmap.joint_a} (deg)", **LAYOUT)
    return fig


def utilisation_figure(names: tuple[str, ...], utilisation: np.ndarray) -> go.Figure:
    """Bars of |τ| / τ_max in %, red past 100 % (for the plan-on-demand result)."""
    u = np.asarray(utilisation, dtype=float) * 100.0
    colors = ["#888" if not math.isfinite(v) else ("#e02d2d" if v > 100.0 else "#2eb85c") for v in u]
    fig = go.Figure(go.Bar(x=list(names), y=np.nan_to_num(u), marker_color=colors))
    fig.add_hline(y=100.0, line_dash="dash", line_color="#e02d2d")
    fig.update_layout(title=dict(text="|τ| / τ_max (on-demand plan)", **TITLE), yaxis_title="%", **LAYOUT)
    return fig
