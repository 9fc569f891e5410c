"""`/api/v1/hands/{hand_id}/...`: kinematics, statics, inverse dynamics, fingertip IK, and document 000's
STEP-torque and fingertip-force-map analyses (`app.core.analyses`) of one hand."""

from __future__ import annotations

import numpy as np
from fastapi import APIRouter
from fastapi.responses import Response

from app.api.body import JsonBodyRoute, body_cap
from app.api.convert import frame_pose, json_response, num, nums, transform
from app.api.deps import ApiDep, HandId
from app.api.errors import responses as errors
from app.api.schemas import (
    ForceMapRequest,
    ForceMapResponse,
    IkRequest,
    IkResponse,
    InverseDynamicsResponse,
    KinematicsRequest,
    KinematicsResponse,
    StaticsRequest,
    StaticsResponse,
    StepTorquesRequest,
    StepTorquesResponse,
    TrajectoryRequest,
)
from app.core import analyses
from app.core.dynamics import inverse_dynamics
from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.kinematics import finger_actuated, kinematics, solve_fingertip_ik
from app.core.statics import finger_jacobian, joint_torques, tip_force
from app.storage import HandCatalogue

router = APIRouter(prefix="/hands", tags=["analysis"], route_class=JsonBodyRoute)  # bodies: app.api.body
ERRORS = errors(404, 413, 422, 503)


@router.post("/{hand_id}/kinematics", response_model=KinematicsResponse, responses=ERRORS)
@body_cap("max_analysis_body_bytes")
async def forward_kinematics(hand_id: HandId, body: KinematicsRequest, api: ApiDep) -> Response:
    """Poses of every link and fingertip for joint values given by name."""
    return json_response(await api.run(_kinematics, api.hands, hand_id, body))


@router.post("/{hand_id}/statics", response_model=StaticsResponse, responses=ERRORS)
@body_cap("max_analysis_body_bytes")
async def statics(hand_id: HandId, body: StaticsRequest, api: ApiDep) -> Response:
    """A force at a point of a link -> joint torques; or a finger's joint torques -> fingertip force."""
    return json_response(await api.run(_statics, api.hands, hand_id, body))


@router.post("/{hand_id}/inverse-dynamics", response_model=InverseDynamicsResponse, responses=ERRORS)
async def dynamics(hand_id: HandId, body: TrajectoryRequest, api: ApiDep) -> Response:
    """Motor torques along a sampled trajectory (positions, velocities, accelerations)."""
    # a trajectory body can be megabytes (cap: max_body_bytes): app.api.body validates it in its parser process
    return json_response(await api.run(_inverse_dynamics, api.hands, hand_id, body, api.settings.max_samples))


@router.post("/{hand_id}/ik", response_model=IkResponse, responses=ERRORS)
@body_cap("max_analysis_body_bytes")
async def inverse_kinematics(hand_id: HandId, body: IkRequest, api: ApiDep) -> Response:
    """Joint values that put a fingertip at a target point (422 `unreachable` if none within the limits)."""
    return json_response(await api.run(_ik, api.hands, hand_id, body))


# ---- the work ----------------------------------------------------------------------------------------


def _kinematics(hands: HandCatalogue, hand_id: str, body: KinematicsRequest) -> dict:
    hand = hands.get_hand(hand_id)
    q = hand.q_from_names(body.q)
    kin = kinematics(hand, q, jacobians=False)
    T = transform(body.hand_pose)
    links = {name: frame_pose(T @ kin.pose(name)) for name in (hand.doc.links if hand.doc else ())}
    tips = {f.name: frame_pose(T @ kin.pose(f"{f.name}/tip")) for f in hand.fingers}
    return {"q": hand.joint_values(q), "links": links, "fingertips": tips}


def _statics(hands: HandCatalogue, hand_id: str, body: StaticsRequest) -> dict:
    hand = hands.get_hand(hand_id)
    q = hand.q_from_names(body.q)
    if body.load is not None:
        kin = kinematics(hand, q)
        T_base_link = kin.pose(body.load.link)
        p = T_base_link[:3, :3] @ np.asarray(body.load.point) + T_base_link[:3, 3]
        tau = joint_torques(kin.point_jacobian(body.load.link, p), np.asarray(body.load.force))
        return {
            "joint_torques": dict(zip(hand.actuated_names, tau.tolist(), strict=True)),
            "point": p.tolist(),
            "tip_force": None,
        }
    spec = body.finger_torques
    assert spec is not None  # StaticsRequest._one: exactly one of load and finger_torques
    finger = hand.finger(spec.finger)
    J, cols = finger_jacobian(hand, q, finger.name)
    names = [hand.actuated_names[i] for i in cols]
    unknown = sorted(set(spec.torques) - set(names))
    if unknown:
        raise InvalidInputError(
            f"{', '.join(unknown)}: not actuated joints of finger '{finger.name}'; valid: {', '.join(names)}",
            field="finger_torques.torques",
        )
    result = tip_force(J, np.asarray([spec.torques.get(n, 0.0) for n in names]))
    force = result.force
    return {
        "joint_torques": None,
        "point": None,
        "tip_force": {
            "finger": finger.name,
            "force": force.tolist(),
            "magnitude": float(np.linalg.norm(force)),
            "residual": dict(zip(names, result.residual.tolist(), strict=True)),
            "sigma_min": result.sigma_min,
            "condition": num(result.condition),
            "singular": bool(result.singular),
        },
    }


def _columns(hand: HandModel, joint_names: list[str] | None) -> list[int]:
    """Index into the request's columns for each actuated joint (in the hand's order)."""
    if joint_names is None:
        return list(range(hand.n_act))
    if sorted(joint_names) != sorted(hand.actuated_names):
        raise InvalidInputError(
            f"joint_names must list each actuated joint once; actuated: {', '.join(hand.actuated_names)}",
            field="joint_names",
        )
    return [joint_names.index(n) for n in hand.actuated_names]


def _inverse_dynamics(hands: HandCatalogue, hand_id: str, body: TrajectoryRequest, max_samples: int) -> dict:
    if len(body.q) > max_samples:
        raise InvalidInputError(f"trajectory has {len(body.q)} samples, more than the cap of {max_samples}", field="q")
    hand = hands.get_hand(hand_id)
    cols = _columns(hand, body.joint_names)
    arrays = []
    for name in ("q", "v", "a"):
        rows = getattr(body, name)  # lists of lists, or (T, k) arrays from app.api.body's parser process
        if len(rows) != len(body.q) or any(len(r) != hand.n_act for r in rows):
            raise InvalidInputError(
                f"'{name}' must be {len(body.q)} samples of {hand.n_act} values ({', '.join(hand.actuated_names)})",
                field=name,
            )
        arrays.append(np.asarray(rows, dtype=float).reshape(len(rows), hand.n_act)[:, cols])
    if len(body.q) == 0:
        raise InvalidInputError("the trajectory needs at least one sample", field="q")
    Q, V, A = arrays
    tau = inverse_dynamics(hand, Q, V, A, gravity=body.gravity)
    order = body.joint_names or list(hand.actuated_names)
    back = [list(hand.actuated_names).index(n) for n in order]
    return {"joint_names": order, "torques": tau[:, back].tolist()}


def _ik(hands: HandCatalogue, hand_id: str, body: IkRequest) -> dict:
    hand = hands.get_hand(hand_id)
    finger = hand.finger(body.finger)
    q0 = hand.q_from_names(body.q0)
    coupling = {c.joint: (c.source, c.ratio) for c in body.coupling}
    if len(coupling) != len(body.coupling):
        raise InvalidInputError("each joint may follow only one coupling", field="coupling")
    for joint, (source, ratio) in coupling.items():
        if source in coupling or joint == source or ratio == 0.0:
            raise InvalidInputError(
                f"coupling {joint} = {ratio:g} * {source}: the source must be a free joint, another joint, "
                "and the ratio non-zero",
                field="coupling",
            )
    if not finger_actuated(hand, finger.name):
        raise InvalidInputError(f"finger '{finger.name}' has no actuated joint to move", field="finger")
    q = solve_fingertip_ik(hand, finger.name, np.asarray(body.target), q0=q0, coupling=coupling, tol=body.tolerance)
    tip = kinematics(hand, q, jacobians=False).tip(finger.name)
    return {
        "q": dict(zip(hand.actuated_names, q.tolist(), strict=True)),
        "joints": hand.joint_values(q),
        "tip": tip.tolist(),
        "error": float(np.linalg.norm(tip - np.asarray(body.target))),
    }


# ---- document 000's analyses -------------------------------------------------------------------------


@router.post("/{hand_id}/step-torques", response_model=StepTorquesResponse, responses=ERRORS)
@body_cap("max_analysis_body_bytes")
async def step_torques(hand_id: HandId, body: StepTorquesRequest, api: ApiDep) -> Response:
    """A finger's motor torques along document 000's 3 s STEP motion from an open to a closed pose."""
    return json_response(await api.run(_step_torques, api.hands, hand_id, body))


@router.post("/{hand_id}/force-map", response_model=ForceMapResponse, responses=ERRORS)
@body_cap("max_analysis_body_bytes")
async def force_map(hand_id: HandId, body: ForceMapRequest, api: ApiDep) -> Response:
    """|F| at a fingertip for fixed motor torques over two joints' operating ranges (document 000's statics)."""
    return json_response(await api.run(_force_map, api.hands, hand_id, body))


def _finger(hand: HandModel, name: str) -> str:
    """The finger's name, or a 422 on the `finger` field listing the hand's fingers."""
    try:
        return hand.finger(name).name
    except InvalidInputError as exc:
        raise InvalidInputError(exc.message, field="finger") from None


def _step_torques(hands: HandCatalogue, hand_id: str, body: StepTorquesRequest) -> dict:
    hand = hands.get_hand(hand_id)
    finger = _finger(hand, body.finger)
    q_open, q_closed = hand.q_from_names(body.q_open), hand.q_from_names(body.q_closed)
    result = analyses.step_torques(
        hand, finger, q_open, q_closed, body.gravity, duration=body.duration, samples=body.samples
    )
    return {
        "finger": finger,
        "joint_names": list(result.joints),
        "t": result.t.tolist(),
        "q": result.q.tolist(),
        "torques": result.tau.tolist(),
        "limits": {n: num(x) for n, x in zip(result.joints, result.limits, strict=True)},
        "passive": {n: result.passive_tau[:, k].tolist() for k, n in enumerate(result.passive)},
    }


def _map_torques(hand: HandModel, finger: str, torques: dict[str, float] | None) -> np.ndarray | None:
    """(k,) N·m in the order of the finger's motors (`analyses.finger_motors`; a linear hand's: its actuated
    joints) from torques by name (unnamed 0); None: the core's default."""
    if torques is None:
        return None
    names = [hand.transmission.motors[m] for m in analyses.finger_motors(hand, finger)]
    unknown = sorted(set(torques) - set(names))
    if unknown:
        raise InvalidInputError(
            f"{', '.join(unknown)}: not motors of finger '{finger}'; valid: {', '.join(names)}",
            field="torques",
        )
    return np.array([torques.get(n, 0.0) for n in names])


def _force_map(hands: HandCatalogue, hand_id: str, body: ForceMapRequest) -> dict:
    hand = hands.get_hand(hand_id)
    finger = _finger(hand, body.finger)
    q = hand.q_from_names(body.q)
    fmap = analyses.force_map(hand, finger, _map_torques(hand, finger, body.torques), q, grid=body.grid)
    return {
        "finger": finger,
        "joint_a": fmap.joint_a,
        "joint_b": fmap.joint_b,
        "a": fmap.a.tolist(),
        "b": fmap.b.tolist(),
        "force": [nums(row) for row in fmap.force],
        "torques": dict(zip(fmap.joints, fmap.tau.tolist(), strict=True)),
        "ranges_from": fmap.ranges_from,
    }
