"""The Design tab's numbers and figures (issue 16, document 003's dimensional synthesis): the NSGA-II run
(`app.design`, the REST job's code), its front as a plotly scatter, the current hand's transmission angles along
the finger's motor range, its ejection map, and the phalanx forces of the current grasp with their isotropy.

Only for hands built on 003's linkage finger (`[[linkages]]` and `[extra.four_bar_003]` in hand.toml, what
`POST /design-optimizations` accepts). A picked design rebuilds the hand with `app.core.hand.redesign`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import plotly.graph_objects as go

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.linkage import document003 as doc
from app.core.linkage import statics
from app.core.linkage.finger import LinkageFinger, closure
from app.core.plan import GraspPlan
from app.design.evaluation import DesignCase
from app.design.nsga import DesignPoint, DesignResult, Settings
from app.workbench.plots import COLORS, LAYOUT, TITLE

LINKAGE_MARK = "four_bar_003"  # the hand.toml [extra] table of a hand built on 003's linkage finger
MAX_EVALUATIONS = 80_000  # population × generations per run (REST's default cap: twice 003's 200 × 200)
PHALANGES = ("proximal", "medial", "distal")
PATH_SAMPLES = 60  # per phase of the motor-range path (θ1, then θ2, then θ3)
FORCE_SHOWN_N = 5e-3  # N: the table's resolution (2 decimals)
MAP_SAMPLES = 37  # per joint of the ejection map over θ2 × θ3 (2.5° steps over 0–90°)


@dataclass(frozen=True)
class DesignInputs:
    """The Design tab's fields."""

    population: int = 40
    generations: int = 25
    seed: int = 1
    transmission_deg: tuple[float, float] = (40.0, 130.0)  # 003's band for μ1, μ2, degrees


@dataclass(frozen=True, eq=False)
class DesignRun:
    """A finished run, as the tab lists it."""

    base_id: str  # the hand the run was started for (designs rebuild this one)
    result: DesignResult
    number: int = 1  # the tab's run count: the rebuilt hands' ids say which run they come from

    @property
    def points(self) -> tuple[DesignPoint, ...]:
        """What the list offers: the front, or when nothing is feasible the nearest designs."""
        return self.result.pareto or self.result.nearest


def is_linkage_hand(hand: HandModel | None) -> bool:
    return hand is not None and bool(hand.transmission.linkages) and LINKAGE_MARK in hand.metadata.get("extra", {})


def base_of(hand: HandModel) -> str:
    """The library hand a designed hand was rebuilt from (itself if it was not)."""
    return str(hand.metadata.get("design_of", hand.id))


def settings_of(inputs: DesignInputs) -> tuple[Settings, DesignCase]:
    """pymoo's settings and 003's case for the fields; InvalidInputError naming a bad field."""
    evaluations = inputs.population * inputs.generations
    if evaluations > MAX_EVALUATIONS:
        raise InvalidInputError(
            f"population × generations = {evaluations:,} is past the cap of {MAX_EVALUATIONS:,}", field="population"
        )
    lo, hi = inputs.transmission_deg
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi <= 180.0):
        raise InvalidInputError(
            f"the transmission band must be 0 ≤ low < high ≤ 180°, got {lo:g}–{hi:g}°", field="transmission_deg"
        )
    settings = Settings(inputs.population, inputs.generations, seed=inputs.seed)  # checks the sizes
    return settings, DesignCase(transmission=(math.radians(lo), math.radians(hi)))


def variables(point: DesignPoint) -> dict[str, float]:
    """A point's design as `app.core.hand.redesign` takes it: a1 … c2 (m), and δ, ψ3 (rad) when free."""
    return dict(zip(doc.VARIABLES + doc.ANGLES, map(float, point.variables), strict=False))


def point_label(rank: int, p: DesignPoint, selected: bool) -> str:
    mark = "▶ " if selected else ""
    ok = "✓" if p.feasible else f"✗ violation {p.violation:.3g}"
    return f"{mark}#{rank} · Σf {-p.objectives[0]:.2f} N · F2 {p.objectives[1]:.3g} N² · {ok}"


def designed_id(run: DesignRun, index: int | None) -> str:
    """The id of the hand a point rebuilds: `<base>-run<r>-<n>` (the tab's r-th run, its design #n), or
    `<base>-run<r>-003` (003's design). Unique per run: a pick always loads its own hand."""
    tag = "003" if index is None else f"{index + 1}"
    return f"{run.base_id}-run{run.number}-{tag}"


def summary(run: DesignRun) -> str:
    r = run.result
    s = r.settings
    lo, hi = np.degrees(r.case.transmission)
    head = (
        f"**{len(r.pareto)} feasible non-dominated designs**"
        if r.feasible
        else f"✗ **no feasible design**: 003's constraint set (μ within {lo:g}°–{hi:g}°) is infeasible under this "
        f"model; the {len(r.nearest)} least-violating designs are listed"
    )
    d = r.document
    return (
        f"{head} · {s.population} × {s.generations}, seed {s.seed}, {r.evaluations:,} evaluations  \n"
        f"003's averaged design: Σf {-d.objectives[0]:.2f} N, F2 {d.objectives[1]:.3g} N², "
        f"{'feasible' if d.feasible else f'infeasible (violation {d.violation:.3g})'}"
    )


def front_figure(run: DesignRun, picked: int | None) -> go.Figure:
    """Σf against F2 of the listed designs (feasible ●, infeasible ✕), 003's design ★, the picked one ringed."""
    fig = go.Figure()
    pts = run.points
    feasible = [i for i, p in enumerate(pts) if p.feasible]
    infeasible = [i for i, p in enumerate(pts) if not p.feasible]
    for idx, name, marker in (
        (feasible, "feasible (front)", dict(color=COLORS[0], size=8, symbol="circle")),
        (infeasible, "infeasible (nearest)", dict(color=COLORS[3], size=9, symbol="x")),
    ):
        if idx:
            fig.add_trace(
                go.Scatter(
                    x=[-pts[i].objectives[0] for i in idx],
                    y=[pts[i].objectives[1] for i in idx],
                    text=[f"#{i + 1}" for i in idx],
                    mode="markers",
                    name=name,
                    marker=marker,
                    hovertemplate="%{text}: Σf %{x:.2f} N, F2 %{y:.3g} N²<extra></extra>",
                )
            )
    d = run.result.document
    fig.add_trace(
        go.Scatter(
            x=[-d.objectives[0]],
            y=[d.objectives[1]],
            mode="markers",
            name="003's averaged design",
            marker=dict(color=COLORS[2], size=14, symbol="star", line=dict(color="black", width=1)),
        )
    )
    if picked is not None and 0 <= picked < len(pts):
        p = pts[picked]
        fig.add_trace(
            go.Scatter(
                x=[-p.objectives[0]],
                y=[p.objectives[1]],
                mode="markers",
                name=f"picked #{picked + 1}",
                marker=dict(color="rgba(0,0,0,0)", size=18, symbol="circle", line=dict(color="black", width=2)),
            )
        )
    fig.update_layout(
        title=dict(text="Pareto front (003's F1, F2)", **TITLE),
        xaxis_title="Σf = −F1 (N)",
        yaxis_title="F2 = Σ(f̄ − f_i)² (N²)",
        **LAYOUT,
    )
    return fig


def motor_path(finger: LinkageFinger, theta1: float) -> np.ndarray:
    """Joint angles (3 × PATH_SAMPLES, 3) rad along the finger's motor range as 003's enveloping grasp runs
    it: θ1 from its lower stop to `theta1` (the proximal phalanx stops), then θ2, then θ3 to their upper stops."""
    lo, hi = np.asarray(finger.lower), np.asarray(finger.upper)
    s = np.linspace(0.0, 1.0, PATH_SAMPLES)[:, None]
    a = lo + s * (np.array([theta1, lo[1], lo[2]]) - lo)
    b = np.array([theta1, lo[1], lo[2]]) + s * np.array([0.0, hi[1] - lo[1], 0.0])
    c = np.array([theta1, hi[1], lo[2]]) + s * np.array([0.0, 0.0, hi[2] - lo[2]])
    return np.concatenate([a, b, c])


def transmission_figure(hand: HandModel, band: tuple[float, float] = tuple(doc.TRANSMISSION_BOUNDS)) -> go.Figure:  # type: ignore[assignment]
    """μ1, μ2 (deg) of the first linkage finger against its motor angle θa (deg) along `motor_path`, with the
    band (rad, default 003's 40°–130°) shaded; NaN where a loop cannot close."""
    drive = hand.transmission.linkages[0]
    f = drive.finger
    path = motor_path(f, float(f.upper[0]))
    state = closure(f, path)
    mu = np.degrees(statics.transmission_angles(f, path, state))
    x = np.degrees(state.motor)
    lo, hi = np.degrees(band)
    fig = go.Figure()
    fig.add_hrect(y0=lo, y1=hi, fillcolor="#2ca02c", opacity=0.10, line_width=0)
    for k, name in enumerate(("μ1 (o1o2p2p1)", "μ2 (o2o3p4p3)")):
        fig.add_trace(go.Scatter(x=x, y=mu[:, k], mode="lines", name=name, line_color=COLORS[k]))
    for y in (lo, hi):
        fig.add_trace(
            go.Scatter(
                x=[x[0], x[-1]],
                y=[y, y],
                mode="lines",
                line=dict(color="#2ca02c", dash="dash", width=1),
                name=f"003's band {lo:g}°–{hi:g}°",
                legendgroup="band",
                showlegend=bool(y == lo),
            )
        )
    fig.update_layout(
        title=dict(text=f"Transmission angles ({drive.motor})", **TITLE),
        xaxis_title="motor angle θa (deg): θ1, θ2, θ3 in turn",
        yaxis_title="μ (deg)",
        **LAYOUT,
    )
    return fig


def ejection_figure(hand: HandModel) -> go.Figure:
    """The smallest phalanx force (N) over θ2 × θ3 of the first linkage finger at 003's contact locations
    (k = 22.5 / 15 / 12 mm) and motor torque (1 N·m), with its springs; < 0 (red) is the ejection region."""
    f = hand.transmission.linkages[0].finger
    grid = statics.range_grid(f, MAP_SAMPLES)
    forces = statics.force_map(f, grid, doc.CONTACTS, doc.MOTOR_TORQUE)
    low = np.min(forces, axis=-1)  # (θ2, θ3)
    share = float(np.mean(statics.ejection_map(forces)))
    t2, t3 = np.degrees(grid[:, 0, 1]), np.degrees(grid[0, :, 2])
    span = float(np.nanmax(np.abs(low))) or 1.0
    fig = go.Figure(
        go.Heatmap(
            x=t2,
            y=t3,
            z=low.T,
            zmid=0.0,
            zmin=-span,
            zmax=span,
            colorscale="RdBu",
            colorbar=dict(title="N"),
            hovertemplate="θ2 %{x:.1f}°, θ3 %{y:.1f}°: min f %{z:.2f} N<extra></extra>",
        )
    )
    fig.update_layout(
        title=dict(text=f"Ejection map: min phalanx force, < 0 on {share:.0%}", **TITLE),
        xaxis_title="θ2 (deg); k = 22.5 / 15 / 12 mm, 1 N·m, springs",
        yaxis_title="θ3 (deg)",
        **LAYOUT,
    )
    return fig


def phalanx_forces(hand: HandModel, plan: GraspPlan | None) -> dict[str, np.ndarray]:
    """Per linkage finger, the normal force (N) on its proximal, medial and distal phalanx in `plan` (summed
    over that link's contacts; 0 where it does not touch). Empty without forces."""
    if plan is None or plan.forces is None:
        return {}
    by_link: dict[str, float] = {}
    for c, fc in zip(plan.contacts, plan.forces.f_contact, strict=True):
        link = c.link or ""
        by_link[link] = by_link.get(link, 0.0) + float(fc[2])  # contact frame: z along the normal
    out = {}
    for drive in hand.transmission.linkages:
        name = drive.joints[0].removesuffix("_theta1")
        out[name] = np.array([by_link.get(f"{name}_{p}", 0.0) for p in PHALANGES])
    return out


def forces_markdown(hand: HandModel, plan: GraspPlan | None) -> str:
    """The current grasp's phalanx forces and 003's isotropy index 1 − σ/f̄ per finger, as a table."""
    forces = phalanx_forces(hand, plan)
    if not any(np.any(np.abs(f) >= FORCE_SHOWN_N) for f in forces.values()):
        return "*Phalanx forces: no phalanx pushes on the object yet (close the hand on it, Hand tab).*"
    rows = []
    for name, f in forces.items():
        f = np.where(np.abs(f) < FORCE_SHOWN_N, 0.0, f)  # no "-0.00" for a phalanx that does not touch
        iso = f"{statics.isotropy_index(f):.3f}" if np.sum(f) > 0 else "–"
        rows.append(f"| {name} | {f[0]:.2f} | {f[1]:.2f} | {f[2]:.2f} | {np.sum(f):.2f} | {iso} |")
    head = "| finger | f1 (N) | f2 (N) | f3 (N) | Σ (N) | isotropy |\n|---|---:|---:|---:|---:|---:|"
    assert plan is not None and plan.q is not None  # a plan with forces has its configuration
    q = plan.q
    angles = ", ".join(
        f"{d.joints[0].removesuffix('_theta1')} {math.degrees(q[d.index[1]]):.1f}° / {math.degrees(q[d.index[2]]):.1f}°"
        for d in hand.transmission.linkages
    )
    status = (
        f"*the current plan ({plan.status}); isotropy 1 − σ/f̄ (003), 1 = equal forces; θ2 / θ3 (the ejection "
        f"map's axes): {angles}*"
    )
    return "**Phalanx forces of the current grasp**\n\n" + head + "\n" + "\n".join(rows) + "\n\n" + status


def design_markdown(hand: HandModel) -> str:
    """The hand's current four-bar design in one line (mm)."""
    f = hand.transmission.linkages[0].finger
    bars = [f.linkage1.crank, f.linkage1.coupler, f.linkage1.rocker, f.linkage2.crank, f.linkage2.coupler]
    bars.append(f.linkage2.rocker)
    mm = ", ".join(f"{float(np.asarray(v)) * 1e3:.2f}" for v in bars)
    rebuilt = f" (rebuilt from {base_of(hand)})" if base_of(hand) != hand.id else ""
    return f"**{hand.id}**{rebuilt}: a1, b1, c1, a2, b2, c2 = {mm} mm"
