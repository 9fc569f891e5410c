"""`/api/v1/objects`: the preset objects and uploaded meshes (STL, OBJ, PLY, GLB), and building them for plans."""

from __future__ import annotations

import functools
from dataclasses import replace
from typing import Annotated

from fastapi import APIRouter, File, Form, UploadFile
from fastapi.responses import Response

from app.api.convert import json_response, transform
from app.api.deps import ApiDep, ObjectId
from app.api.errors import responses as errors
from app.api.schemas import MeshObject, ObjectInfo, ObjectList, ObjectSpec, PresetObject
from app.core.errors import InvalidInputError
from app.core.objects import GraspObject, mesh_object, preset, presets, primitive
from app.storage import Store

router = APIRouter(prefix="/objects", tags=["objects"])


@router.get("", response_model=ObjectList, responses=errors(503))
async def list_objects(api: ApiDep) -> Response:
    """The preset objects, then the uploaded meshes."""
    return json_response({"objects": await api.run(_all, api.store)})


@router.get("/{object_id}", response_model=ObjectInfo, responses=errors(404, 422, 503))
async def get_object(object_id: ObjectId, api: ApiDep) -> Response:
    """One preset or uploaded mesh."""
    return json_response(await api.run(_one, api.store, object_id))


@router.post("", status_code=201, response_model=ObjectInfo, responses=errors(400, 409, 413, 415, 422, 503, 507))
async def upload_object(
    file: Annotated[UploadFile, File(description="an STL, OBJ, PLY or GLB mesh")],
    api: ApiDep,
    id: Annotated[str | None, Form(description="id of the new mesh; default <file stem>-<8 hex of SHA-256>")] = None,
    scale: Annotated[
        float, Form(gt=0, le=1e3, allow_inf_nan=False, description="file units -> m, e.g. 0.001 for a file in mm")
    ] = 1.0,
) -> Response:
    """Add a mesh object; 409 if the id is taken."""
    data = await file.read(api.settings.max_upload_bytes + 1)
    manifest = await api.run(
        lambda: api.store.add_object(
            data, file.filename or "", id or None, scale=scale, reserved=presets(), limits=api.limits
        )
    )
    return json_response(_upload_info(manifest), 201, {"Location": f"/api/v1/objects/{manifest['id']}"})


@router.delete("/{object_id}", status_code=204, response_class=Response, responses=errors(403, 404, 422))
async def delete_object(object_id: ObjectId, api: ApiDep) -> Response:
    """Remove an uploaded mesh (presets: 403)."""
    await api.run(lambda: api.store.delete_object(object_id, reserved=presets()))
    return Response(status_code=204)


# ---- listing ---------------------------------------------------------------------------------------


@functools.cache
def _preset_info(name: str) -> dict:
    obj = preset(name)
    mesh = obj.mesh
    return {
        "id": name,
        "origin": "preset",
        "kind": obj.kind,
        "size": list(obj.size),
        "mass": obj.mass,
        "mu": obj.mu,
        "faces": None if mesh is None else len(mesh.faces),
        "watertight": None if mesh is None else bool(mesh.is_watertight),
        "provenance": obj.provenance,
    }


def _upload_info(m: dict) -> dict:
    return {
        "id": m["id"],
        "origin": "upload",
        "kind": "mesh",
        "size": m["extents"],
        "mass": None,
        "mu": None,
        "faces": m["faces"],
        "watertight": m["watertight"],
        "provenance": f"upload: {m['filename']} (scale {m['scale']:g} to m)",
    }


def _all(store: Store) -> list[dict]:
    return [_preset_info(n) for n in presets()] + [_upload_info(m) for m in store.object_manifests()]


def _one(store: Store, object_id: str) -> dict:
    if object_id in presets():
        return _preset_info(object_id)
    return _upload_info(store.require_object(object_id))


# ---- building objects for plans ------------------------------------------------------------------------


def grasp_object(spec: ObjectSpec, store: Store) -> GraspObject:
    """The GraspObject a request describes, at its pose (built objects are cached, then moved)."""
    if isinstance(spec, PresetObject):
        base = _preset(spec.name, spec.mass, spec.mu)
    elif isinstance(spec, MeshObject):
        base = _mesh(store, spec.mesh_id, spec.mass, spec.density, spec.mu)
    else:
        base = _primitive(spec.kind, tuple(spec.size), spec.mass, spec.density, spec.mu)
    return base.with_pose(transform(spec.pose))


@functools.lru_cache(maxsize=256)
def _primitive(kind: str, size: tuple[float, ...], mass, density, mu) -> GraspObject:
    kwargs = {} if mu is None else {"mu": mu}
    return primitive(kind, size, mass=mass, density=density, **kwargs)


@functools.lru_cache(maxsize=64)
def _preset(name: str, mass, mu) -> GraspObject:
    obj = preset(name)
    changes = {k: v for k, v in (("mass", mass), ("mu", mu)) if v is not None}
    return replace(obj, **changes) if changes else obj


def _mesh(store: Store, mesh_id: str, mass, density, mu) -> GraspObject:
    """The object of an uploaded mesh, kept in the store's one bounded mesh cache (forgotten on delete)."""
    if mass is None and density is None:
        store.require_object(mesh_id)  # an unknown id is named first
        raise InvalidInputError("an uploaded mesh needs its mass (kg) or density (kg/m^3)", field="object.mass")

    def build(mesh, mass, density, mu) -> GraspObject:
        kwargs = {} if mu is None else {"mu": mu}
        return mesh_object(mesh, mass=mass, density=density, name=mesh_id, **kwargs)

    return store.mesh_object(mesh_id, build, mass, density, mu)
