"""load_hand: a URDF (and its hand.toml table) made into a HandModel.

Parses the URDF, builds the Pinocchio model, resolves mimic chains into the actuation map, names the
fingers (hand.toml's [[fingers]] or inferred, see fingers.py), adds a `<finger>/tip` frame per finger,
and makes each collision geometry a coal shape (meshes as their convex hull).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from app.core.budget import checkpoint
from app.core.errors import UrdfError
from app.core.geometry import bounding_radius, convex_hull, load_mesh_file, primitive
from app.core.hand.fingers import Finger, infer_fingers
from app.core.hand.linkages import linkage_drives
from app.core.hand.model import CollisionShape, HandModel, JointInfo, SensorSite
from app.core.hand.transmission import Transmission
from app.core.plausibility import hand_flags
from app.core.urdf import UrdfDoc, UrdfJoint, parse_urdf, rpy_matrix


def load_hand(
    source: str | bytes | Path,
    *,
    base_dir: Path | None = None,
    metadata: dict[str, Any] | None = None,
    hand_id: str | None = None,
    mesh_root: Path | None = None,
) -> HandModel:
    """Load any URDF (path or text) as a HandModel; `metadata` (a hand.toml table) overrides inference.

    Meshes are read relative to `base_dir` (default the URDF's folder), never outside `mesh_root` (an upload's
    root; default the URDF's ROS package root, see `app.core.urdf.MeshResolver`)."""
    doc = parse_urdf(source, base_dir=base_dir, mesh_root=mesh_root)
    meta = metadata or {}
    problems = list(doc.notes)
    try:
        model = pin.buildModelFromXML(doc.pinocchio_xml)
    except Exception as exc:  # urdfdom's own refusals
        raise UrdfError(f"Pinocchio could not build the model: {exc}") from None
    joints_by_name = {j.name: j for j in doc.joints}
    movable = [name for name in list(model.names)[1:]]
    for name in movable:
        if model.joints[model.getJointId(name)].nq != 1:
            raise UrdfError(
                f"joint '{name}' has {model.joints[model.getJointId(name)].nq} coordinates; "
                "only 1-DoF joints are supported",
                field=name,
            )
    meta_joints = {j["name"]: j for j in meta.get("joints", [])}
    sources = _resolve_mimic(doc, movable)
    actuated = tuple(n for n in movable if n not in sources)
    from app.core.closing import read_stated  # closing imports this module

    read_stated(list(meta_joints.values()), actuated)  # a bad `closing` entry names its joint
    infos = tuple(_joint_info(joints_by_name[n], sources.get(n), meta_joints.get(n), problems) for n in movable)
    S, offset = _actuation_map(movable, actuated, sources)
    transmission = Transmission(actuated, S, offset, linkage_drives(doc, meta, actuated))
    path = _source_path(source)
    fingers, thumb = _fingers(doc, meta, sources)
    _add_tip_frames(model, fingers)
    collisions = _collisions(doc, model, fingers, problems)
    sensors = _sensors(model, meta)
    for f in fingers:
        if not any(c.finger == f.name for c in collisions):
            problems.append(f"finger '{f.name}' has no collision geometry (no contacts can be found on it)")
    massless = [n for n in movable if doc.masses.get(joints_by_name[n].child, 0.0) <= 0.0]
    if massless:
        problems.append(
            f"{len(massless)} moving link(s) without mass (dynamics will be incomplete): "
            f"{', '.join(joints_by_name[n].child for n in massless[:6])}"
        )
    return HandModel(
        id=hand_id or meta.get("id") or doc.name,
        title=meta.get("title", doc.name),
        source=meta.get("source", str(path) if path else "uploaded URDF text"),
        urdf_path=path.resolve() if path else None,
        model=model,
        joints=infos,
        actuated_names=actuated,
        S=S,
        offset=offset,
        fingers=fingers,
        collisions=collisions,
        sensors=sensors,
        masses=dict(doc.masses),
        problems=tuple(problems),
        doc=doc,
        metadata=meta,
        frame_ids=_frame_ids(model),
        geometry_model=_geometry_model(model, collisions),
        thumb=thumb,
        flags=hand_flags(doc, infos, collisions),
        transmission=transmission,
    )


def _source_path(source: str | bytes | Path) -> Path | None:
    if isinstance(source, Path) or (isinstance(source, str) and not source.lstrip().startswith("<")):
        return Path(source)
    return None


def _resolve_mimic(doc: UrdfDoc, movable: list[str]) -> dict[str, tuple[str, float, float]]:
    """joint -> (actuated source, multiplier, offset), composing chains of mimic joints.

    c mimics b mimics a: q_b = m_b q_a + o_b, q_c = m_c q_b + o_c = (m_c m_b) q_a + (m_c o_b + o_c).
    """
    direct = {j.name: j.mimic for j in doc.joints if j.mimic is not None and j.name in movable}
    resolved: dict[str, tuple[str, float, float]] = {}
    for name in direct:
        chain = [name]
        while chain[-1] in direct:
            source = direct[chain[-1]].source
            if source not in movable:
                raise UrdfError(f"joint '{chain[-1]}' mimics '{source}', which is not a movable joint", field=chain[-1])
            if source in chain:
                raise UrdfError(f"mimic joints form a cycle through '{name}'", field=name)
            chain.append(source)
        mult, off = 1.0, 0.0
        for joint in reversed(chain[:-1]):  # from the joint next to the source outward
            m = direct[joint]
            mult, off = m.multiplier * mult, m.multiplier * off + m.offset
        resolved[name] = (chain[-1], mult, off)
    return resolved


def _joint_info(
    j: UrdfJoint, coupling: tuple[str, float, float] | None, meta: dict[str, Any] | None, problems: list[str]
) -> JointInfo:
    meta = meta or {}
    limit = meta.get("torque_limit", j.effort)
    if isinstance(limit, str) or (limit is not None and not limit > 0):
        limit = None
    if "torque_limit" in meta and limit is not None:
        provenance = meta.get("torque_provenance", "hand metadata")
    elif limit is not None:
        provenance = "URDF <limit effort>"
    else:
        provenance = "unknown"
    drive = meta.get("drive", "coupled" if coupling else "motor")
    if limit is None and coupling is None and drive == "motor":
        problems.append(f"joint '{j.name}': torque limit unknown (URDF effort missing or 0)")
    source, mult, off = coupling if coupling else (None, 1.0, 0.0)
    return JointInfo(j.name, j.type, j.lower, j.upper, limit, provenance, coupling is None, source, mult, off, drive)


def _actuation_map(
    movable: Sequence[str], actuated: Sequence[str], sources: dict[str, tuple[str, float, float]]
) -> tuple[np.ndarray, np.ndarray]:
    S = np.zeros((len(movable), len(actuated)))
    offset = np.zeros(len(movable))
    col = {n: i for i, n in enumerate(actuated)}
    for row, name in enumerate(movable):
        if name in col:
            S[row, col[name]] = 1.0
        else:
            src, mult, off = sources[name]
            S[row, col[src]] = mult
            offset[row] = off
    return S, offset


def _fingers(
    doc: UrdfDoc, meta: dict[str, Any], sources: dict[str, tuple[str, float, float]]
) -> tuple[tuple[Finger, ...], str | None]:
    """The fingers and the name of the thumb (None: no thumb): from hand.toml's [[fingers]], else inferred."""
    parent_joint = {j.child: j for j in doc.joints}

    def chain_joints(links: tuple[str, ...], tip: str) -> tuple[str, ...]:
        out, link = [], tip
        stop = parent_joint[links[0]].parent if links and links[0] in parent_joint else None
        while link in parent_joint and link != stop:
            j = parent_joint[link]
            if j.type != "fixed":
                out.append(j.name)
            link = j.parent
        return tuple(reversed(out))

    if meta.get("fingers"):
        fingers = []
        for f in meta["fingers"]:
            for link in (*f["links"], f["tip_link"]):
                if link not in doc.links:
                    raise UrdfError(f"finger '{f['name']}': link '{link}' is not in the URDF", field=f["name"])
            links = tuple(f["links"])
            fingers.append(
                Finger(
                    f["name"],
                    links,
                    f["tip_link"],
                    chain_joints(links, f["tip_link"]),
                    tuple(f.get("tip_xyz", (0.0, 0.0, 0.0))),
                )
            )
        names = [f.name for f in fingers]
        thumb = meta.get("thumb", "thumb" if "thumb" in names else "")
        if thumb != "" and thumb not in names:
            raise UrdfError(
                f'hand.toml: thumb {thumb!r} is not a finger; fingers: {", ".join(names)} (or "" for none)',
                field="thumb",
            )
        return tuple(fingers), (thumb or None)
    return infer_fingers(doc, sources, thumb=meta.get("thumb"))


def _add_tip_frames(model: pin.Model, fingers: tuple[Finger, ...]) -> None:
    """A `<finger>/tip` operational frame at each fingertip point (a fresh Data is needed after)."""
    for f in fingers:
        tip = _link_frame(model, f.tip_link)
        parent = model.frames[tip]
        placement = parent.placement * pin.SE3(np.eye(3), np.asarray(f.tip_xyz, dtype=float))
        model.addFrame(pin.Frame(f"{f.name}/tip", parent.parentJoint, tip, placement, pin.FrameType.OP_FRAME))


def _collisions(
    doc: UrdfDoc, model: pin.Model, fingers: tuple[Finger, ...], problems: list[str]
) -> tuple[CollisionShape, ...]:
    owner: dict[str, tuple[str, int]] = {}
    for f in fingers:
        for k, link in enumerate(f.links):
            owner[link] = (f.name, k)
        owner.setdefault(f.tip_link, (f.name, len(f.links) - 1))
        for link in f.linkage_links:  # a gripper's knuckle: it moves with the finger's base
            owner.setdefault(link, (f.name, 0))
    parent_joint = {j.child: j for j in doc.joints}
    shapes = []
    for shape in doc.collisions:
        checkpoint()  # meshes are loaded and hulled here: the slow part of building a big hand
        finger, phalanx = _owner_of(shape.link, owner, parent_joint)
        if shape.kind == "mesh":
            assert shape.mesh_path is not None  # urdf._shape resolves the file of every mesh shape
            mesh = load_mesh_file(shape.mesh_path, shape.scale)
            geometry = convex_hull(mesh.vertices)
            if not mesh.is_convex:
                problems.append(
                    f"link '{shape.link}': mesh '{shape.mesh_path.name}' is not convex; contacts use its convex hull"
                )
        else:
            geometry = primitive(shape.kind, shape.size)
        T = np.array(shape.T_link_shape)
        shapes.append(
            CollisionShape(
                shape.link,
                _link_frame(model, shape.link),
                shape.kind,
                geometry,
                T,
                finger,
                phalanx,
                pin.SE3(T[:3, :3].copy(), T[:3, 3].copy()),
                bounding_radius(geometry),
            )
        )
    return tuple(shapes)


def _link_frame(model: pin.Model, link: str) -> int:
    """The BODY frame of a link (a joint may carry the same name: legal URDF)."""
    return int(model.getFrameId(link, pin.FrameType.BODY))


def _frame_ids(model: pin.Model) -> dict[str, int]:
    """Frame name -> id; where a joint and a link share a name, the link's (BODY) frame wins."""
    ids: dict[str, int] = {}
    for i, frame in enumerate(model.frames):
        if frame.name not in ids or frame.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            ids[frame.name] = i
    return ids


def _geometry_model(model: pin.Model, collisions: tuple[CollisionShape, ...]) -> pin.GeometryModel:
    """Pinocchio's collision model of the hand: geometry object i is `collisions[i]`."""
    geometry_model = pin.GeometryModel()
    frames = model.frames  # fetched once: each `model.frames` access copies the whole vector
    for i, c in enumerate(collisions):
        frame = frames[c.frame_id]
        geometry_model.addGeometryObject(
            pin.GeometryObject(
                f"{c.link}/{i}", frame.parentJoint, c.frame_id, frame.placement * c.M_frame_shape, c.geometry
            )
        )
    return geometry_model


def _owner_of(
    link: str | None, owner: dict[str, tuple[str, int]], parent_joint: dict[str, UrdfJoint]
) -> tuple[str | None, int | None]:
    while link is not None:
        if link in owner:
            return owner[link]
        link = parent_joint[link].parent if link in parent_joint else None
    return None, None


def _sensors(model: pin.Model, meta: dict[str, Any]) -> tuple[SensorSite, ...]:
    sites = []
    for s in meta.get("sensors", []):
        if not model.existFrame(s["link"], pin.FrameType.BODY):
            raise UrdfError(f"sensor '{s['name']}': link '{s['link']}' is not in the URDF", field=s["name"])
        T = np.eye(4)
        T[:3, 3] = s.get("xyz", (0.0, 0.0, 0.0))
        T[:3, :3] = rpy_matrix(np.asarray(s.get("rpy", (0.0, 0.0, 0.0)), dtype=float))
        size = s.get("size")
        if size is not None:
            half = np.asarray(size, dtype=float).reshape(-1)
            if half.shape != (3,) or not np.all(np.isfinite(half)) or not np.all((half > 0) & (half <= 0.1)):
                raise UrdfError(
                    f"sensor '{s['name']}': size must be three pad half-extents in (0, 0.1] m, got {size}",
                    field=s["name"],
                )
            size = (float(half[0]), float(half[1]), float(half[2]))
        sites.append(SensorSite(s["name"], s["link"], T, size))
    return tuple(sites)
