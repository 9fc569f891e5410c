"""Simulation benchmark (issue 14): quad4 closing on its 3 kg cylinder, and dhmn5 (20 DOF) on a 1,920-face mesh.

Rows, each the median of a few runs, in CPU time of the one thread doing the work (`time.thread_time`: on a shared
2-core box wall time mostly measures the neighbours):
- `simulate`: app.sim.run.simulate end to end — model build (MjSpec compile), 3 s at 2 ms with 100 Hz recording,
  events and summary; the static plan at the settled pose is left out (static_plan=False) and timed on its own row.
- `stepping + recording`: the loop alone (SimResult.loop_cpu_time).
- `bare mj_step`: the same compiled model and the same precomputed controls, `mj_step` in a Python loop and
  nothing else: the physics' own cost. The ratio of the loop to it is what our recording and bookkeeping add.
Targets (issue 14): quad4 3 s in <= 0.1 s (>= 30x real time), recording cheaper than the physics; dhmn5 on the
mesh >= 10x real time.
Closed loop (issue 17): dhmn5 closing on 004's bottle under the CFFCA at 100 Hz with its 20 pads (touch sensors,
sampled, averaged, noisy), 3 s, >= 10x real time; at 2 ms (the default) and at 1 ms (the experiments' step). Its
bare loop replays the run's recorded commands on the same model (pads and holder included).
Run: flock /tmp/bench.lock python -m tests.benchmarks.bench_sim
"""

from __future__ import annotations

import time

import mujoco
import numpy as np
import trimesh

from app.core.library import get_hand
from app.core.objects import mesh_object
from app.core.presets import grasp_preset
from app.sim.cffca import Cffca, preset_task
from app.sim.documents import document_drive, drive_close, preset_scene
from app.sim.drives import servo_drive
from app.sim.model import actuation_for, build_model
from app.sim.run import simulate
from app.sim.sensors import SensorSettings
from app.sim.settings import SimSettings
from tests.benchmarks.common import ms, print_table, ratio

DURATION = 3.0  # s simulated
REPEATS = 7


def _bare(hand, obj, drive, q0, gravity, settings):
    actuation, _ = actuation_for(hand, drive.servo, drive.kp, drive.kv, settings)
    sim = build_model(hand, obj, settings, actuation, gravity=np.asarray(gravity, dtype=float))
    steps = settings.steps(DURATION)
    controls = drive.controls(np.arange(steps) * settings.timestep)

    def run() -> None:
        data = mujoco.MjData(sim.model)
        data.qpos[sim.qpos_joint] = hand.q_joints(q0)
        for i in range(steps):
            data.ctrl[:] = controls[i]
            mujoco.mj_step(sim.model, data)

    return run


def case(label, hand, obj, drive, q0, gravity):
    """Rows of one case; the three runs alternate within each repeat, so machine load hits them alike."""
    settings = SimSettings()
    bare = _bare(hand, obj, drive, q0, gravity, settings)
    times: dict[str, list[float]] = {"full": [], "loop": [], "bare": [], "plan": []}

    def run(static_plan: bool) -> float:
        t0 = time.thread_time()
        r = simulate(hand, obj, drive, DURATION, settings=settings, q0=q0, gravity=gravity, static_plan=static_plan)
        assert r.status == "done", r.reason
        if not static_plan:
            times["loop"].append(r.loop_cpu_time)
        return time.thread_time() - t0

    run(False), bare()  # warm-up
    for _ in range(REPEATS):
        times["full"].append(run(False))
        t0 = time.thread_time()
        bare()
        times["bare"].append(time.thread_time() - t0)
        times["plan"].append(run(True))
    med = {k: float(np.median(v)) for k, v in times.items()}
    return [
        (f"{label}: {name}", ms(med[key]), f"{DURATION / med[key]:.0f}x", ratio(med[key], med["bare"]))
        for name, key in (
            ("simulate", "full"),
            ("stepping + recording", "loop"),
            ("bare mj_step", "bare"),
            ("simulate + static plan", "plan"),
        )
    ]


def closed_case(timestep: float):
    """Rows of the closed-loop case at `timestep`."""
    hand = get_hand("dhmn5")
    p = grasp_preset(hand, "bottle")
    task = preset_task(p)
    q0, obj = p.q_open(hand), p.grasp_object()
    settings = SimSettings(timestep=timestep)
    drive = servo_drive(hand, q0)

    def run():
        return simulate(
            hand,
            obj,
            drive,
            DURATION,
            settings=settings,
            q0=q0,
            gravity=p.gravity,
            controller=Cffca(task),
            phases=task.phase_rules(),
            fixed_until=DURATION,
            static_plan=False,
        )

    first = run()
    assert first.status == "done" and first.series is not None and first.series.sensor_sites, first.reason
    actuation, _ = actuation_for(hand, (True,) * hand.n_act, drive.kp, drive.kv, settings)
    sim = build_model(
        hand,
        obj,
        settings,
        actuation,
        gravity=np.asarray(p.gravity, dtype=float),
        sensors=SensorSettings(),
        fixture=True,
    )
    every, steps = settings.record_every(), settings.steps(DURATION)
    controls = np.repeat(first.series.ctrl, every, axis=0)[:steps]

    def bare() -> None:
        data = mujoco.MjData(sim.model)
        data.qpos[sim.qpos_joint] = hand.q_joints(q0)
        for i in range(steps):
            data.ctrl[:] = controls[i]
            mujoco.mj_step(sim.model, data)

    times: dict[str, list[float]] = {"full": [], "loop": [], "bare": []}
    for _ in range(REPEATS):
        t0 = time.thread_time()
        r = run()
        times["full"].append(time.thread_time() - t0)
        times["loop"].append(r.loop_cpu_time)
        t0 = time.thread_time()
        bare()
        times["bare"].append(time.thread_time() - t0)
    med = {k: float(np.median(v)) for k, v in times.items()}
    label = f"dhmn5 + bottle, CFFCA 100 Hz, 20 pads, {timestep * 1e3:g} ms"
    return [
        (f"{label}: {name}", ms(med[key]), f"{DURATION / med[key]:.0f}x", ratio(med[key], med["bare"]))
        for name, key in (("simulate", "full"), ("stepping + control", "loop"), ("bare mj_step", "bare"))
    ]


def main() -> int:
    quad4 = get_hand("quad4")
    p = grasp_preset(quad4, "cylinder3kg")
    rows = case(
        "quad4 + 3 kg cylinder (001 drive)",
        quad4,
        p.grasp_object(),
        document_drive(quad4, preset_scene(quad4, p)),
        p.q_open(quad4),
        p.gravity,
    )
    dhmn5 = get_hand("dhmn5")
    bottle = grasp_preset(dhmn5, "bottle")
    # a bottle-sized ellipsoid, 1,920 faces (a 500-section cylinder mesh would be 2,000, but coal's Convex refuses
    # its hull: "Too many neighbors" at the cap centres, so the core cannot load it)
    mesh = trimesh.creation.uv_sphere(radius=0.032, count=[22, 24])
    mesh.apply_scale([1.0, 1.0, 3.0])
    obj = mesh_object(mesh, mass=0.0334, mu=0.2, pose=bottle.grasp_object().T_world_object)
    faces = len(mesh.faces)
    rows += case(
        f"dhmn5 + {faces}-face mesh (servo close)",
        dhmn5,
        obj,
        drive_close(dhmn5, preset_scene(dhmn5, bottle)),
        bottle.q_open(dhmn5),
        (0.0, 0.0, -9.81),
    )
    rows += closed_case(0.002) + closed_case(0.001)
    print_table(
        ["case (3 s, 100 Hz recording; 2 ms unless stated)", "median ms", "x real time", "vs bare mj_step"],
        rows,
        title=f"simulation, median of {REPEATS} runs (CPU time of the running thread)",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
