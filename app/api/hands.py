"""`/api/v1/hands`: list, describe, upload (URDF or zip) and delete hands."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, UploadFile
from fastapi.responses import Response

from app.api.convert import frame_pose, json_response
from app.api.deps import ApiDep, HandId
from app.api.errors import responses as errors
from app.api.schemas import HandDetail, HandList, HandUploaded
from app.core.closing import closing_directions
from app.core.hand import HandModel
from app.core.library import HandEntry
from app.core.presets import GraspPreset, grasp_presets
from app.sim.sensors import PAD_HALF_SIZE
from app.storage import HandCatalogue

router = APIRouter(prefix="/hands", tags=["hands"])


@router.get("", response_model=HandList, responses=errors(503))
async def list_hands(api: ApiDep) -> Response:
    """Every hand: the library's, then the uploaded ones."""
    return json_response({"hands": await api.run(_summaries, api.hands)})


@router.get("/{hand_id}", response_model=HandDetail, responses=errors(404, 422, 503))
async def get_hand(hand_id: HandId, api: ApiDep) -> Response:
    """A hand's joints (limits, couplings), fingers, sensor sites and torque limits."""
    return json_response(await api.run(_detail, api.hands, hand_id))


@router.post("", status_code=201, response_model=HandUploaded, responses=errors(400, 409, 413, 415, 422, 503, 507))
async def upload_hand(
    file: Annotated[UploadFile, File(description="a .urdf, or a .zip of one URDF and its meshes")],
    api: ApiDep,
    id: Annotated[str | None, Form(description="id of the new hand; default derived from the robot name")] = None,
) -> Response:
    """Add a hand from an uploaded URDF or zip (answer: its summary, problems and flags); 409 if the id is taken."""
    data = await file.read(api.settings.max_upload_bytes + 1)
    manifest = await api.run(lambda: api.hands.add_hand(data, file.filename or "", id or None, limits=api.limits))
    summary = _summary(api.hands.uploaded_entry(manifest), api.hands)
    summary |= {"problems": manifest.get("problems", []), "flags": manifest.get("flags", [])}
    return json_response(summary, 201, {"Location": f"/api/v1/hands/{manifest['id']}"})


@router.delete("/{hand_id}", status_code=204, response_class=Response, responses=errors(403, 404, 422))
async def delete_hand(hand_id: HandId, api: ApiDep) -> Response:
    """Remove an uploaded hand (library hands: 403)."""
    await api.run(api.hands.delete_hand, hand_id)
    return Response(status_code=204)


# ---- building the answers ----------------------------------------------------------------------------


def _summaries(hands: HandCatalogue) -> list[dict]:
    return [_summary(entry, hands) for entry in hands.list_hands()]


def _summary(entry: HandEntry, hands: HandCatalogue) -> dict:
    meta = entry.metadata
    if entry.origin == "upload":
        fingers = list(meta.get("finger_names", []))
    elif meta.get("fingers"):
        fingers = [f["name"] for f in meta["fingers"]]
    else:
        fingers = [f.name for f in hands.get_hand(entry.id).fingers]
    return {
        "id": entry.id,
        "title": entry.title,
        "source": entry.source,
        "origin": entry.origin,
        "fingers": fingers,
        "joint_count": entry.joints,
        "actuated_count": entry.actuated,
    }


def _limit(value: float | None) -> float | str:
    return "unknown" if value is None else float(value)


def _detail(hands: HandCatalogue, hand_id: str) -> dict:
    hand: HandModel = hands.get_hand(hand_id)
    origin = hands.origin(hand_id)
    closing = {d.joint: {"direction": d.direction, "evidence": d.evidence} for d in closing_directions(hand)}
    joints = [
        {
            "name": j.name,
            "type": j.type,
            "lower": j.lower,
            "upper": j.upper,
            "effort_limit": _limit(j.effort_limit),
            "effort_provenance": j.effort_provenance,
            "actuated": j.actuated,
            "drive": j.drive,
            "coupling": None if j.actuated else {"source": j.source, "multiplier": j.multiplier, "offset": j.offset},
            "closing": closing.get(j.name),
        }
        for j in hand.joints
    ]
    fingers = [
        {
            "name": f.name,
            "links": list(f.links),
            "joints": list(f.joints),
            "tip_link": f.tip_link,
            "tip_frame": f"{f.name}/tip",
            "tip_offset": [float(x) for x in f.tip_xyz],
            "linkage_links": list(f.linkage_links),
        }
        for f in hand.fingers
    ]
    sensors = [
        {
            "name": s.name,
            "link": s.link,
            "pose": frame_pose(s.T_link_site),
            "pad_half_size": list(s.half_size or PAD_HALF_SIZE),
        }
        for s in hand.sensors
    ]
    limits = {name: _limit(hand.joint(name).effort_limit) for name in hand.actuated_names}
    links = list(hand.doc.links) if hand.doc is not None else []
    return {
        "id": hand.id,
        "title": hand.title,
        "source": hand.source,
        "origin": origin,
        "actuated_joints": list(hand.actuated_names),
        "joints": joints,
        "fingers": fingers,
        "sensors": sensors,
        "torque_limits": limits,
        "links": links,
        "problems": list(hand.problems),
        "flags": [f.as_dict() for f in hand.flags],
        "thumb": hand.thumb,
        "grasp_presets": [_preset(hand.id, p) for p in grasp_presets(hand)],
    }


def _preset(hand_id: str, p: GraspPreset) -> dict:
    """A grasp preset as a plan request (closing from the open pose)."""
    obj = {
        "kind": p.kind,
        "size": list(p.size),
        "mass": p.mass,
        "mu": p.mu,
        "pose": {"position": list(p.position), "quaternion": list(p.wxyz)},
    }
    plan = {
        "hand_id": hand_id,
        "q": p.open_q,
        "close": True,
        "close_fingers": list(p.fingers),
        "object": obj,
        "friction": {"mu": p.mu, "margin": p.margin},
        "gravity": list(p.gravity),
    }
    return {"name": p.name, "note": p.note, "fingers": list(p.fingers), "plan": plan}
