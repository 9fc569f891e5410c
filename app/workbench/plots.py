"""Document 000's two analyses (`app.core.analyses`) and the on-demand plan's motor loads as plotly figures.

The numbers come from the core (the REST API serves the same ones); this module only draws them:
- `torque_figure`: each joint's motor torque along the 3 s STEP motion from the open to the closed pose;
- `force_map_figure`: |F| of the fingertip force that given motor torques produce, as a heat map over
  the two swept joints (the document's operating ranges where the hand's metadata has them);
- `utilisation_figure`: |τ| / τ_max per motor.
"""

from __future__ import annotations

import math

import numpy as np
import plotly.graph_objects as go

from app.core.analyses import ForceMap, StepTorques

LAYOUT = dict(
    margin=dict(l=50, r=10, t=56, b=40),
    height=300,
    template="plotly_white",
    legend=dict(orientation="h", y=-0.25),
    font=dict(size=11),
)


def torque_figure(curves: StepTorques) -> go.Figure:
    """One line per joint: τ (mN·m) vs t (s)."""
    fig = go.Figure()
    for k, name in enumerate(curves.joints):
        fig.add_trace(go.Scatter(x=curves.t, y=curves.tau[:, k] * 1e3, mode="lines", name=name))
    fig.update_layout(
        title=f"τ, finger {curves.finger}, open → closed ({curves.t[-1]:g} s STEP)",
        xaxis_title="t (s)",
        yaxis_title="τ (mN·m)",
        **LAYOUT,
    )
    return fig


def force_map_figure(fmap: ForceMap) -> go.Figure:
    """A heat map of |F| (N) over the two swept joints (deg)."""
    tau = ", ".join(f"{t * 1e3:.3g}" for t in fmap.tau)
    fig = go.Figure(
        go.Heatmap(
            x=np.degrees(fmap.b),
            y=np.degrees(fmap.a),
            z=fmap.force,
            colorscale="Viridis",
            colorbar=dict(title="|F| (N)"),
        )
    )
    fig.update_layout(
        title=f"|F| at the tip of {fmap.finger}<br><sub>τ = ({tau}) mN·m; {fmap.ranges_from}</sub>",
        xaxis_title=f"{fmap.joint_b} (deg)",
        yaxis_title=f"{fmap.joint_a} (deg)",
        **LAYOUT,
    )
    return fig


def utilisation_figure(names: tuple[str, ...], utilisation: np.ndarray) -> go.Figure:
    """Bars of |τ| / τ_max in %, red past 100 % (for the plan-on-demand result)."""
    u = np.asarray(utilisation, dtype=float) * 100.0
    colors = ["#888" if not math.isfinite(v) else ("#e02d2d" if v > 100.0 else "#2eb85c") for v in u]
    fig = go.Figure(go.Bar(x=list(names), y=np.nan_to_num(u), marker_color=colors))
    fig.add_hline(y=100.0, line_dash="dash", line_color="#e02d2d")
    fig.update_layout(title="|τ| / τ_max (on-demand plan)", yaxis_title="%", **LAYOUT)
    return fig
