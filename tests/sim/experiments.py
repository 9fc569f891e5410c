"""The documents' experiments in simulation; `python -m tests.sim.experiments` prints their tables.

- 001: quad4 closes on its 3 kg cylinder with 001's STEP torques, both load cases of its presets; steady force
  per phalanx beside 001's 30 / 21 / 10 / 9.6 / 9.2 N and beside our SOCP at the settled pose; held or not.
- 002: tri9 envelops its cylinder proximal → medial → distal; first-touch times beside 002's ≈ 0.2 / 0.5 / 0.8 s.
- 000: tri8's middle finger moves along 000's 3 s STEP motion in free space (servos tracking it); the simulated
  motor torques beside our RNEA (app.core.dynamics) on the simulated trajectory and on the prescribed one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core.analyses import step_torques
from app.core.dynamics import inverse_dynamics
from app.core.hand import HandModel
from app.core.library import get_hand
from app.core.presets import grasp_preset
from app.sim.documents import document_drive, preset_scene
from app.sim.drives import Step, servo_drive
from app.sim.result import SimResult
from app.sim.run import simulate
from app.sim.settings import SimSettings

DOC_001_N = {
    "thumb_proximal": 30.0,
    "thumb_medial": 21.0,
    "index_proximal": 10.0,
    "middle_proximal": 9.6,
    "ring_proximal": 9.2,
}  # N, 001's steady contact forces per phalanx
DOC_002_TOUCH_S = {"proximal": 0.2, "medial": 0.5, "distal": 0.8}  # s, 002's Table 2 contact times
DOC_000_MNM = {0.5: 4.21, 1.0: -1.88, 1.5: -8.97, 2.0: 6.54, 2.5: 11.23}  # mN·m, 000's theoretical torque table
DURATION_001 = 6.0  # s: 001's slowest STEP (the finger MCP) ends at 5 s
DURATION_002 = 1.5  # s
DURATION_000 = 3.0  # s


def run_001(
    preset: str = "cylinder3kg",
    duration: float = DURATION_001,
    settings: SimSettings | None = None,
    gravity_from: float | None = None,
) -> SimResult:
    """001's STEP torques on quad4 from the preset's open pose; gravity from t = 0, or (`gravity_from` s) switched
    on over 0.5 s once the hand has closed, the grasp then judged from that time."""
    hand = get_hand("quad4")
    p = grasp_preset(hand, preset)
    drive = document_drive(hand, preset_scene(hand, p))
    ramp = None if gravity_from is None else (gravity_from, gravity_from + 0.5)
    return simulate(
        hand,
        p.grasp_object(),
        drive,
        duration,
        settings=settings,
        q0=p.q_open(hand),
        gravity=p.gravity,
        margin=p.margin,
        gravity_ramp=ramp,
        slip_from=gravity_from,
    )


def run_002(duration: float = DURATION_002, settings: SimSettings | None = None) -> SimResult:
    hand = get_hand("tri9")
    p = grasp_preset(hand, "cylinder_envelope")
    return simulate(
        hand,
        p.grasp_object(),
        document_drive(hand, preset_scene(hand, p)),
        duration,
        settings=settings,
        q0=p.q_open(hand),
        gravity=p.gravity,
        margin=p.margin,
    )


@dataclass(frozen=True, eq=False)
class TorqueAgreement:
    """000's STEP motion: simulated motor torques against RNEA."""

    joints: tuple[str, ...]
    t: np.ndarray  # (T,) s
    tau_sim: np.ndarray  # (T, k) N·m, the servos' torques
    tau_rnea_sim: np.ndarray  # (T, k) N·m, RNEA on the simulated q, dq, ddq (MuJoCo's qacc of each step)
    tau_rnea_ref: np.ndarray  # (T, k) N·m, RNEA on the prescribed STEP motion (app.core.analyses.step_torques)
    tracking: float  # rad, largest |q_sim - q_ref|


def step_motion_000(hand: HandModel | None = None, finger: str = "middle") -> tuple[np.ndarray, np.ndarray]:
    """(q_open, q_closed) of 000's motion: the planar model's A and B joints from one end of their operating
    ranges to the other (tri8: A −30° → 0, B 30° → 60°), the hand's other joints at neutral."""
    hand = hand or get_hand("tri8")
    planar = hand.metadata["extra"]["planar_model"]
    a, b = f"{finger}_{planar['A_joint']}", f"{finger}_{planar['B_joint']}"
    q_open = hand.q_from_names({a: planar["A_operational"][0], b: planar["B_operational"][0]})
    q_closed = hand.q_from_names({a: planar["A_operational"][1], b: planar["B_operational"][1]})
    return q_open, q_closed


def run_000(
    duration: float = DURATION_000, finger: str = "middle", kp: float = 200.0, integrator: str = "implicitfast"
) -> TorqueAgreement:
    """Servos (kp N·m/rad, kv = kp × 2 ms) track STEP(t, 0, q_open, duration, q_closed); no object, gravity −z."""
    hand = get_hand("tri8")
    q_open, q_closed = step_motion_000(hand, finger)
    targets = {
        n: Step(0.0, float(q_open[i]), duration, float(q_closed[i]))
        for i, n in enumerate(hand.actuated_names)
        if q_open[i] != q_closed[i]
    }
    drive = servo_drive(hand, targets, base=q_open, kp=kp, kv=kp * 0.002, label="000's STEP motion (servos)")
    dt = 0.002
    result = simulate(
        hand,
        None,
        drive,
        duration + 0.5,
        settings=SimSettings(timestep=dt, sample_rate=1.0 / dt, integrator=integrator),
        q0=q_open,
    )
    assert result.series is not None
    s = result.series
    cols = [hand.actuated_names.index(n) for n in targets]
    inside = (s.t > 2 * dt) & (s.t <= duration)
    Q = s.q
    rnea_sim = inverse_dynamics(hand, Q, s.dq, s.ddq)
    ref = step_torques(hand, finger, q_open, q_closed, duration=duration, samples=int(round(duration / dt)) + 1)
    ref_cols = [ref.joints.index(n) for n in targets]
    t_in = s.t[inside]
    rnea_ref = np.stack([np.interp(t_in, ref.t, ref.tau[:, k]) for k in ref_cols], axis=1)
    q_ref = np.stack([np.interp(t_in, ref.t, ref.q[:, k]) for k in ref_cols], axis=1)
    return TorqueAgreement(
        tuple(targets),
        t_in,
        s.tau[inside][:, cols],
        rnea_sim[inside][:, cols],
        rnea_ref,
        float(np.abs(Q[inside][:, cols] - q_ref).max()),
    )


# ---- the tables ---------------------------------------------------------------------------------------------


def table_001(result: SimResult, preset: str) -> str:
    """001's phalanx forces beside ours: the run's steady force per link and the SOCP's at the settled pose."""
    assert result.summary is not None and result.static_plan is not None
    s, sp = result.summary, result.static_plan
    links = sorted(set(DOC_001_N) | set(s.forces_per_link) | set(sp.forces_per_link), key=_link_order)
    rows = [
        f"001, quad4, {preset}: held = {s.held}, slip {s.slip * 1000:.2f} mm, "
        f"penetration {s.max_penetration * 1000:.3f} mm, coupling residual {s.coupling_residual:.4f} rad; "
        f"static plan at the settled pose: {sp.status}"
        + (f" ({sp.reason})" if sp.reason else "")
        + (f", max payload {sp.max_payload:.2f} kg" if sp.max_payload is not None else ""),
        "| phalanx | 001 (N) | simulated (N) | SOCP at the settled pose (N) |",
        "|---|---|---|---|",
    ]
    for link in links:
        doc = DOC_001_N.get(link)
        rows.append(
            f"| {link} | {'' if doc is None else f'{doc:g}'} | {s.forces_per_link.get(link, 0.0):.2f} | "
            f"{sp.forces_per_link.get(link, 0.0):.2f} |"
        )
    return "\n".join(rows)


def _link_order(link: str) -> tuple[int, str]:
    order = ("palm", "thumb", "index", "middle", "ring")
    return next((i for i, p in enumerate(order) if link.startswith(p)), len(order)), link


def table_002(result: SimResult) -> str:
    """002's first-touch times beside ours, and the force histories (normal force per phalanx, sampled)."""
    assert result.events is not None and result.series is not None
    rows = [
        "002, tri9, cylinder_envelope: first touch per phalanx",
        "| link | 002 (s) | simulated (s) |",
        "|---|---|---|",
    ]
    for touch in result.events.first_touch:
        kind = next((k for k in DOC_002_TOUCH_S if touch.link.endswith(k)), None)
        doc = f"≈ {DOC_002_TOUCH_S[kind]:g}" if kind else ""
        rows.append(f"| {touch.link} | {doc} | {touch.t:.2f} |")
    s = result.series
    links = [f"{f}_{p}" for f in ("thumb", "index") for p in ("proximal", "medial", "distal")] + ["palm"]
    cols = [s.links.index(link) for link in links]
    rows += [
        "",
        "normal force per phalanx (N) against time",
        "| t (s) | " + " | ".join(links) + " |",
        "|---" * (len(links) + 1) + "|",
    ]
    for t in (0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.1, 1.4):
        k = int(np.argmin(np.abs(s.t - t)))
        rows.append(f"| {t:g} | " + " | ".join(f"{s.link_normal_force[k, c]:.2f}" for c in cols) + " |")
    return "\n".join(rows)


def table_000(agreement: TorqueAgreement) -> str:
    rows = [
        f"000, tri8 middle finger, 3 s STEP motion in free space: tracking error {agreement.tracking:.2e} rad",
        "| t (s) | joint | 000 theory (mN·m) | simulated (mN·m) | RNEA, simulated motion (mN·m) | "
        "RNEA, prescribed motion (mN·m) |",
        "|---|---|---|---|---|---|",
    ]
    for t, doc in DOC_000_MNM.items():
        k = int(np.argmin(np.abs(agreement.t - t)))
        for j, name in enumerate(agreement.joints):
            rows.append(
                f"| {t:g} | {name} | {doc if j == 0 else ''} | {agreement.tau_sim[k, j] * 1e3:.3f} | "
                f"{agreement.tau_rnea_sim[k, j] * 1e3:.3f} | {agreement.tau_rnea_ref[k, j] * 1e3:.3f} |"
            )
    err = np.abs(agreement.tau_sim - agreement.tau_rnea_sim).max()
    rows.append(f"largest |simulated − RNEA on the simulated motion|: {err * 1e3:.4f} mN·m")
    return "\n".join(rows)


def main() -> None:
    print(table_001(run_001("cylinder3kg"), "preset cylinder3kg (palm up)"), end="\n\n")
    r = run_001("cylinder3kg_friction", duration=7.0, gravity_from=5.0)
    print(table_001(r, "preset cylinder3kg_friction (axis vertical), closed first, gravity on at 5-5.5 s"), end="")
    assert r.events is not None
    slip, drop = (f"{x:.2f} s" if x is not None else "never" for x in (r.events.slip_t, r.events.drop_t))
    print(f"\n(slipped {slip}, dropped {drop})", end="\n\n")
    print(table_002(run_002()), end="\n\n")
    print(table_000(run_000()))


if __name__ == "__main__":
    main()
