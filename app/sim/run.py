"""simulate: step a SimModel under a Drive and record a SimResult.

The loop is MuJoCo's `mj_step`; between steps we only write the precomputed controls. Every
`SimSettings.record_every()` steps one sample is recorded with array slicing (no per-contact Python calls).
A sample pairs the state *before* a step (t, q, dq, copied then) with what that step computed from it (motor
torques, accelerations, contacts and their forces), so forces and poses belong to the same instant.
the contact forces of elliptic cones are `efc_force[efc_address : efc_address + 3]` (normal, then tangents), as
`mj_contactForce` reads them. Every `CHECK_EVERY` steps the run checks its `Budget` (`app.core.budget`),
reports progress and looks for divergence (NaN, a speed beyond `SimSettings.explosion_speed`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
import numpy.typing as npt

from app.core import defaults
from app.core.budget import checkpoint
from app.core.dynamics import step
from app.core.errors import InvalidInputError, WorkCancelledError
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.plan import GraspRequest, plan_grasp
from app.core.rotations import matrices_from_wxyz
from app.sim.control import ControlContext, Controller, Observation, check_controller, clip_command
from app.sim.drives import Drive
from app.sim.linkages import motor_inputs, set_loops
from app.sim.model import SimModel, actuation_for, build_model
from app.sim.phases import PhaseRules, PhaseTracker
from app.sim.result import ContactTable, Events, FirstTouch, SimResult, SimSeries, StaticComparison, Summary
from app.sim.sensors import SensorBank, SensorSettings
from app.sim.settings import SimSettings

CHECK_EVERY = 50  # steps between budget checks, progress reports and divergence checks
STEADY_FRACTION = 0.1  # the steady state averages the last 10 % of the samples
TOUCH_FORCE = 1e-3  # N: a link whose summed normal force first exceeds this has touched
CLOSED_LOOP_DT = 0.001  # s: closed-loop runs with a longer step carry a warning (README "Closed-loop control")

Progress = Callable[[float], None]


@dataclass
class _Recorder:
    sim: SimModel
    t: list[float] = field(default_factory=list)
    qpos: list[np.ndarray] = field(default_factory=list)
    qvel: list[np.ndarray] = field(default_factory=list)
    qacc: list[np.ndarray] = field(default_factory=list)
    tau: list[np.ndarray] = field(default_factory=list)
    obj: list[np.ndarray] = field(default_factory=list)
    contacts: list[tuple[np.ndarray, ...]] = field(default_factory=list)
    bank: SensorBank | None = None
    readings: list[np.ndarray] = field(default_factory=list)
    pads: list[np.ndarray] = field(default_factory=list)
    ctrl: list[np.ndarray] = field(default_factory=list)

    def before(self, data: mujoco.MjData) -> tuple[float, np.ndarray, np.ndarray]:
        """The state a step starts from (time, qpos, qvel), copied."""
        return float(data.time), data.qpos.copy(), data.qvel.copy()

    def record(self, data: mujoco.MjData, state: tuple[float, np.ndarray, np.ndarray]) -> None:
        """One sample: `state` (from `before`) and what the step from it computed (forces, qacc, contacts)."""
        sim = self.sim
        t, qpos, qvel = state
        self.t.append(t)
        self.qpos.append(qpos[sim.qpos_joint])
        self.qvel.append(qvel[sim.dof_joint])
        self.qacc.append(data.qacc[sim.dof_joint].copy())
        self.tau.append(data.actuator_force.copy())
        self.ctrl.append(data.ctrl.copy())
        if self.bank is not None:
            self.readings.append(self.bank.read(t).copy())
            self.pads.append(data.sensordata[sim.sensor_adr])
        if sim.object_qpos >= 0:
            self.obj.append(qpos[sim.object_qpos : sim.object_qpos + 7])
        n = data.ncon
        if not n:
            return
        con = data.contact
        adr = con.efc_address[:n]
        geom = con.geom[:n]
        lk1, lk2 = sim.geom_link_index[geom[:, 0]], sim.geom_link_index[geom[:, 1]]
        active = (adr >= 0) & ((lk1 < 0) ^ (lk2 < 0))  # hand-object pairs the solver used
        if not active.any():
            return
        obj_first = lk1[active] < 0
        self.contacts.append(
            (
                np.full(int(active.sum()), len(self.t) - 1),
                np.where(obj_first, lk2[active], lk1[active]),
                np.where(obj_first, -1.0, 1.0),  # MuJoCo's normal points from geom1 to geom2
                con.frame[:n][active],
                con.pos[:n][active],
                data.efc_force[adr[active][:, None] + np.arange(3)],  # (k, 3): normal, tangent 1, tangent 2
                con.dist[:n][active],
            )
        )

    def series(self) -> SimSeries:
        sim, hand = self.sim, self.sim.hand
        q_joints = np.array(self.qpos).reshape(-1, hand.n_joints)
        dq_joints = np.array(self.qvel).reshape(-1, hand.n_joints)
        ddq_joints = np.array(self.qacc).reshape(-1, hand.n_joints)
        obj = np.array(self.obj).reshape(-1, 7) if self.obj else np.zeros((len(self.t), 7))
        T, n_links = len(self.t), len(sim.links)
        if self.contacts:
            sample, link, sign, frame, pos, f, dist = (np.concatenate(p) for p in zip(*self.contacts, strict=True))
        else:
            sample, link, sign, dist = np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros(0)
            frame, pos, f = np.zeros((0, 9)), np.zeros((0, 3)), np.zeros((0, 3))
        frame = frame.reshape(-1, 3, 3)
        normal = frame[:, 0, :] * sign[:, None]
        f_world = np.einsum("ki,kij->kj", f, frame) * sign[:, None]
        cell = sample * n_links + link

        def per_link(w: np.ndarray) -> np.ndarray:
            return np.bincount(cell, weights=w, minlength=T * n_links).reshape(T, n_links)

        finger_of = {link: f for link, f in zip(sim.geom_link, sim.geom_finger, strict=True) if link is not None}
        return SimSeries(
            t=np.array(self.t),
            q=q_joints[:, sim.act_joint],
            dq=dq_joints[:, sim.act_joint],
            ddq=ddq_joints[:, sim.act_joint],
            q_joints=q_joints,
            tau=np.array(self.tau).reshape(-1, hand.n_act),
            object_position=obj[:, :3],
            object_wxyz=obj[:, 3:],
            links=sim.links,
            fingers=tuple(finger_of.get(link) for link in sim.links),
            link_normal_force=per_link(f[:, 0]),
            link_force_world=np.stack([per_link(f_world[:, k]) for k in range(3)], axis=2),
            contacts=ContactTable(sample, link, pos, normal, f[:, 0], np.hypot(f[:, 1], f[:, 2]), -dist, f_world),
            sensor_sites=sim.sensor_sites,
            sensors=np.array(self.readings).reshape(T, len(sim.sensor_sites)),
            sensor_force=np.array(self.pads).reshape(T, len(sim.sensor_sites)),
            ctrl=np.array(self.ctrl).reshape(T, hand.n_act),
        )


def simulate(
    hand: HandModel,
    obj: GraspObject | None,
    drive: Drive,
    duration: float,
    *,
    settings: SimSettings | None = None,
    q0: npt.ArrayLike | None = None,
    T_world_hand: np.ndarray | None = None,
    gravity: npt.ArrayLike = defaults.GRAVITY,
    object_wrench: npt.ArrayLike | None = None,
    margin: float = defaults.MARGIN,
    static_plan: bool = True,
    slip_from: float | None = None,
    gravity_ramp: tuple[float, float] | None = None,
    progress: Progress | None = None,
    controller: Controller | None = None,
    sensors: SensorSettings | None = None,
    phases: PhaseRules | None = None,
    fixed_until: float | None = None,
) -> SimResult:
    """Run `duration` s from the actuated pose `q0` (default neutral), object at rest at its pose.

    `object_wrench`: (6,) N, N·m applied to the object at its centre of mass, world frame (beside gravity).
    `slip_from`: s, from when the object must not move relative to the palm (default the drive's settle time).
    `gravity_ramp`: (t0, t1) s, gravity (hand and object) switched on by STEP(t, t0, 0, t1, 1) instead of at t = 0.
    Open loop: the actuators follow `drive`. Closed loop (`controller`, app.sim.control): every actuator is of the
    controller's mode (servo or torque motor, with the drive's servo gains) and gets the controller's commands at
    its rate; `phases` (app.sim.phases) then follows the grasp phases from the readings and logs them.
    The hand's sensor sites become pads read with `sensors` (default `SensorSettings()`), in `series.sensors`.
    `fixed_until`: s, the object is held near its pose by a soft weld (a holder, `SimSettings.fixture_solref`)
    until then, then let go — a lift; the grasp is judged from then on unless `slip_from` says otherwise (a closed
    loop without either is judged from its holding phase, or over the whole run if it never holds). Gravity still
    acts while it holds (the soft weld sags by about g τ², 4 mm at 20 ms): pair it with `gravity_ramp` starting at
    `fixed_until` for a lift without sag (REST `lift_at` does).
    Raises WorkCancelledError when the calling thread's budget runs out or is cancelled."""
    settings = settings or SimSettings()
    steps = _check_run(hand, duration, settings)
    sensing = sensors or SensorSettings()
    sensing.check(settings.timestep)
    every_control = check_controller(controller, hand, settings.timestep) if controller is not None else 0
    servo = drive.servo if controller is None else (controller.mode == "servo",) * hand.n_act
    actuation, notes = actuation_for(hand, servo, drive.kp, drive.kv, settings)
    g = np.asarray(gravity, dtype=float).reshape(3)
    if fixed_until is not None and not (math.isfinite(fixed_until) and fixed_until >= 0):
        raise InvalidInputError(f"fixed_until must be >= 0 s, got {fixed_until}", field="fixed_until")
    sim = build_model(
        hand,
        obj,
        settings,
        actuation,
        T_world_hand=T_world_hand,
        gravity=g,
        sensors=sensing,
        fixture=fixed_until is not None,
    )
    release_step = settings.steps(fixed_until) if fixed_until is not None and sim.fixture_eq >= 0 else -1
    model, data = sim.model, mujoco.MjData(sim.model)
    q_start = hand.q_neutral if q0 is None else hand.check_q(np.asarray(q0, dtype=float), clip=True)
    data.qpos[sim.qpos_joint] = hand.q_joints(q_start)
    set_loops(sim.loops, data.qpos, q_start)
    if object_wrench is not None and sim.object_body >= 0:
        data.xfrc_applied[sim.object_body] = np.asarray(object_wrench, dtype=float).reshape(6)
    times = np.arange(steps) * settings.timestep
    bank = SensorBank(len(sim.sensor_sites), sensing, settings.timestep) if sim.sensor_sites else None
    adr = sim.sensor_adr
    contiguous = adr.size and np.array_equal(adr, np.arange(adr[0], adr[0] + adr.size))
    pads = slice(int(adr[0]), int(adr[0]) + adr.size) if contiguous else adr  # a slice: a view, no copy a step
    loop = None
    if controller is not None:
        loop = _Loop(sim, controller, q_start, every_control * settings.timestep, phases)
        controls = np.zeros((0, hand.n_act))
    else:
        controls = motor_inputs(hand, actuation.servo, drive.controls(times))
    g_scale = None
    if gravity_ramp is not None:
        g_scale = np.asarray(step(times, gravity_ramp[0], 0.0, gravity_ramp[1], 1.0)[0])
        model.opt.gravity[:] = 0.0
    recorder = _Recorder(sim, bank=bank)
    every = settings.record_every()
    started, cpu_started = time.perf_counter(), time.thread_time()
    reason = ""
    for i in range(steps):
        if loop is None:
            data.ctrl[:] = controls[i]
        elif i % every_control == 0:
            loop.call(data, bank)
        if g_scale is not None:
            model.opt.gravity[:] = g * g_scale[i]
        if i == release_step:
            data.eq_active[sim.fixture_eq] = 0
        t_step = data.time
        if i % every == 0:
            state = recorder.before(data)
            mujoco.mj_step(model, data)
            recorder.record(data, state)
        else:
            mujoco.mj_step(model, data)
        if bank is not None:
            bank.step(t_step, data.sensordata[pads])
        if (i + 1) % CHECK_EVERY == 0 or i + 1 == steps:
            reason = _diverged(sim, data, settings)
            if reason:
                break
            checkpoint()
            if progress is not None:
                progress((i + 1) / steps)
    wall, cpu = time.perf_counter() - started, time.thread_time() - cpu_started
    warnings = (*sim.warnings, *notes)
    if controller is not None and settings.timestep > CLOSED_LOOP_DT:
        warnings += (
            f"closed loop at dt = {settings.timestep * 1e3:g} ms: document 004's bottle grasp on dhmn5 chattered at "
            "2 ms (pad sums swinging 1.5–3.5 N) and was still at 1 ms; if the readings jump, use dt = 0.001",
        )
    label = drive.label if controller is None else f"closed loop: {controller.label}"
    control_label = "" if controller is None else str(controller.label)
    target = None if phases is None else phases.target
    if reason:
        return SimResult(
            "failed",
            reason,
            recorder.series(),
            None,
            None,
            None,
            warnings,
            label,
            duration,
            i + 1,
            wall,
            cpu,
            control_label,
            target,
        )
    series = recorder.series()
    settle = drive.settle_time if slip_from is None else slip_from
    if slip_from is None and loop is not None:  # closed loop: judged from the holding phase (else the whole run)
        log = loop.tracker.log if loop.tracker is not None else []
        settle = next((e.t for e in log if e.phase == "holding"), 0.0)
    if slip_from is None and fixed_until is not None:
        settle = fixed_until
    events, summary = _judge(sim, series, settings, settle)
    if loop is not None and loop.tracker is not None:
        events = replace(events, phases=tuple(loop.tracker.log))
    static = _static(hand, obj, series, summary, T_world_hand, g, margin) if static_plan and obj is not None else None
    return SimResult(
        "done", "", series, events, summary, static, warnings, label, duration, steps, wall, cpu, control_label, target
    )


class _Loop:
    """A controller in the loop: observations from the state and the pads, its commands into data.ctrl."""

    def __init__(
        self, sim: SimModel, controller: Controller, q0: np.ndarray, period: float, phases: PhaseRules | None
    ) -> None:
        hand = sim.hand
        link_of = {s.name: s.link for s in hand.sensors}
        finger_of = {link: f.name for f in hand.fingers for link in f.links}
        links = tuple(link_of[n] for n in sim.sensor_sites)
        fingers = tuple(finger_of.get(link) for link in links)
        self.sim, self.controller = sim, controller
        self.context = ControlContext(
            hand=hand,
            sites=sim.sensor_sites,
            site_links=links,
            site_fingers=fingers,
            q0=np.asarray(q0, dtype=float).copy(),
            period=period,
            lower=hand.lower.copy(),
            upper=hand.upper.copy(),
            torque_limit=sim.actuation.limits.copy(),
        )
        self.tracker = PhaseTracker(phases, fingers) if phases is not None else None
        self.qpos = sim.qpos_joint[sim.act_joint]
        self.dof = sim.dof_joint[sim.act_joint]
        self.empty = np.zeros(len(sim.sensor_sites))
        controller.start(self.context)

    def call(self, data: mujoco.MjData, bank: SensorBank | None) -> None:
        t = float(data.time)
        readings = bank.read(t).copy() if bank is not None else self.empty
        phase = self.tracker.update(t, readings) if self.tracker is not None else ""
        obs = Observation(t, data.qpos[self.qpos].copy(), data.qvel[self.dof].copy(), readings, phase)
        command = clip_command(self.controller.command(obs), self.controller.mode, self.context)
        data.ctrl[:] = motor_inputs(self.sim.hand, self.sim.actuation.servo, command[None, :])[0]


def _check_run(hand: HandModel, duration: float, settings: SimSettings) -> int:
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be a positive number of seconds, got {duration}", field="duration")
    if not (math.isfinite(settings.timestep) and 0 < settings.timestep <= 0.01):
        raise InvalidInputError(f"timestep must be in (0, 0.01] s, got {settings.timestep}", field="dt")
    if not (math.isfinite(settings.sample_rate) and 0 < settings.sample_rate <= 1.0 / settings.timestep):
        raise InvalidInputError(
            f"sample_rate must be in (0, {1.0 / settings.timestep:g}] Hz (one sample per step at most), "
            f"got {settings.sample_rate}",
            field="sample_rate",
        )
    steps = settings.steps(duration)
    if steps > settings.max_steps:
        raise InvalidInputError(
            f"{steps} steps (duration {duration:g} s / dt {settings.timestep:g} s) exceed the cap of "
            f"{settings.max_steps}; shorten the run or enlarge dt",
            field="duration",
        )
    return max(steps, 1)


def _diverged(sim: SimModel, data: mujoco.MjData, settings: SimSettings) -> str:
    fastest = float(np.abs(data.qvel).max(initial=0.0))  # NaN propagates: `not fastest <= ...` catches it
    if fastest <= min(settings.explosion_speed, settings.explosion_joint_speed) and np.isfinite(data.qpos).all():
        return ""  # the common case, one reduction
    what = ""
    joint_speed = np.abs(data.qvel[sim.dof_joint]).max(initial=0.0)
    object_speed = np.linalg.norm(data.qvel[sim.object_dof : sim.object_dof + 3]) if sim.object_dof >= 0 else 0.0
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        what = "the state became NaN"
    elif object_speed > settings.explosion_speed:
        what = f"the object reached {object_speed:.3g} m/s (> {settings.explosion_speed:g})"
    elif joint_speed > settings.explosion_joint_speed:
        what = f"a hand joint reached {joint_speed:.3g} rad/s (> {settings.explosion_joint_speed:g})"
    if not what:
        return ""
    return (
        f"the simulation diverged at t = {data.time:.3f} s: {what}. Try a smaller timestep (now "
        f"{settings.timestep:g} s), softer contacts (a larger contact_solref time constant, now "
        f"{settings.contact_solref[0]:g} s), or smaller servo gains / torques"
    )


def _judge(sim: SimModel, series: SimSeries, settings: SimSettings, settle: float) -> tuple[Events, Summary]:
    t, fn = series.t, series.link_normal_force
    touches = []
    for k, link in enumerate(series.links):
        hit = np.nonzero(fn[:, k] > TOUCH_FORCE)[0]
        if hit.size:
            touches.append(FirstTouch(link, series.fingers[k], float(t[hit[0]])))
    touches.sort(key=lambda x: x.t)
    pos = series.object_position
    after = t >= min(settle, t[-1])
    start = int(np.argmax(after))
    moved = np.linalg.norm(pos - pos[start], axis=1) * after
    slip_idx = np.nonzero(moved > settings.slip_threshold)[0]
    away = np.linalg.norm(pos - pos[0], axis=1) > settings.drop_distance
    loose = fn.sum(axis=1) <= TOUCH_FORCE
    drop_idx = np.nonzero(away & loose)[0]
    events = Events(
        tuple(touches),
        float(t[slip_idx[0]]) if slip_idx.size else None,
        float(t[drop_idx[0]]) if drop_idx.size else None,
    )
    steady = slice(max(0, int(len(t) * (1 - STEADY_FRACTION)) - 1), None)
    mean_fn = fn[steady].mean(axis=0)
    c = series.contacts
    settled_rows = after[c.sample] if c.sample.size else np.zeros(0, dtype=bool)
    summary = Summary(
        held=events.slip_t is None and events.drop_t is None,
        object_displacement=float(np.linalg.norm(pos[-1] - pos[0])),
        slip=float(moved.max(initial=0.0)),
        slip_from=float(t[start]),
        max_penetration=float(c.penetration[settled_rows].max(initial=0.0)),
        peak_penetration=float(c.penetration.max(initial=0.0)),
        forces_per_link={link: float(f) for link, f in zip(series.links, mean_fn, strict=True) if f > TOUCH_FORCE},
        coupling_residual=_coupling_residual(sim.hand, series, after),
    )
    return events, summary


def _coupling_residual(hand: HandModel, series: SimSeries, after: np.ndarray) -> float:
    names = hand.joint_names
    worst = 0.0
    for k, j in enumerate(hand.joints):
        if j.actuated or j.source is None:
            continue
        src = series.q_joints[:, names.index(j.source)]
        r = np.abs(series.q_joints[:, k] - (j.multiplier * src + j.offset))[after]
        worst = max(worst, float(r.max(initial=0.0)))
    return worst


def _static(
    hand: HandModel,
    obj: GraspObject,
    series: SimSeries,
    summary: Summary,
    T_world_hand: np.ndarray | None,
    gravity: np.ndarray,
    margin: float,
) -> StaticComparison:
    """plan_grasp at the settled pose (final joints and object pose), beside the simulated forces."""
    T_obj = np.eye(4)
    T_obj[:3, :3] = matrices_from_wxyz(series.object_wxyz[-1])[0]
    T_obj[:3, 3] = series.object_position[-1]
    request = GraspRequest(
        hand=hand,
        q=np.clip(series.q[-1], hand.lower, hand.upper),
        T_world_hand=np.eye(4) if T_world_hand is None else np.asarray(T_world_hand, dtype=float),
        obj=obj.with_pose(T_obj),
        mu=obj.mu,
        margin=margin,
        gravity=gravity,
    )
    try:
        plan = plan_grasp(request)
    except WorkCancelledError:
        raise
    except Exception as exc:  # the comparison is informative: a failure to plan is reported, not raised
        return StaticComparison("failed", f"the static plan failed: {exc}", {}, summary.forces_per_link, None)
    per_link: dict[str, float] = {}
    if plan.forces is not None:
        for contact, f in zip(plan.contacts, plan.forces.normal_force, strict=True):
            if contact.link is not None and np.isfinite(f):
                per_link[contact.link] = per_link.get(contact.link, 0.0) + float(f)
    payload = plan.payload.mass if plan.payload is not None and np.isfinite(plan.payload.mass) else None
    return StaticComparison(plan.status, plan.reason, per_link, summary.forces_per_link, payload)
