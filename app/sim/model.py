"""HandModel + GraspObject -> an MjModel, built as an `MjSpec` in code (never by re-reading the URDF differently).

One model, two engines: the bodies are the URDF's links (fixed links kept as bodies: `fusestatic` off, so palm and
fingertip frames survive), placed by the same joint origins Pinocchio uses, with the URDF's masses and inertias.
Collision geoms are the hand's own `CollisionShape`s (the coal shapes the static pipeline queries: boxes,
cylinders, capsules, spheres, convex hulls of meshes). Couplings of the actuation map (q_c = m q_s + o) become
joint equality constraints. Hand geoms collide with the object only (contype 1 / conaffinity 0 on the hand,
1 / 1 on the object), unless `SimSettings.hand_collisions`. The object is a free body with its mass and inertia.

A linkage transmission (hand.toml `[[linkages]]`) is built as its mechanism by `app.sim.linkages`: loop bodies and
`connect` equalities, the passive joints' springs and stops; the motor is actuated, the passive joints are not.

Per actuated joint one actuator: a torque motor (ctrl = N·m, clipped to ± the torque limit) or a position servo
(ctrl = target rad; gain kp N·m/rad, damping kv N·m·s/rad, force clipped to ± the limit).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import coal
import mujoco
import numpy as np

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.rotations import wxyz_from_matrices
from app.sim.linkages import LoopJoints, add_linkages, loop_joints
from app.sim.sensors import SensorSettings, add_pads
from app.sim.settings import SimSettings

OBJECT_BODY = "object"
FIXTURE = "object/fixture"  # the weld holding the object until a lift (SimModel.fixture_eq)
MIN_MASS = 1e-6  # kg: MuJoCo refuses a moving body without mass; such a link gets this (and a warning)
MIN_INERTIA = 1e-12  # kg·m²
_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
_CONES = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}


@dataclass(frozen=True)
class Actuation:
    """How each actuated joint is driven (the hand's actuated order)."""

    servo: tuple[bool, ...]  # (n_act,) True: position servo, False: torque motor
    kp: np.ndarray  # (n_act,) N·m/rad, servo gain (unused for motors)
    kv: np.ndarray  # (n_act,) N·m·s/rad, servo damping
    limits: np.ndarray  # (n_act,) N·m, torque limit of each motor (the hand's, or the default where unknown)


@dataclass(frozen=True, eq=False)
class SimModel:
    """A compiled MuJoCo model and the index maps from our names into it."""

    model: Any = field(repr=False)  # mujoco.MjModel
    hand: HandModel = field(repr=False)
    obj: GraspObject | None = field(repr=False)
    actuation: Actuation
    qpos_joint: np.ndarray  # (n_joints,) qpos address of each hand joint, Pinocchio order
    dof_joint: np.ndarray  # (n_joints,) dof address of each hand joint
    act_joint: np.ndarray  # (n_act,) index into the hand joints of each actuated joint
    object_body: int  # body id of the object (-1 without one)
    object_qpos: int  # qpos address of the object's free joint (-1 without one)
    object_dof: int
    palm_body: int  # body id of the hand's root link
    geom_link: tuple[str | None, ...]  # per geom: the hand link it belongs to (None: the object)
    geom_finger: tuple[str | None, ...]
    geom_phalanx: tuple[int | None, ...]
    links: tuple[str, ...]  # links that carry a collision geom, in order; per-link force sums use this order
    geom_link_index: np.ndarray  # (ngeom,) index into `links`, -1 for the object
    warnings: tuple[str, ...] = ()
    sensor_sites: tuple[str, ...] = ()  # hand sensor sites with a pad and a touch sensor (sensordata order)
    sensor_adr: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # (n_sites,) sensordata index
    fixture_eq: int = -1  # equality id of the weld holding the object until a lift (-1: none)
    loops: tuple[LoopJoints, ...] = ()  # linkage fingers' loop hinges (app.sim.linkages.set_loops fills them)


def actuation_for(
    hand: HandModel,
    servo: tuple[bool, ...] | None = None,
    kp: float | np.ndarray = 0.0,
    kv: float | np.ndarray = 0.0,
    settings: SimSettings | None = None,
) -> tuple[Actuation, tuple[str, ...]]:
    """An Actuation (torque limits filled in) and the warnings about limits that were unknown."""
    settings = settings or SimSettings()
    servo = tuple(servo) if servo is not None else (False,) * hand.n_act
    if len(servo) != hand.n_act:
        raise InvalidInputError(f"need one drive mode per actuated joint ({hand.n_act}), got {len(servo)}")
    limits = hand.torque_limits.copy()
    unknown = [n for n, x in zip(hand.actuated_names, limits, strict=True) if not np.isfinite(x)]
    limits[~np.isfinite(limits)] = settings.default_torque_limit
    warnings: tuple[str, ...] = ()
    if unknown:
        warnings = (
            f"torque limit unknown for {', '.join(unknown)}: the simulation assumed "
            f"{settings.default_torque_limit:g} N·m (SimSettings.default_torque_limit)",
        )
    kp_a = np.broadcast_to(np.asarray(kp, dtype=float), (hand.n_act,)).copy()
    kv_a = np.broadcast_to(np.asarray(kv, dtype=float), (hand.n_act,)).copy()
    return Actuation(servo, kp_a, kv_a, limits), warnings


def build_model(
    hand: HandModel,
    obj: GraspObject | None = None,
    settings: SimSettings | None = None,
    actuation: Actuation | None = None,
    *,
    T_world_hand: np.ndarray | None = None,
    gravity: np.ndarray | tuple[float, float, float] = (0.0, 0.0, -9.81),
    sensors: SensorSettings | None = None,
    fixture: bool = False,
) -> SimModel:
    """Compile the MuJoCo model of `hand` (its base at `T_world_hand`) and `obj` (a free body at its pose);
    with `sensors`, a pad and a touch sensor at each of the hand's sensor sites (app.sim.sensors); with
    `fixture`, a soft weld holding the object near its pose (a holder: `SimSettings.fixture_solref`) until the run
    switches it off (a lift)."""
    settings = settings or SimSettings()
    warnings: list[str] = []
    if actuation is None:
        actuation, notes = actuation_for(hand, settings=settings)
        warnings += notes
    if hand.doc is None:
        raise InvalidInputError(f"hand '{hand.id}' has no URDF document to build a simulation model from")
    spec = mujoco.MjSpec()
    spec.modelname = hand.id
    _options(spec, settings, gravity)
    bodies = _hand_bodies(
        spec, hand, np.eye(4) if T_world_hand is None else np.asarray(T_world_hand), settings, warnings
    )
    _hand_geoms(spec, hand, bodies, settings)
    _couplings(spec, hand, settings)
    targets = add_linkages(spec, hand, bodies, settings, warnings)
    _actuators(spec, hand, actuation, targets)
    sites = add_pads(spec, hand, bodies, sensors) if sensors is not None else ()
    if obj is not None:
        _object(spec, obj, settings, warnings)
        if fixture:
            spec.add_equality(
                type=mujoco.mjtEq.mjEQ_WELD,
                name=FIXTURE,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=OBJECT_BODY,
                data=np.r_[np.zeros(10), 1.0, 0.0],  # anchor, relpose 0: from the model's pose; torquescale 1
                solref=list(settings.fixture_solref),
            )
    try:
        model = spec.compile()
    except ValueError as exc:
        raise InvalidInputError(f"MuJoCo could not compile hand '{hand.id}': {exc}") from None
    sim = replace(_indexed(model, hand, obj, actuation, tuple(warnings)), loops=loop_joints(model, hand))
    if fixture and obj is not None:
        sim = replace(sim, fixture_eq=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, FIXTURE))
    if not sites:
        return sim
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"touch/{n}") for n in sites]
    adr = np.array([model.sensor_adr[i] for i in ids], dtype=int)
    return replace(sim, sensor_sites=sites, sensor_adr=adr)


def _options(spec: Any, settings: SimSettings, gravity: Any) -> None:
    spec.compiler.fusestatic = False
    spec.compiler.degree = False  # joint ranges in rad (MJCF defaults to degrees)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = settings.timestep
    opt.gravity = np.asarray(gravity, dtype=float)
    if settings.integrator not in _INTEGRATORS or settings.cone not in _CONES:
        raise InvalidInputError(
            f"integrator must be one of {', '.join(_INTEGRATORS)} and cone one of {', '.join(_CONES)}; "
            f"got {settings.integrator!r}, {settings.cone!r}"
        )
    if settings.contact_condim not in (3, 4) or not (
        np.isfinite(settings.torsional_friction) and settings.torsional_friction >= 0
    ):
        raise InvalidInputError(
            f"contact_condim must be 3 or 4 and torsional_friction a length >= 0 m; got {settings.contact_condim}, "
            f"{settings.torsional_friction}"
        )
    opt.integrator = _INTEGRATORS[settings.integrator]
    opt.cone = _CONES[settings.cone]
    opt.impratio = settings.impratio
    opt.iterations = settings.iterations
    opt.tolerance = settings.tolerance
    opt.noslip_iterations = settings.noslip_iterations
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON


def _pos_quat(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(T[:3, 3], dtype=float).copy(), wxyz_from_matrices(T[:3, :3])[0]


def _hand_bodies(
    spec: Any, hand: HandModel, T_world_hand: np.ndarray, settings: SimSettings, warnings: list[str]
) -> dict[str, Any]:
    """One body per URDF link, parents first; a movable joint at the child link's origin (URDF convention)."""
    doc = hand.doc
    assert doc is not None  # build_model checks it
    children: dict[str, list[Any]] = {link: [] for link in doc.links}
    for j in doc.joints:
        children[j.parent].append(j)
    pos, quat = _pos_quat(T_world_hand)
    bodies = {doc.root_link: spec.worldbody.add_body(name=doc.root_link, pos=pos, quat=quat)}
    stack = [doc.root_link]
    massless: list[str] = []
    jointed = {j.child for j in doc.joints if j.type != "fixed"}
    while stack:
        link = stack.pop()
        for j in children[link]:
            pos, quat = _pos_quat(j.origin)
            body = bodies[link].add_body(name=j.child, pos=pos, quat=quat)
            bodies[j.child] = body
            if j.type != "fixed":
                kind = mujoco.mjtJoint.mjJNT_HINGE if j.type == "revolute" else mujoco.mjtJoint.mjJNT_SLIDE
                body.add_joint(
                    name=j.name,
                    type=kind,
                    axis=np.asarray(j.axis, dtype=float),
                    range=[j.lower, j.upper],
                    solref_limit=list(settings.limit_solref),
                    solimp_limit=list(settings.limit_solimp),
                    damping=settings.joint_damping,
                    actgravcomp=settings.gravity_compensation,
                )
            stack.append(j.child)
    for link, body in bodies.items():
        body.gravcomp = 1.0 if settings.gravity_compensation and link != doc.root_link else 0.0
        inertial = doc.inertials.get(link)
        mass = inertial.mass if inertial is not None else 0.0
        moving = link in jointed  # MuJoCo needs mass on a body with a joint (a fixed child may have none)
        if moving and mass <= MIN_MASS:
            massless.append(link)
        body.explicitinertial = True
        if inertial is None or mass <= 0.0:
            body.mass = MIN_MASS if moving else 0.0
            body.inertia = np.full(3, MIN_INERTIA if moving else 0.0)
            continue
        body.mass = mass
        body.ipos, body.iquat = _pos_quat(inertial.T_link_com)
        inertia = np.asarray(inertial.inertia, dtype=float)
        body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    if massless:
        warnings.append(
            f"{len(massless)} moving link(s) without mass were given {MIN_MASS:g} kg so MuJoCo can move them: "
            + ", ".join(massless[:6])
        )
    return bodies


def _geom_shape(geometry: Any) -> tuple[Any, np.ndarray, np.ndarray | None]:
    """(MuJoCo geom type, size, hull vertices or None) of a coal shape (cylinders and capsules along z)."""
    if isinstance(geometry, coal.Box):
        return mujoco.mjtGeom.mjGEOM_BOX, np.asarray(geometry.halfSide, dtype=float), None
    if isinstance(geometry, coal.Sphere):
        return mujoco.mjtGeom.mjGEOM_SPHERE, np.array([geometry.radius, 0, 0]), None
    if isinstance(geometry, coal.Cylinder):
        return mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([geometry.radius, geometry.halfLength, 0]), None
    if isinstance(geometry, coal.Capsule):
        return mujoco.mjtGeom.mjGEOM_CAPSULE, np.array([geometry.radius, geometry.halfLength, 0]), None
    if isinstance(geometry, coal.ConvexBase):
        points = np.array([geometry.points(i) for i in range(geometry.num_points)], dtype=float)
        return mujoco.mjtGeom.mjGEOM_MESH, np.zeros(3), points
    raise InvalidInputError(f"no MuJoCo geom for collision shape {type(geometry).__name__}")


def _add_geom(spec: Any, body: Any, name: str, geometry: Any, T: np.ndarray, **attrs: Any) -> Any:
    kind, size, points = _geom_shape(geometry)
    pos, quat = _pos_quat(T)
    geom = body.add_geom(name=name, type=kind, pos=pos, quat=quat, **attrs)
    if points is not None:
        spec.add_mesh(name=f"{name}/hull", uservert=points.reshape(-1))
        geom.meshname = f"{name}/hull"
    else:
        geom.size = size
    return geom


def _hand_geoms(spec: Any, hand: HandModel, bodies: dict[str, Any], settings: SimSettings) -> None:
    """The hand's collision shapes; they collide with each other only if the settings or the hand ask for it
    (hand.toml `[simulation] hand_collisions = true`)."""
    asks = hand.metadata.get("simulation", {}).get("hand_collisions", False) is True
    conaffinity = 1 if settings.hand_collisions or asks else 0
    for i, c in enumerate(hand.collisions):
        _add_geom(
            spec,
            bodies[c.link],
            f"{c.link}/{i}",
            c.geometry,
            np.asarray(c.T_link_shape),
            contype=1,
            conaffinity=conaffinity,
            condim=3,
            margin=0.0,
            solref=list(settings.contact_solref),
            solimp=list(settings.contact_solimp),
            friction=[0.0, 0.0, 0.0],  # the object's friction applies (MuJoCo takes the larger of the pair)
        )


def _couplings(spec: Any, hand: HandModel, settings: SimSettings) -> None:
    for j in hand.joints:
        if j.actuated or j.source is None:
            continue
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_JOINT,
            name=f"couple/{j.name}",
            name1=j.name,
            name2=j.source,
            data=np.array([j.offset, j.multiplier, *([0.0] * 10)]),
            solref=list(settings.equality_solref),
            solimp=list(settings.equality_solimp),
        )


def _actuators(spec: Any, hand: HandModel, actuation: Actuation, targets: dict[str, str | None]) -> None:
    """One actuator per coordinate, on its joint or where `targets` moves it (a linkage finger's motor); a
    coordinate `targets` maps to None (a passive joint) keeps an inert slot: no gain, no force."""
    for k, name in enumerate(hand.actuated_names):
        limit = float(actuation.limits[k])
        target = targets.get(name, name)
        act = spec.add_actuator(name=name, target=target or name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        if target is None:
            act.set_to_motor()
            act.gainprm[0] = 0.0
            act.ctrllimited = False
            continue
        if actuation.servo[k]:
            act.set_to_position(kp=float(actuation.kp[k]), kv=float(actuation.kv[k]))
            act.ctrllimited = False  # a target past a limit or inside the object: the servo pushes, clipped below
        else:
            act.set_to_motor()
            act.ctrlrange = [-limit, limit]
            act.ctrllimited = True
        act.forcerange = [-limit, limit]
        act.forcelimited = True


def _object(spec: Any, obj: GraspObject, settings: SimSettings, warnings: list[str]) -> None:
    pos, quat = _pos_quat(obj.T_world_object)
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=pos, quat=quat)
    body.add_freejoint(name=f"{OBJECT_BODY}/free")
    body.explicitinertial = True
    body.mass = obj.mass
    body.ipos = obj.com_object
    inertia = obj.inertia_object
    if inertia is None:  # an open mesh: its hull's inertia at the object's mass
        assert obj.mesh is not None
        hull = obj.mesh.convex_hull
        inertia = np.asarray(hull.moment_inertia, dtype=float) * (obj.mass / float(hull.volume))
        warnings.append("the object mesh is not watertight: its inertia is its convex hull's")
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    _add_geom(
        spec,
        body,
        f"{OBJECT_BODY}/geom",
        obj.geometry,
        np.eye(4),
        contype=1,
        conaffinity=1,
        condim=settings.contact_condim,  # MuJoCo takes the larger condim of a pair: the object's decides
        margin=0.0,
        solref=list(settings.contact_solref),
        solimp=list(settings.contact_solimp),
        friction=[obj.mu, settings.torsional_friction, 0.0],
    )


def _indexed(
    model: Any, hand: HandModel, obj: GraspObject | None, actuation: Actuation, warnings: tuple[str, ...]
) -> SimModel:
    jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in hand.joints]
    qpos = np.array([model.jnt_qposadr[i] for i in jid], dtype=int)
    dof = np.array([model.jnt_dofadr[i] for i in jid], dtype=int)
    names = hand.joint_names
    act_joint = np.array([names.index(n) for n in hand.actuated_names], dtype=int)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY) if obj is not None else -1
    free = model.body_jntadr[body] if body >= 0 else -1
    by_link = {c.link: c for c in hand.collisions}
    geom_link, geom_finger, geom_phalanx = [], [], []
    for g in range(model.ngeom):
        link = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
        shape = by_link.get(link) if link != OBJECT_BODY else None
        geom_link.append(None if link == OBJECT_BODY else link)
        geom_finger.append(shape.finger if shape else None)
        geom_phalanx.append(shape.phalanx if shape else None)
    links = tuple(dict.fromkeys(x for x in geom_link if x is not None))
    index = np.array([links.index(x) if x is not None else -1 for x in geom_link], dtype=int)
    return SimModel(
        model=model,
        hand=hand,
        obj=obj,
        actuation=actuation,
        qpos_joint=qpos,
        dof_joint=dof,
        act_joint=act_joint,
        object_body=body,
        object_qpos=int(model.jnt_qposadr[free]) if free >= 0 else -1,
        object_dof=int(model.jnt_dofadr[free]) if free >= 0 else -1,
        palm_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, hand.doc.root_link if hand.doc else ""),
        geom_link=tuple(geom_link),
        geom_finger=tuple(geom_finger),
        geom_phalanx=tuple(geom_phalanx),
        links=links,
        geom_link_index=index,
        warnings=warnings,
    )
