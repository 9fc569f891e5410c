"""HandModel: a URDF made into a Pinocchio model, coal collision shapes and an actuation map.

Couplings are folded in once, here, as a constant linear map from actuated coordinates to joint
coordinates: q_joints = S @ q_act + offset. Pinocchio's own mimic support refuses a mimic joint
that comes before its source; one map for every ordering keeps kinematics, statics and dynamics
on a single path (J_act = J @ S, tau_act = S.T @ tau, M_act = S.T @ M @ S).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from app.core.errors import InvalidInputError, UrdfError
from app.core.fingers import Finger, infer_fingers
from app.core.geometry import bounding_radius, convex_hull, load_mesh_file, primitive
from app.core.plausibility import Flag, hand_flags
from app.core.urdf import UrdfDoc, UrdfJoint, parse_urdf


@dataclass(frozen=True)
class JointInfo:
    """A movable joint, in Pinocchio's joint order."""

    name: str
    type: str  # revolute | prismatic
    lower: float  # rad (m for prismatic)
    upper: float
    effort_limit: float | None  # N·m (N); None = unknown
    effort_provenance: str
    actuated: bool  # an independent coordinate (False: follows `source`)
    source: str | None = None  # actuated joint it follows
    multiplier: float = 1.0
    offset: float = 0.0
    drive: str = "motor"  # motor | coupled | passive (metadata), or "motor"/"coupled" from the URDF


@dataclass(frozen=True)
class CollisionShape:
    """A collision geometry attached to a link: T_world_shape = T_world_link @ T_link_shape."""

    link: str
    frame_id: int  # Pinocchio frame of the link
    kind: str  # box | cylinder | sphere | capsule | mesh (convex hull)
    geometry: Any = field(repr=False)  # coal.CollisionGeometry
    T_link_shape: np.ndarray = field(repr=False)  # (4, 4)
    finger: str | None = None
    phalanx: int | None = None  # 0 = proximal moving link of its finger
    M_frame_shape: Any = field(default=None, repr=False)  # pin.SE3: shape pose in its link frame (= T_link_shape)
    radius: float = 0.0  # m, bounding sphere about the shape origin (culling)


@dataclass(frozen=True)
class SensorSite:
    """A sensor (e.g. pressure pad) frame on a link."""

    name: str
    link: str
    T_link_site: np.ndarray = field(repr=False)  # (4, 4)


@dataclass(frozen=True, eq=False)
class HandModel:
    """Everything the core knows about one hand. Immutable; create `pin.Data` per caller."""

    id: str
    title: str
    source: str  # where it comes from: a design document file name, or the URDF path
    urdf_path: Path | None
    model: Any = field(repr=False)  # pin.Model (fixed base, one coordinate per movable joint)
    joints: tuple[JointInfo, ...]  # movable joints in Pinocchio order (= joint coordinates)
    actuated_names: tuple[str, ...]  # the hand's actuated-joint order, used by every array
    S: np.ndarray = field(repr=False)  # (n_joints, n_act) actuation map
    offset: np.ndarray = field(repr=False)  # (n_joints,)
    fingers: tuple[Finger, ...] = ()
    collisions: tuple[CollisionShape, ...] = ()
    sensors: tuple[SensorSite, ...] = ()
    masses: dict[str, float] = field(default_factory=dict, repr=False)  # link -> kg
    problems: tuple[str, ...] = ()  # things a user should know (unknown limits, conversions)
    doc: UrdfDoc | None = field(default=None, repr=False)
    metadata: dict = field(default_factory=dict, repr=False)
    frame_ids: dict[str, int] = field(default_factory=dict, repr=False)  # every frame name -> Pinocchio id
    geometry_model: Any = field(default=None, repr=False)  # pin.GeometryModel: collisions[i] is object i
    thumb: str | None = None  # name of the finger that is the thumb (see app.core.fingers), None: no thumb
    flags: tuple[Flag, ...] = ()  # implausible values of the file (placeholder limits, inertias, mimic ranges)

    # ---- plausibility -------------------------------------------------------------------------------------------
    def flagged_joints(self, kind: str = "effort") -> set[str]:
        """Joints with a flag of `kind` (effort: a placeholder-like effort limit; mimic_range)."""
        return {f.joint for f in self.flags if f.kind == kind and f.joint is not None}

    def flags_for(self, name: str) -> tuple[Flag, ...]:
        """The flags about joint or link `name`."""
        return tuple(f for f in self.flags if name in (f.joint, f.link))

    # ---- sizes and limits in actuated order -------------------------------------------------
    @property
    def n_act(self) -> int:
        return len(self.actuated_names)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def joint(self, name: str) -> JointInfo:
        for j in self.joints:
            if j.name == name:
                return j
        raise InvalidInputError(f"joint '{name}' not found; available: {', '.join(self.joint_names)}", field=name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def _actuated(self, attr: str) -> np.ndarray:
        return np.array([getattr(self.joint(n), attr) for n in self.actuated_names], dtype=float)

    @property
    def lower(self) -> np.ndarray:
        return self._actuated("lower")

    @property
    def upper(self) -> np.ndarray:
        return self._actuated("upper")

    @property
    def torque_limits(self) -> np.ndarray:
        """(n_act,) motor torque limits, N·m; NaN where unknown."""
        return np.array([np.nan if (e := self.joint(n).effort_limit) is None else e for n in self.actuated_names])

    @property
    def q_neutral(self) -> np.ndarray:
        """Zero, clipped into the limits (actuated order)."""
        return np.clip(np.zeros(self.n_act), self.lower, self.upper)

    def finger(self, name: str) -> Finger:
        for f in self.fingers:
            if f.name == name:
                return f
        raise InvalidInputError(
            f"finger '{name}' not found; available: {', '.join(f.name for f in self.fingers)}", field=name
        )

    def frame_id(self, name: str) -> int:
        try:
            return self.frame_ids[name]
        except KeyError:
            names = sorted({f.name for f in self.model.frames if f.type == pin.FrameType.BODY})
            raise InvalidInputError(f"link '{name}' not found; available: {', '.join(names)}", field=name) from None

    # ---- coordinates --------------------------------------------------------------------------
    def check_q(self, q_act: np.ndarray, *, clip: bool = False) -> np.ndarray:
        """Validate an actuated configuration: length, finite; optionally clipped into the limits."""
        q = np.asarray(q_act, dtype=float).reshape(-1)
        if q.size != self.n_act:
            raise InvalidInputError(
                f"expected {self.n_act} actuated joint values ({', '.join(self.actuated_names)}), got {q.size}",
                field="q",
            )
        if not np.all(np.isfinite(q)):
            raise InvalidInputError("joint values must be finite numbers", field="q")
        return np.clip(q, self.lower, self.upper) if clip else q

    def q_from_names(self, values: dict[str, float], *, base: np.ndarray | None = None) -> np.ndarray:
        """Actuated configuration from {joint name: value}; unnamed joints keep `base` (default neutral)."""
        q = np.array(self.q_neutral if base is None else base, dtype=float)
        index = {n: i for i, n in enumerate(self.actuated_names)}
        for name, value in values.items():
            if name not in index:
                coupled = name in self.joint_names
                hint = " (it is coupled; set its source joint)" if coupled else ""
                raise InvalidInputError(
                    f"'{name}' is not an actuated joint{hint}; actuated: {', '.join(self.actuated_names)}", field=name
                )
            q[index[name]] = float(value)
        return self.check_q(q)

    def q_joints(self, q_act: np.ndarray) -> np.ndarray:
        """Every movable joint's coordinate (= Pinocchio q), couplings applied."""
        return self.S @ np.asarray(q_act, dtype=float) + self.offset

    def joint_values(self, q_act: np.ndarray) -> dict[str, float]:
        """{joint name: value} for every movable joint, couplings applied."""
        return dict(zip(self.joint_names, self.q_joints(q_act).tolist(), strict=True))

    def create_data(self) -> Any:
        return self.model.createData()


# ---- building ---------------------------------------------------------------------------------
def load_hand(
    source: str | bytes | Path,
    *,
    base_dir: Path | None = None,
    metadata: dict | None = None,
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


def _joint_info(j: UrdfJoint, coupling, meta: dict | None, problems: list[str]) -> JointInfo:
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


def _actuation_map(movable, actuated, sources) -> tuple[np.ndarray, np.ndarray]:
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


def _tree(doc: UrdfDoc) -> dict[str, list[UrdfJoint]]:
    children: dict[str, list[UrdfJoint]] = {link: [] for link in doc.links}
    for j in doc.joints:
        children[j.parent].append(j)
    return children


def _fingers(doc: UrdfDoc, meta: dict, sources: dict) -> tuple[tuple[Finger, ...], str | None]:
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
            raise UrdfError(f"hand.toml: thumb {thumb!r} is not a finger; fingers: {', '.join(names)} "
                            "(or \"\" for none)", field="thumb")
        return tuple(fingers), (thumb or None)
    return infer_fingers(doc, sources, thumb=meta.get("thumb"))


def _add_tip_frames(model, fingers: tuple[Finger, ...]) -> None:
    """A `<finger>/tip` operational frame at each fingertip point (a fresh Data is needed after)."""
    for f in fingers:
        tip = _link_frame(model, f.tip_link)
        parent = model.frames[tip]
        placement = parent.placement * pin.SE3(np.eye(3), np.asarray(f.tip_xyz, dtype=float))
        model.addFrame(pin.Frame(f"{f.name}/tip", parent.parentJoint, tip, placement, pin.FrameType.OP_FRAME))


def _collisions(doc: UrdfDoc, model, fingers: tuple[Finger, ...], problems: list[str]):
    owner = {}
    for f in fingers:
        for k, link in enumerate(f.links):
            owner[link] = (f.name, k)
        owner.setdefault(f.tip_link, (f.name, len(f.links) - 1))
        for link in f.linkage_links:  # a gripper's knuckle: it moves with the finger's base
            owner.setdefault(link, (f.name, 0))
    parent_joint = {j.child: j for j in doc.joints}
    shapes = []
    for shape in doc.collisions:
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


def _link_frame(model, link: str) -> int:
    """The BODY frame of a link (a joint may carry the same name: legal URDF)."""
    return int(model.getFrameId(link, pin.FrameType.BODY))


def _frame_ids(model) -> dict[str, int]:
    """Frame name -> id; where a joint and a link share a name, the link's (BODY) frame wins."""
    ids: dict[str, int] = {}
    for i, frame in enumerate(model.frames):
        if frame.name not in ids or frame.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            ids[frame.name] = i
    return ids


def _geometry_model(model, collisions: tuple[CollisionShape, ...]):
    """Pinocchio's collision model of the hand: geometry object i is `collisions[i]`."""
    geometry_model = pin.GeometryModel()
    for i, c in enumerate(collisions):
        frame = model.frames[c.frame_id]
        geometry_model.addGeometryObject(
            pin.GeometryObject(
                f"{c.link}/{i}", frame.parentJoint, c.frame_id, frame.placement * c.M_frame_shape, c.geometry
            )
        )
    return geometry_model


def _owner_of(link, owner, parent_joint):
    while link is not None:
        if link in owner:
            return owner[link]
        link = parent_joint[link].parent if link in parent_joint else None
    return None, None


def _sensors(model, meta: dict) -> tuple[SensorSite, ...]:
    from app.core.urdf import rpy_matrix

    sites = []
    for s in meta.get("sensors", []):
        if not model.existFrame(s["link"], pin.FrameType.BODY):
            raise UrdfError(f"sensor '{s['name']}': link '{s['link']}' is not in the URDF", field=s["name"])
        T = np.eye(4)
        T[:3, 3] = s.get("xyz", (0.0, 0.0, 0.0))
        T[:3, :3] = rpy_matrix(np.asarray(s.get("rpy", (0.0, 0.0, 0.0)), dtype=float))
        sites.append(SensorSite(s["name"], s["link"], T))
    return tuple(sites)
