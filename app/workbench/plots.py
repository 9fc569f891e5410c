"""Document 000's two analyses as panel plots, for any finger of any hand.

- Dynamic analysis: the finger moves from its open to its closed pose along ADAMS STEP profiles
  over 3 s (`app.core.dynamics.step`); `inverse_dynamics` gives each joint's motor torque vs time.
- Static analysis: |F| of the fingertip force that given motor torques produce, over two joints'
  operating ranges (`app.core.statics.fingertip_force_map`). For a hand whose metadata has a
  planar model (tri8: A ∈ [−30°, 0], B ∈ [30°, 60°], `[extra.planar_model]`) those ranges are used;
  otherwise the finger's first two actuated joints (flexion first) over their limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import plotly.graph_objects as go

from app.core.contact import flexion_joints
from app.core.defaults import GRAVITY
from app.core.dynamics import inverse_dynamics, step
from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.kinematics import finger_actuated
from app.core.statics import fingertip_force_map

DURATION_S = 3.0  # document 000: the motion takes 3 s
SAMPLES = 151
GRID = 31
LAYOUT = dict(margin=dict(l=50, r=10, t=56, b=40), height=300, template="plotly_white",
              legend=dict(orientation="h", y=-0.25), font=dict(size=11))


@dataclass(frozen=True)
class TorqueCurves:
    t: np.ndarray  # (T,) s
    joints: tuple[str, ...]  # the finger's actuated joints
    tau: np.ndarray  # (T, k) N·m
    limits: np.ndarray  # (k,) N·m, NaN unknown


@dataclass(frozen=True)
class ForceMap:
    finger: str
    joint_a: str
    joint_b: str
    a: np.ndarray  # (na,) rad
    b: np.ndarray  # (nb,) rad
    force: np.ndarray  # (na, nb) N, NaN where singular
    tau: np.ndarray  # (k,) N·m, the finger's actuated joints
    ranges_from: str  # where the angle ranges come from


def trajectory_torques(hand: HandModel, finger: str, q_open: np.ndarray, q_closed: np.ndarray,
                       gravity=GRAVITY) -> TorqueCurves:
    """Torques of `finger`'s joints along STEP(t, 0, q_open, 3 s, q_closed); other joints stay at q_closed."""
    cols = finger_actuated(hand, finger)
    if not cols:
        raise InvalidInputError(f"finger '{finger}' has no actuated joint", field="finger")
    t = np.linspace(0.0, DURATION_S, SAMPLES)
    Q = np.tile(np.asarray(q_closed, dtype=float), (SAMPLES, 1))
    V, A = np.zeros_like(Q), np.zeros_like(Q)
    for i in cols:
        Q[:, i], V[:, i], A[:, i] = step(t, 0.0, float(q_open[i]), DURATION_S, float(q_closed[i]))
    tau = inverse_dynamics(hand, Q, V, A, gravity)
    names = tuple(hand.actuated_names[i] for i in cols)
    return TorqueCurves(t, names, tau[:, cols], hand.torque_limits[cols])


def map_ranges(hand: HandModel, finger: str, q: np.ndarray) -> tuple[int, int, np.ndarray, np.ndarray, str]:
    """The two swept joints (actuated indices) and their angle grids (rad)."""
    planar = hand.metadata.get("extra", {}).get("planar_model")
    if planar and "A_joint" in planar:
        a_name, b_name = f"{finger}_{planar['A_joint']}", f"{finger}_{planar['B_joint']}"
        if a_name in hand.actuated_names and b_name in hand.actuated_names:
            ia, ib = hand.actuated_names.index(a_name), hand.actuated_names.index(b_name)
            (a0, a1), (b0, b1) = planar["A_operational"], planar["B_operational"]
            return ia, ib, np.linspace(a0, a1, GRID), np.linspace(b0, b1, GRID), "the document's operating ranges"
    flex = flexion_joints(hand, finger, q)
    swept = flex + [i for i in finger_actuated(hand, finger) if i not in flex]  # flexion first, then spread
    if len(swept) < 2:
        raise InvalidInputError(f"finger '{finger}' has fewer than two actuated joints to sweep", field="finger")
    ia, ib = swept[0], swept[1]
    grid = [np.linspace(hand.lower[i], hand.upper[i], GRID) for i in (ia, ib)]
    return ia, ib, grid[0], grid[1], "the joint limits"


def force_map(hand: HandModel, finger: str, tau: np.ndarray | tuple[float, ...] | None, q: np.ndarray) -> ForceMap:
    """|F| over the swept joints for motor torques `tau` (N·m, the finger's actuated joints; default their limits)."""
    cols = finger_actuated(hand, finger)
    if tau is None:
        limits = hand.torque_limits[cols]
        tau = np.where(np.isfinite(limits), limits, 0.1)
    tau = np.asarray(tau, dtype=float).reshape(-1)
    if tau.size != len(cols):
        names = ", ".join(hand.actuated_names[i] for i in cols)
        raise InvalidInputError(f"give {len(cols)} motor torques in mN·m ({names}), got {tau.size}", field="torques")
    ia, ib, a, b, source = map_ranges(hand, finger, q)
    actuated = hand.actuated_names
    force = fingertip_force_map(hand, finger, tau, {actuated[ia]: a, actuated[ib]: b}, q_base=q)
    return ForceMap(finger, actuated[ia], actuated[ib], a, b, force, tau, source)


def torque_figure(curves: TorqueCurves, finger: str) -> go.Figure:
    fig = go.Figure()
    for k, name in enumerate(curves.joints):
        fig.add_trace(go.Scatter(x=curves.t, y=curves.tau[:, k] * 1e3, mode="lines", name=name))
    fig.update_layout(title=f"τ, finger {finger}, open → closed ({DURATION_S:g} s STEP)",
                      xaxis_title="t (s)", yaxis_title="τ (mN·m)", **LAYOUT)
    return fig


def force_map_figure(fmap: ForceMap) -> go.Figure:
    tau = ", ".join(f"{t * 1e3:.3g}" for t in fmap.tau)
    fig = go.Figure(go.Heatmap(x=np.degrees(fmap.b), y=np.degrees(fmap.a), z=fmap.force, colorscale="Viridis",
                               colorbar=dict(title="|F| (N)")))
    fig.update_layout(title=f"|F| at the tip of {fmap.finger}<br><sub>τ = ({tau}) mN·m; {fmap.ranges_from}</sub>",
                      xaxis_title=f"{fmap.joint_b} (deg)", yaxis_title=f"{fmap.joint_a} (deg)", **LAYOUT)
    return fig


def utilisation_figure(names: tuple[str, ...], utilisation: np.ndarray) -> go.Figure:
    """Bars of |τ| / τ_max in %, red past 100 % (for the plan-on-demand result)."""
    u = np.asarray(utilisation, dtype=float) * 100.0
    colors = ["#888" if not math.isfinite(v) else ("#e02d2d" if v > 100.0 else "#2eb85c") for v in u]
    fig = go.Figure(go.Bar(x=list(names), y=np.nan_to_num(u), marker_color=colors))
    fig.add_hline(y=100.0, line_dash="dash", line_color="#e02d2d")
    fig.update_layout(title="|τ| / τ_max (on-demand plan)", yaxis_title="%", **LAYOUT)
    return fig
