"""A finished simulation as plotly figures (the Simulate tab), in the Plots tab's layout (`plots.LAYOUT`: title
above, legend below, axes with units; viser's expand button opens a wide view):
- `force_figure`: the normal force each hand link (phalanx, palm) pushes the object with, against time, with
  a marker at each link's first touch;
- `displacement_figure`: how far the object moved from its start, and relative to the palm after the drive
  settled (what slip is judged on), with the slip threshold;
- `torque_figure`: each motor's torque against time with its ± limit dashed.
Closed-loop runs (issue 17, pads read) add, first:
- `total_figure`: ΣF of the pads as the controller sums them (readings above the noise floor) against F_q, with
  the document's ± band where it prints one (004: ±0.2 N bottle, ±0.03 N pencil), 004's completion zone
  0 < ΔF < 0.1 F_q, the phases as background bands and the lift;
- `phase_figure`: the phase timeline, one bar per phase from its entry to the next one's;
- `pad_figure`: each pad's reading against time (pads that read above the noise floor).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import plotly.graph_objects as go

from app.core.hand import HandModel
from app.sim.phases import CONTACT_FORCE, PHASES
from app.sim.result import SimResult
from app.sim.settings import SimSettings
from app.workbench.pad_readings import site_labels
from app.workbench.plots import COLORS, LAYOUT, TITLE

if TYPE_CHECKING:
    from app.workbench.simulation import Setpoint

FIGURES = ("total", "phases", "pads", "forces", "displacement", "torques")  # the Simulate tab's plots, in order
ASPECT = {"phases": 0.55}  # height / width of a plot that is not the default's (a timeline is flat)
LOW_LEGEND = dict(orientation="h", x=0.0, y=-0.36, yanchor="top")  # clear of the x title when entries wrap
PHASE_COLORS = dict(zip(PHASES, ("#adb5bd", "#4dabf7", "#fcc419", "#51cf66", "#b197fc"), strict=True))


def figures(
    hand: HandModel,
    result: SimResult,
    settings: SimSettings,
    target: Setpoint | None = None,
    lift_at: float | None = None,
) -> dict[str, go.Figure]:
    """The tab's figures of a run with a series: the closed-loop ones with a setpoint `target`, then the three."""
    out: dict[str, go.Figure] = {}
    s = result.series
    if target is not None and s is not None and s.sensor_sites:
        out["total"] = total_figure(result, target, lift_at)
        out["phases"] = phase_figure(result, lift_at)
        out["pads"] = pad_figure(hand, result)
    out["forces"] = force_figure(result)
    out["displacement"] = displacement_figure(result, settings)
    out["torques"] = torque_figure(hand, result, settings)
    return out


def pad_sum(readings: np.ndarray) -> np.ndarray:
    """(T,) N: ΣF as the controllers sum it — the readings above the noise floor (app.sim.phases.CONTACT_FORCE)."""
    return np.where(readings > CONTACT_FORCE, readings, 0.0).sum(axis=1)


def phase_spans(result: SimResult) -> list[tuple[str, float, float]]:
    """(phase, start s, end s) of each phase entered, the last one to the run's end."""
    s, e = result.series, result.events
    if s is None or e is None or not e.phases:
        return []
    end = float(s.t[-1])
    starts = [p.t for p in e.phases]
    return [(p.phase, p.t, starts[k + 1] if k + 1 < len(starts) else end) for k, p in enumerate(e.phases)]


def _lift_line(fig: go.Figure, lift_at: float | None) -> None:
    if lift_at is not None:
        fig.add_vline(x=lift_at, line=dict(color="#444", dash="dot", width=1))
        fig.add_annotation(x=lift_at, y=1.0, yref="paper", text="lift", showarrow=False, yanchor="bottom")


def total_figure(result: SimResult, target: Setpoint, lift_at: float | None = None) -> go.Figure:
    """ΣF (N) vs t (s) against F_q: the document's ± band, 004's completion zone, phase bands, the lift."""
    s = result.series
    assert s is not None
    fig = go.Figure()
    for phase, t0, t1 in phase_spans(result):
        fig.add_vrect(x0=t0, x1=t1, fillcolor=PHASE_COLORS[phase], opacity=0.18, line_width=0, layer="below")
    t_span = [float(s.t[0]), float(s.t[-1])]
    fq = target.target
    fig.add_trace(
        go.Scatter(
            x=t_span + t_span[::-1],
            y=[fq, fq, 1.1 * fq, 1.1 * fq],
            fill="toself",
            mode="lines",
            fillcolor="rgba(81,207,102,0.25)",
            line=dict(width=0),
            name="004's completion 0 < ΔF < 0.1 F_q",
            hoverinfo="skip",
        )
    )
    if target.band is not None:
        for sign in (1.0, -1.0):
            fig.add_trace(
                go.Scatter(
                    x=t_span,
                    y=[fq + sign * target.band] * 2,
                    mode="lines",
                    line=dict(color="#e8590c", dash="dot", width=1),
                    name=f"F_q ± {target.band:g} N (document's band)",
                    legendgroup="band",
                    showlegend=sign > 0,
                    hoverinfo="skip",
                )
            )
    fig.add_trace(
        go.Scatter(x=t_span, y=[fq, fq], mode="lines", line=dict(color="#e02d2d", dash="dash"), name=f"F_q {fq:.4g} N")
    )
    fig.add_trace(go.Scatter(x=s.t, y=pad_sum(s.sensors), mode="lines", name="ΣF (pads)", line_color=COLORS[0]))
    _lift_line(fig, lift_at)
    fig.update_layout(
        title=dict(text="Total pad force against F_q<br><sub>background: the phases (timeline below)</sub>", **TITLE),
        xaxis_title="t (s)",
        yaxis_title="ΣF (N)",
        **{**LAYOUT, "legend": LOW_LEGEND},
    )
    return fig


def phase_figure(result: SimResult, lift_at: float | None = None) -> go.Figure:
    """The phases as a timeline: one horizontal bar per phase entered, from its entry to the next (s)."""
    fig = go.Figure()
    spans = phase_spans(result)
    for phase, t0, t1 in spans:
        fig.add_trace(
            go.Bar(
                x=[t1 - t0],
                base=[t0],
                y=[phase],
                orientation="h",
                marker_color=PHASE_COLORS[phase],
                name=f"{phase} from {t0:.2f} s",
                hovertemplate=f"{phase}: {t0:.2f} – {t1:.2f} s<extra></extra>",
                text=[f"{t0:.2f} s"],
                textposition="inside",
                insidetextanchor="start",
            )
        )
    _lift_line(fig, lift_at)
    s = result.series
    end = float(s.t[-1]) if s is not None else 1.0
    layout = {**LAYOUT, "margin": dict(l=72, r=12, t=48, b=40)}
    fig.update_layout(
        title=dict(text="Grasp phases" + ("" if spans else " — none logged"), **TITLE),
        xaxis=dict(title="t (s)", range=[0.0, end]),
        yaxis=dict(categoryorder="array", categoryarray=list(PHASES)[::-1]),
        showlegend=False,
        bargap=0.25,
        **layout,
    )
    return fig


def pad_figure(hand: HandModel, result: SimResult) -> go.Figure:
    """Each pad's reading (N) vs t (s), the pads that read above the noise floor."""
    s = result.series
    assert s is not None
    fig = go.Figure()
    labels = site_labels(hand, s.sensor_sites)
    read = [k for k in range(len(s.sensor_sites)) if s.sensors[:, k].max(initial=0.0) > CONTACT_FORCE]
    for n, k in enumerate(read):
        fig.add_trace(
            go.Scatter(x=s.t, y=s.sensors[:, k], mode="lines", name=labels[k], line_color=COLORS[n % len(COLORS)])
        )
    title = "Pad readings" + ("" if read else " — no pad read above the noise floor")
    fig.update_layout(
        title=dict(text=f"{title}<br><sub>as the controller reads them (sampled, delayed, noisy)</sub>", **TITLE),
        xaxis_title="t (s)",
        yaxis_title="reading (N)",
        **{**LAYOUT, "legend": LOW_LEGEND},
    )
    return fig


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
    """Each motor's torque (mN·m) vs t (s), its ± limit dashed (an unknown limit: the default the run used). A
    linkage finger's motor torque is its θ1 coordinate's column, named as the motor; θ2, θ3 carry none (no trace)."""
    s = result.series
    assert s is not None
    fig = go.Figure()
    limits = [x if np.isfinite(x) else settings.default_torque_limit for x in hand.torque_limits.tolist()]
    names = list(hand.actuated_names)
    for d in hand.transmission.linkages:
        names[d.index[0]] = d.motor
    passive = set(hand.transmission.passive)
    for k, name in enumerate(names):
        if k in passive:
            continue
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
