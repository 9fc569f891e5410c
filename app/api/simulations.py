"""`/api/v1/simulations`: time-domain runs on MuJoCo (app.sim) as jobs — POST answers 202 {id, status}, GET gives
status, progress and the result, GET …/series.csv the sampled series, DELETE cancels.

The request is checked (hand, object, pose, drive, the step cap) on the compute pool before the 202, so a bad
request is a 4xx at once; the run itself goes to the job registry's own threads (`app.api.jobs`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Path
from fastapi.responses import Response

from app.api.body import JsonBodyRoute, body_cap
from app.api.convert import json_response, transform
from app.api.deps import ApiDep
from app.api.errors import responses as errors
from app.api.objects import grasp_object
from app.api.simulation_schemas import (
    MAX_STEPS,
    CffcaController,
    DocumentDrive,
    NoController,
    PlanDrive,
    ServoDrive,
    SimulationCreated,
    SimulationRequest,
    SimulationState,
    StepInput,
    TableDrive,
    TorqueDrive,
)
from app.core.contact import close_until_contact
from app.core.errors import HandbenchError, InvalidInputError
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.plan import GraspRequest, plan_grasp
from app.sim.cffca import CffcaParams, ForceController, PiParams
from app.sim.closed_loop import ForceControl, force_controller, lift
from app.sim.documents import Scene, document_drive
from app.sim.drives import Drive, Input, Step, plan_drive, servo_drive, table_drive, torque_drive
from app.sim.export import result_json, series_csv
from app.sim.run import simulate
from app.sim.sensors import SensorSettings
from app.sim.settings import SimSettings
from app.storage import HandCatalogue, Store

router = APIRouter(tags=["simulations"], route_class=JsonBodyRoute)
SimId = Annotated[str, Path(min_length=1, max_length=100, description="simulation id (POST /simulations)")]


@dataclass(frozen=True, eq=False)
class _Run:
    """A checked request, ready to simulate."""

    hand: HandModel
    obj: GraspObject
    drive: Drive
    q0: np.ndarray
    T_world_hand: np.ndarray
    gravity: np.ndarray
    wrench: np.ndarray | None
    margin: float
    duration: float
    settings: SimSettings
    sensors: SensorSettings
    controller: Callable[[], ForceController] | None = None  # a fresh controller per run (they keep state)
    lift_at: float | None = None


@router.post("/simulations", status_code=202, response_model=SimulationCreated, responses=errors(404, 413, 422, 503))
@body_cap("max_plan_body_bytes")
async def create_simulation(body: SimulationRequest, api: ApiDep) -> Response:
    """Start a run (202 with its id); poll GET /simulations/{id}."""
    run = await api.run(prepare, api.hands, api.store, body)
    job = api.simulations.submit(lambda progress: execute(run, progress))
    return json_response({"id": job.id, "status": job.status}, status_code=202)


@router.get("/simulations/{sim_id}", response_model=SimulationState, responses=errors(404, 422))
async def get_simulation(api: ApiDep, sim_id: SimId) -> Response:
    """A run's status (queued | running | done | failed), progress (0–1) and, when done, its result."""
    return json_response(api.simulations.get(sim_id).state())


@router.get(
    "/simulations/{sim_id}/series.csv",
    responses={**errors(404, 409, 422), 200: {"content": {"text/csv": {}}, "description": "one row per sample"}},
)
async def get_series_csv(api: ApiDep, sim_id: SimId) -> Response:
    """The sampled series of a finished run as CSV: t, q and tau per joint, object pose, normal force per link."""
    return Response(api.simulations.csv_of(sim_id, "series"), media_type="text/csv")


@router.delete("/simulations/{sim_id}", status_code=204, responses=errors(404, 422))
async def delete_simulation(api: ApiDep, sim_id: SimId) -> Response:
    """Cancel a run (it stops within 50 steps) and forget it."""
    api.simulations.cancel(sim_id)
    return Response(status_code=204)


# ---- the request -> a run (on the compute pool) -----------------------------------------------------------


def prepare(hands: HandCatalogue, store: Store, body: SimulationRequest) -> _Run:
    """Check everything a run needs; InvalidInputError naming the field otherwise."""
    hand = hands.get_hand(body.hand_id)
    obj = grasp_object(body.object, store)
    if body.friction.mu is not None:
        obj = dataclasses.replace(obj, mu=body.friction.mu)
    ph = body.physics
    settings = SimSettings(
        timestep=body.dt,
        sample_rate=body.sample_rate,
        max_steps=MAX_STEPS,
        cone=ph.cone,
        impratio=ph.impratio,
        noslip_iterations=ph.noslip_iterations,
        contact_solref=(ph.contact_time_constant, ph.contact_damping_ratio),
        contact_condim=ph.contact_condim,
        torsional_friction=ph.torsional_friction,
        gravity_compensation=ph.gravity_compensation,
    )
    steps = settings.steps(body.duration)
    if steps > MAX_STEPS:
        raise InvalidInputError(
            f"{steps} steps (duration {body.duration:g} s / dt {body.dt:g} s) exceed the cap of {MAX_STEPS}; "
            "shorten the run or enlarge dt",
            field="duration",
        )
    if body.sample_rate * body.dt > 1.0:
        raise InvalidInputError(f"sample_rate must be at most 1 / dt = {1 / body.dt:g} Hz", field="sample_rate")
    T = transform(body.hand_pose)
    fingers = None
    if body.close_fingers is not None:
        for name in body.close_fingers:
            _named(lambda n=name: hand.finger(n), "close_fingers")
        fingers = tuple(body.close_fingers)
    q = _named(lambda: hand.q_from_names(body.q), "q")
    if body.close:
        q = close_until_contact(hand, q, obj, T_world_hand=T, fingers=list(fingers) if fingers else None)
    gravity = np.asarray(body.gravity, dtype=float)
    wrench = np.asarray(body.external_wrench, dtype=float)
    scene = Scene(q, obj, fingers, T)
    sensors = _named(lambda: _sensors(body, settings), "sensors")
    controller = None
    if isinstance(body.controller, NoController):
        drive = _named(lambda: _drive(hand, body, scene, gravity, wrench), "drive")
    else:
        controller = _controller(hand, body, obj, fingers, gravity)  # its errors name controller.<field>
        d = body.drive
        kp, kv = (d.kp, d.kv) if isinstance(d, ServoDrive) else (None, None)
        drive = servo_drive(hand, q, kp=kp, kv=kv, label="servo gains for the controller")
    if body.lift_at is not None and body.lift_at >= body.duration:
        raise InvalidInputError(
            f"lift_at ({body.lift_at:g} s) must come before the end of the run ({body.duration:g} s)", field="lift_at"
        )
    return _Run(
        hand,
        obj,
        drive,
        q,
        T,
        gravity,
        wrench if np.any(wrench) else None,
        body.friction.margin,
        body.duration,
        settings,
        sensors,
        controller,
        body.lift_at,
    )


def _sensors(body: SimulationRequest, settings: SimSettings) -> SensorSettings:
    sn = body.sensors
    half = (float(sn.pad_half_size[0]), float(sn.pad_half_size[1]), float(sn.pad_half_size[2]))
    out = SensorSettings(sn.range, sn.resolution, sn.noise, sn.sample_rate, sn.latency, sn.seed, half)
    out.check(settings.timestep)
    return out


def _controller(
    hand: HandModel,
    body: SimulationRequest,
    obj: GraspObject,
    fingers: tuple[str, ...] | None,
    gravity: np.ndarray,
) -> Callable[[], ForceController]:
    """A factory of the requested force controller (app.sim.closed_loop, as the workbench builds it)."""
    c = body.controller
    assert not isinstance(c, NoController)
    if isinstance(c, CffcaController):
        params: dict[str, Any] = {"cffca": CffcaParams(c.speed, c.slow, c.reverse, c.blend, c.ec_gain)}
    else:
        params = {"pi": PiParams(c.speed, c.ki, c.kp)}
    control = ForceControl(
        c.kind,
        c.target,
        tuple(c.fingers) if c.fingers else None,
        c.strategy,
        c.rate,
        c.release_at,
        **params,
    )
    return force_controller(hand, control, mass=obj.mass, mu=obj.mu, gravity=gravity, timestep=body.dt, closing=fingers)


def _named(fn: Any, field: str) -> Any:
    """fn(), its HandbenchError re-raised as an InvalidInputError on `field` (keeping a deeper field name)."""
    try:
        return fn()
    except HandbenchError as exc:
        raise InvalidInputError(exc.message, field=f"{field}.{exc.field}" if exc.field else field) from None


def _input(value: float | StepInput) -> Input:
    return Step(*value.step) if isinstance(value, StepInput) else float(value)


def _drive(hand: HandModel, body: SimulationRequest, scene: Scene, gravity: np.ndarray, wrench: np.ndarray) -> Drive:
    d = body.drive
    if isinstance(d, DocumentDrive):
        return document_drive(hand, scene)
    if isinstance(d, TorqueDrive):
        return torque_drive(hand, {k: _input(v) for k, v in d.torques.items()}, hold=scene.q_open)
    if isinstance(d, ServoDrive):
        targets = {k: _input(v) for k, v in d.targets.items()}
        return servo_drive(hand, targets, base=scene.q_open, kp=d.kp, kv=d.kv)
    if isinstance(d, TableDrive):
        return table_drive(
            hand, d.t, d.values, "torque" if d.mode == "torque" else "servo", joints=tuple(d.joints), hold=scene.q_open
        )
    assert isinstance(d, PlanDrive)
    request = GraspRequest(
        hand=hand,
        q=scene.q_open,
        T_world_hand=scene.T_world_hand if scene.T_world_hand is not None else np.eye(4),
        obj=scene.obj,
        mu=scene.obj.mu,
        margin=body.friction.margin,
        gravity=gravity,
        external_wrench=wrench,
    )
    plan = plan_grasp(request)
    if plan.forces is None:
        raise InvalidInputError(
            "the static plan at the start pose has no contacts to push on: start closed (close: true) or use "
            "another drive",
            field="kind",
        )
    return plan_drive(hand, plan, gravity, servo=d.servo)


# ---- a run -> JSON and CSV (on the job's thread) ----------------------------------------------------------


def execute(run: _Run, progress: Any) -> tuple[dict[str, Any], str, str]:
    controller = run.controller() if run.controller is not None else None
    fixed_until, ramp = lift(run.lift_at)
    result = simulate(
        run.hand,
        run.obj,
        run.drive,
        run.duration,
        settings=run.settings,
        q0=run.q0,
        T_world_hand=run.T_world_hand,
        gravity=run.gravity,
        object_wrench=run.wrench,
        margin=run.margin,
        progress=progress,
        controller=controller,
        sensors=run.sensors,
        phases=controller.task.phase_rules() if controller is not None else None,
        fixed_until=fixed_until,
        gravity_ramp=ramp,
    )
    if result.status != "done":
        return {}, "", result.reason
    return result_json(run.hand, result), series_csv(run.hand, result), ""
