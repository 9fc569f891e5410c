"""Document 004's two experiments on dhmn5, closed loop; `python -m tests.sim.experiments_004` prints their tables.

- Bottle, power grasp (33.4 g, F_q = G / f at f = 0.2; 004: 1.6366 N, ±0.2 N, F14 = 0), all five fingers.
- Pencil, precision grasp (4.33 g, thumb and index only; 004: F_q = 0.21217 N, ±0.03 N, F11 ≈ F21).
Each with document 004's CFFCA and with the PI baseline on the same setpoint, joints and speed limit.

The scenario (ours; 004 describes no fixture): the object starts at the preset's pose held by a soft holder (a weld,
`SimSettings.fixture_solref`) and without gravity while the hand closes through its phases; at `lift_at` the holder
lets go and gravity (along the preset's axis: −y, the object's axis, tangent to every contact) comes in over
`GRAVITY_RAMP` s — the lift. Steady metrics are taken over the last `WINDOW` s before the lift, on ΣF as the
controller reads it (pads above the noise floor). Held after the lift: the object moves < 2 mm relative to the palm
in the `AFTER_LIFT` s after it; the last table sweeps the setpoint (`SETPOINTS` × F_q) for the smallest that holds.
The physics (`SETTINGS`): 1 ms steps, the hand's weight carried by its servos, soft-finger pads (README).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from app.core.library import get_hand
from app.core.presets import grasp_preset
from app.sim.cffca import Cffca, CffcaParams, ForceController, GraspTask, PiForce, PiParams, preset_task
from app.sim.closed_loop import closed_loop_physics
from app.sim.control import ForceMetrics, force_metrics
from app.sim.drives import servo_drive
from app.sim.phases import CONTACT_FORCE
from app.sim.result import SimResult
from app.sim.run import simulate
from app.sim.sensors import SensorSettings
from app.sim.settings import SimSettings

DOC = {
    "bottle": {"F_q": 1.6366, "amplitude": 0.2, "mass": 0.0334},
    "pencil": {"F_q": 0.21217, "amplitude": 0.03, "mass": 0.00433},
}  # 004's printed numbers
DOC_BOTTLE_PHASE1_END_S = {"thumb": 2.8, "index": 2.8, "middle": 5.6, "ring": 2.8, "little": 2.8}  # 004's table
LIFT_AT = {"bottle": 6.0, "pencil": 3.0}  # s: the hand closes (holder on, no gravity) until then
AFTER_LIFT = 1.5  # s simulated after the lift
GRAVITY_RAMP = 0.2  # s
WINDOW = 1.0  # s before the lift: the steady window
SETTINGS = closed_loop_physics()  # 1 ms, servos carrying the fingers' weight, soft-finger pads (its docstring)


@dataclass(frozen=True, eq=False)
class GraspRun:
    """One experiment run and what it measured."""

    preset: str
    controller: str  # cffca | pi
    task: GraspTask
    result: SimResult
    lift_at: float  # s
    metrics: ForceMetrics  # ΣF (readings) against F_q, steady window before the lift
    site_force: dict[str, float]  # N, mean reading per pad over the steady window (pads above the floor)
    held: bool  # the object neither slipped nor dropped after the lift
    slip: float  # m, largest object motion relative to the palm after the lift


def controller_for(name: str, task: GraspTask, speed: float | None = None) -> ForceController:
    """The experiment's controller: "cffca" or "pi", default parameters (`speed` rad/s overrides both)."""
    if name == "cffca":
        return Cffca(task, params=CffcaParams() if speed is None else CffcaParams(speed=speed))
    if name == "pi":
        return PiForce(task, params=PiParams() if speed is None else PiParams(speed=speed))
    raise ValueError(f"controller {name!r} unknown; valid: cffca, pi")


def run(
    preset: str,
    controller: str = "cffca",
    *,
    lift_at: float | None = None,
    after: float = AFTER_LIFT,
    settings: SimSettings | None = None,
    sensors: SensorSettings | None = None,
    release_at: float | None = None,
    setpoint: float = 1.0,
    position: tuple[float, float, float] | None = None,
) -> GraspRun:
    """One of 004's experiments (preset "bottle" or "pencil") with `controller` ("cffca" or "pi"), regulating ΣF
    to `setpoint` × F_q (004: 1); `position` (m, hand frame) moves the object from the preset's place."""
    hand = get_hand("dhmn5")
    p = grasp_preset(hand, preset)
    p = p if position is None else replace(p, position=position)
    task = preset_task(p, release_at=release_at)
    task = replace(task, target=task.target * setpoint)
    lift = LIFT_AT[preset] if lift_at is None else lift_at
    q0 = p.q_open(hand)
    result = simulate(
        hand,
        p.grasp_object(),
        servo_drive(hand, q0),
        lift + after,
        settings=SETTINGS if settings is None else settings,
        q0=q0,
        gravity=p.gravity,
        controller=controller_for(controller, task),
        sensors=sensors,
        phases=task.phase_rules(),
        fixed_until=lift,
        gravity_ramp=(lift, lift + GRAVITY_RAMP),
        static_plan=False,
    )
    s = result.series
    assert s is not None and result.summary is not None
    readings = np.where(s.sensors > CONTACT_FORCE, s.sensors, 0.0)
    window = (lift - WINDOW, lift - s.t[1] + s.t[0])
    before = s.t < lift
    band = DOC[preset]["amplitude"]  # settle within 004's oscillation band
    metrics = force_metrics(s.t[before], readings[before].sum(axis=1), task.target, window, band)
    w = (s.t >= window[0]) & (s.t <= window[1])
    mean = readings[w].mean(axis=0)
    sites = {n: float(f) for n, f in zip(s.sensor_sites, mean, strict=True) if f > 0}
    return GraspRun(preset, controller, task, result, lift, metrics, sites, result.summary.held, result.summary.slip)


def site_of(hand_index: str) -> str:
    """004's F_ij name (e.g. "F14") -> the dhmn5 sensor site."""
    return str(get_hand("dhmn5").metadata["extra"]["sensor_index"][hand_index])


def _fmt(x: float | None, unit: str = "", digits: int = 3) -> str:
    return "—" if x is None else f"{x:.{digits}f}{unit}"


def _after(r: GraspRun) -> str:
    e = r.result.events
    assert e is not None
    if r.held:
        return f"held (moved {r.slip * 1e3:.1f} mm)"
    if e.drop_t is not None:
        return f"dropped at {e.drop_t - r.lift_at:.2f} s"
    return f"slipped {r.slip * 1e3:.1f} mm (2 mm at {(e.slip_t or r.lift_at) - r.lift_at:.2f} s)"


SETPOINTS = (1.0, 1.5, 2.0, 2.5, 3.0)  # × F_q: the sweep for the smallest setpoint that holds after the lift


def main() -> int:
    runs = [run(p, c) for p in ("bottle", "pencil") for c in ("cffca", "pi")]
    print("Document 004 on dhmn5, closed loop (holder until the lift, then gravity along −y)\n")
    print(
        "| experiment | controller | F_q (ours / 004) N | ΣF steady N | steady error N | amplitude N (004) "
        "| variance N² | settling s | overshoot N | after the lift |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        m, doc = r.metrics, DOC[r.preset]
        print(
            f"| {r.preset} | {r.controller} | {m.target:.4f} / {doc['F_q']} | {m.target + m.steady_error:.3f} | "
            f"{m.steady_error:+.3f} | {m.amplitude:.3f} (±{doc['amplitude']}) | {m.steady_std**2:.1e} | "
            f"{_fmt(m.settling_time, digits=2)} | {m.overshoot:.3f} | {_after(r)} |"
        )
    print("\nPhases (s):")
    for r in runs:
        assert r.result.events is not None
        phases = ", ".join(f"{e.phase} {e.t:.2f}" for e in r.result.events.phases)
        print(f"- {r.preset} / {r.controller}: {phases}")
    print("\nSteady pad readings (N, mean over the window before the lift):")
    for r in runs:
        pads = ", ".join(f"{k.removesuffix('_sensor')} {v:.3f}" for k, v in sorted(r.site_force.items()))
        print(f"- {r.preset} / {r.controller}: {pads}")
    for r in (x for x in runs if x.controller == "cffca"):
        s = r.result.series
        assert s is not None
        fingers = r.task.fingers
        cols = [[k for k, n in enumerate(s.sensor_sites) if n.startswith(f + "_")] for f in fingers]
        pads = np.where(s.sensors > CONTACT_FORCE, s.sensors, 0.0)
        print(f"\n{r.preset} / cffca: first pad touch per finger (s)")
        print("| finger | simulated | 004 (end of its phase 1) |")
        print("|---|---|---|")
        for f, c in zip(fingers, cols, strict=True):
            hit = np.nonzero(pads[:, c].max(axis=1) > 0)[0]
            doc = DOC_BOTTLE_PHASE1_END_S.get(f) if r.preset == "bottle" else None
            print(f"| {f} | {_fmt(float(s.t[hit[0]]) if hit.size else None, digits=2)} | {_fmt(doc, digits=1)} |")
        print(f"\n{r.preset} / cffca: ΣF and per-finger pad sums (N) against time, F_q = {r.task.target:.4f} N")
        print("| t (s) | ΣF | ΣF − F_q | " + " | ".join(fingers) + " |")
        print("|---|---|---|" + "---|" * len(fingers))
        step = 0.5 if r.preset == "bottle" else 0.25
        for t in np.arange(step, r.lift_at + r.result.duration - r.lift_at + 1e-9, step):
            k = min(int(np.searchsorted(s.t, t - 1e-9)), len(s.t) - 1)
            per = " | ".join(f"{pads[k, c].sum():.3f}" for c in cols)
            total = pads[k].sum()
            print(f"| {s.t[k]:.2f} | {total:.3f} | {total - r.task.target:+.3f} | {per} |")
    for r in runs:
        f14, f11, f21 = (r.site_force.get(site_of(k), 0.0) for k in ("F14", "F11", "F21"))
        if r.preset == "bottle":
            print(f"- bottle / {r.controller}: F14 = {f14:.3f} N (004: 0)")
        else:
            print(f"- pencil / {r.controller}: F11 = {f11:.3f} N, F21 = {f21:.3f} N (004: F11 ≈ F21)")
    print("\nHeld after the lift against the setpoint (× F_q; held: < 2 mm in the 1.5 s after the holder lets go)")
    print("| experiment | controller | " + " | ".join(f"{k:g} × F_q" for k in SETPOINTS) + " |")
    print("|---|---|" + "---|" * len(SETPOINTS))
    for preset in ("bottle", "pencil"):
        for controller in ("cffca", "pi"):
            cells = [_after(run(preset, controller, setpoint=k)) for k in SETPOINTS]
            print(f"| {preset} | {controller} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
