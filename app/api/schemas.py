"""Pydantic models of the REST API: every request and response body, each field with its unit.

SI units throughout (m, kg, s, N, N·m, rad); quaternions are (w, x, y, z). Request models refuse unknown
fields and non-finite numbers (`NaN`, `Infinity`, which Python clients can send); response numbers that
are undefined (an unknown torque limit, an unbounded payload) are `null`.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic.config import JsonDict

from app.core import analyses, defaults

QUAT_TOLERANCE = 1e-6  # | ||q|| - 1 | above this is refused
MAX_NAMES = 512  # joints named in one request (a hand upload has at most HANDBENCH_MAX_JOINTS joints)
MAX_FINGERS = 32  # fingers named in one request

# Bounded numbers: beyond these magnitudes a request is a mistake, and the solvers would overflow.
Finite = Annotated[float, Field(allow_inf_nan=False, ge=-1e6, le=1e6)]
Length = Annotated[float, Field(allow_inf_nan=False, ge=-1e3, le=1e3)]
Angle = Annotated[float, Field(allow_inf_nan=False, ge=-1e3, le=1e3)]
Vec3 = Annotated[list[Length], Field(min_length=3, max_length=3)]
Direction = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Quat = Annotated[list[Annotated[float, Field(allow_inf_nan=False, ge=-2, le=2)]], Field(min_length=4, max_length=4)]
Wrench = Annotated[list[Finite], Field(min_length=6, max_length=6)]
Name = Annotated[str, Field(min_length=1, max_length=200)]
JointValues = Annotated[
    dict[Name, Angle],
    Field(
        max_length=MAX_NAMES,
        description="values by actuated joint name: rad (revolute) or m (prismatic); unnamed joints keep "
        "their neutral value",
    ),
]


class In(BaseModel):
    """Base of request bodies: unknown fields and NaN / inf refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Out(BaseModel):
    """Base of response bodies."""

    model_config = ConfigDict(allow_inf_nan=False)


# ---- shared ---------------------------------------------------------------------------------------


class Pose(In):
    """A rigid placement: position (m) and unit quaternion (w, x, y, z)."""

    position: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="m, [x, y, z]")
    quaternion: Quat = Field(
        default_factory=lambda: [1.0, 0.0, 0.0, 0.0],
        description=f"orientation [w, x, y, z], unit norm within {QUAT_TOLERANCE:g}",
    )

    @field_validator("quaternion")
    @classmethod
    def _unit(cls, q: list[float]) -> list[float]:
        norm = math.sqrt(sum(c * c for c in q))
        if abs(norm - 1.0) > QUAT_TOLERANCE:
            raise ValueError(f"quaternion [w, x, y, z] must have unit norm (within {QUAT_TOLERANCE:g}), got {norm:.9g}")
        return q


class FramePose(Out):
    """Where a frame is: position (m) and orientation quaternion (w, x, y, z)."""

    position: list[float] = Field(description="m, [x, y, z]")
    quaternion: list[float] = Field(description="[w, x, y, z]")


# ---- hands ----------------------------------------------------------------------------------------


class HandSummary(Out):
    """One hand of the library or the uploads."""

    id: str = Field(description="hand id used in every /hands/{hand_id} path and in grasp plans")
    title: str = Field(description="human-readable name")
    source: str = Field(description="design document the hand comes from, or 'upload: <file name>'")
    origin: Literal["library", "upload"] = Field(description="library hands are read-only; uploads can be deleted")
    fingers: list[str] = Field(description="finger names")
    joint_count: int = Field(description="movable joints, coupled ones included")
    actuated_count: int = Field(description="independent (actuated) joint coordinates")


class HandFlag(Out):
    """An implausible value of the hand file (flagged, not refused): see app.core.plausibility."""

    kind: Literal["effort", "inertia", "mass", "mimic_range"] = Field(
        description="effort: an effort limit pushing more than the plausible fingertip force at its largest lever; "
        "inertia: principal moments no body of the link's mass and size can have; mass: a massless "
        "link with inertia; mimic_range: a coupled joint its source's range drives past its limits"
    )
    joint: str | None = Field(description="the joint it is about (effort, mimic_range), else null")
    link: str | None = Field(description="the link it is about (inertia, mass), else null")
    value: float = Field(description="what was found, in `unit` (N at the lever, kg·m², rad or m past the limit)")
    limit: float = Field(description="the threshold it passes, in `unit`")
    unit: str = Field(description="N, kg·m², rad or m")
    message: str = Field(description="one sentence: the value, the criterion and what it makes meaningless")


class HandUploaded(HandSummary):
    """Answer to an upload: the new hand, and what its file holds that a user should know."""

    problems: list[str] = Field(description="what a user should know (unknown limits, assumptions)")
    flags: list[HandFlag] = Field(description="implausible values of the file (placeholder limits, mimic ranges)")


class HandList(Out):
    """Every hand."""

    hands: list[HandSummary] = Field(description="library hands sorted by id, then uploads")


class Coupling(Out):
    """A coupled joint follows its source: q = multiplier * q_source + offset."""

    source: str = Field(description="actuated joint this joint follows")
    multiplier: float = Field(description="dimensionless (rad/rad)")
    offset: float = Field(description="rad (m for prismatic)")


class Closing(Out):
    """Which way closing the hand moves an actuated joint, and the evidence (app.core.closing)."""

    direction: Literal[-1, 0, 1] = Field(description="+1 raises the joint value, -1 lowers it, 0 held (not flexion)")
    evidence: Literal["hand.toml", "geometry", "joint range", "ambiguous", "held"] = Field(
        description="hand.toml states it; geometry (fingertip motion toward the other fingertips); the joint "
        "range's asymmetry; ambiguous (closing tries both ways); held (spread, abduction, wrist)"
    )


class JointInfo(Out):
    """One movable joint."""

    name: str = Field(description="joint name")
    type: Literal["revolute", "prismatic"] = Field(description="revolute (rad, N·m) or prismatic (m, N)")
    lower: float = Field(description="lower limit, rad (m for prismatic)")
    upper: float = Field(description="upper limit, rad (m for prismatic)")
    effort_limit: float | Literal["unknown"] = Field(description="N·m (N for prismatic), or 'unknown'")
    effort_provenance: str = Field(description="where the effort limit comes from")
    actuated: bool = Field(description="an independent coordinate; false: coupled, see `coupling`")
    drive: str = Field(description="motor, coupled or passive")
    coupling: Coupling | None = Field(description="for coupled joints: how the joint follows its source")
    closing: Closing | None = Field(description="for actuated joints: which way closing the hand moves it")


class FingerInfo(Out):
    """One finger."""

    name: str = Field(description="finger name")
    links: list[str] = Field(description="moving links from base to tip")
    joints: list[str] = Field(description="movable joints along the chain, base to tip")
    tip_link: str = Field(description="link carrying the fingertip")
    tip_frame: str = Field(description="name of the fingertip frame ('<finger>/tip'), usable as a link name")
    tip_offset: list[float] = Field(description="m, fingertip point in the tip link's frame")
    linkage_links: list[str] = Field(
        description="moving links of one-joint branches driven with this finger (a gripper's inner knuckle)"
    )


class SensorInfo(Out):
    """A sensor site (e.g. a pressure pad) on a link."""

    name: str = Field(description="sensor name")
    link: str = Field(description="link carrying the sensor")
    pose: FramePose = Field(description="placement in the link's frame")
    pad_half_size: list[float] = Field(
        description="m, the simulated pad's box half-extents in the site frame (hand.toml `size`, else the default)"
    )


class HandDetail(Out):
    """A hand in full."""

    id: str = Field(description="hand id")
    title: str = Field(description="human-readable name")
    source: str = Field(description="design document, or 'upload: <file name>'")
    origin: Literal["library", "upload"] = Field(description="library hands are read-only; uploads can be deleted")
    actuated_joints: list[str] = Field(description="the hand's actuated-joint order, used by every array")
    joints: list[JointInfo] = Field(description="movable joints, coupled ones included")
    fingers: list[FingerInfo] = Field(description="fingers, each base to tip")
    sensors: list[SensorInfo] = Field(description="sensor sites")
    torque_limits: dict[str, float | Literal["unknown"]] = Field(description="N·m by actuated joint, or 'unknown'")
    links: list[str] = Field(description="every link name")
    problems: list[str] = Field(description="what a user should know (unknown limits, assumptions)")
    flags: list[HandFlag] = Field(description="implausible values of the file (placeholder limits, mimic ranges)")
    thumb: str | None = Field(description="name of the finger that is the thumb, null: none found")
    grasp_presets: list[GraspPresetInfo] = Field(
        description="the design document's objects placed in the open hand, each with its load case"
    )


# ---- kinematics, statics, dynamics, IK --------------------------------------------------------------


class KinematicsRequest(In):
    """A configuration to evaluate."""

    model_config = ConfigDict(json_schema_extra={"examples": [{"q": {"index_mcp": 0.4, "index_pip": 0.3}}]})

    q: JointValues = Field(default_factory=dict)
    hand_pose: Pose = Field(default_factory=Pose, description="the hand base in the world; default identity")


class KinematicsResponse(Out):
    """Poses in the world frame (= the hand base frame for the identity hand pose)."""

    q: dict[str, float] = Field(description="every movable joint's value (rad or m), couplings applied")
    links: dict[str, FramePose] = Field(description="pose of every link frame")
    fingertips: dict[str, FramePose] = Field(description="pose of every fingertip frame, by finger")


class PointLoad(In):
    """A force applied by the hand at a point rigidly attached to a link."""

    link: Name = Field(description="link name (or a fingertip frame '<finger>/tip')")
    point: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0], description="m, point in the link's frame")
    force: Direction = Field(description="N, the force the point exerts, hand base frame")


class FingerTorques(In):
    """Joint torques of one finger's motors."""

    finger: Name = Field(description="finger name (GET /hands/{hand_id})")
    torques: dict[Name, Finite] = Field(
        max_length=MAX_NAMES, description="N·m by actuated joint of the finger; unnamed joints 0"
    )


class StaticsRequest(In):
    """Give `load` (force -> joint torques, tau = J^T F) or `finger_torques` (torques -> tip force)."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"q": {"index_mcp": 0.5, "index_pip": 0.4}, "load": {"link": "index/tip", "force": [0.0, 0.0, -1.0]}},
                {
                    "q": {"index_mcp": 0.5, "index_pip": 0.4},
                    "finger_torques": {"finger": "index", "torques": {"index_pip": 0.1}},
                },
            ]
        }
    )

    q: JointValues = Field(default_factory=dict)
    load: PointLoad | None = Field(None, description="a force at a point of a link -> joint torques")
    finger_torques: FingerTorques | None = Field(None, description="a finger's joint torques -> fingertip force")

    @model_validator(mode="after")
    def _one(self) -> StaticsRequest:
        if (self.load is None) == (self.finger_torques is None):
            raise ValueError("give exactly one of 'load' (a force at a point) or 'finger_torques'")
        return self


class TipForce(Out):
    """F = (J^T)^+ tau for one finger."""

    finger: str = Field(description="finger name")
    force: list[float] = Field(description="N, fingertip force, hand base frame")
    magnitude: float = Field(description="N")
    residual: dict[str, float] = Field(description="N·m, J^T F - tau by joint: torque no tip force balances")
    sigma_min: float = Field(description="m, smallest singular value of the tip Jacobian")
    condition: float | None = Field(description="sigma_max / sigma_min, null when singular (infinite)")
    singular: bool = Field(description="the Jacobian is singular: the tip force is not determined")


class StaticsResponse(Out):
    """The answer to the one question asked."""

    joint_torques: dict[str, float] | None = Field(description="N·m by actuated joint (for `load`)")
    point: list[float] | None = Field(description="m, where the load acts, hand base frame (for `load`)")
    tip_force: TipForce | None = Field(description="for `finger_torques`")


class TrajectoryRequest(In):
    """Sampled joint trajectory: T samples of positions, velocities and accelerations."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "joint_names": [
                        "index_mcp",
                        "index_pip",
                        "index_dip",
                        "middle_mcp",
                        "middle_pip",
                        "middle_dip",
                        "thumb_mcp",
                        "thumb_pip",
                        "thumb_dip",
                        "wrist",
                    ],
                    "q": [[0.1] * 10, [0.2] * 10],
                    "v": [[0.5] * 10, [0.5] * 10],
                    "a": [[0.0] * 10, [1.0] * 10],
                }
            ]
        }
    )

    joint_names: list[Name] | None = Field(
        None,
        max_length=MAX_NAMES,
        description="column order, a permutation of the actuated joints; default the hand's actuated order",
    )
    q: list[list[Finite]] = Field(description="(T, n) rad (m)")
    v: list[list[Finite]] = Field(description="(T, n) rad/s (m/s)")
    a: list[list[Finite]] = Field(description="(T, n) rad/s^2 (m/s^2)")
    gravity: Vec3 = Field(default=list(defaults.GRAVITY), description="m/s^2, hand base frame")


class InverseDynamicsResponse(Out):
    """Motor torques along the trajectory."""

    joint_names: list[str] = Field(description="column order")
    torques: list[list[float]] = Field(description="(T, n) N·m (N) per sample per joint")


class IkCoupling(In):
    """An extra coupling for this solve: q_joint = ratio * q_source (e.g. θ4 = 2/3 θ3 on dhmn5)."""

    joint: Name = Field(description="actuated joint that follows")
    source: Name = Field(description="actuated joint it follows")
    ratio: Finite = Field(description="dimensionless")


class IkRequest(In):
    """Place a fingertip at a target point."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "finger": "index",
                    "target": [0.02, 0.0, 0.15],
                    "coupling": [{"joint": "index_dip", "source": "index_pip", "ratio": 0.6666666666666666}],
                }
            ]
        }
    )

    finger: Name = Field(description="finger whose tip is placed")
    target: Vec3 = Field(description="m, fingertip target, hand base frame")
    q0: JointValues = Field(default_factory=dict)
    coupling: list[IkCoupling] = Field(
        default_factory=list, max_length=16, description="extra couplings for this solve only"
    )
    tolerance: float = Field(1e-7, gt=0, le=1e-2, allow_inf_nan=False, description="m, accepted tip error")


class IkResponse(Out):
    """A configuration that reaches the target."""

    q: dict[str, float] = Field(description="rad (m) by actuated joint")
    joints: dict[str, float] = Field(description="every movable joint, couplings applied")
    tip: list[float] = Field(description="m, reached fingertip point, hand base frame")
    error: float = Field(description="m, distance from the target")


# ---- objects ----------------------------------------------------------------------------------------


class ObjectInfo(Out):
    """A preset or an uploaded mesh."""

    id: str = Field(description="preset name or uploaded mesh id")
    origin: Literal["preset", "upload"] = Field(description="presets are read-only; uploads can be deleted")
    kind: str = Field(description="sphere, cylinder, box, capsule or mesh")
    size: list[float] = Field(
        description="m: sphere (r), cylinder / capsule (r, length), box (x, y, z), mesh: bounding-box extents"
    )
    mass: float | None = Field(description="kg (presets; null for uploads: give it per plan)")
    mu: float | None = Field(description="friction coefficient (presets)")
    faces: int | None = Field(description="triangles (meshes)")
    watertight: bool | None = Field(description="closed surface (meshes): density can give a mass")
    provenance: str = Field(description="where the numbers come from")


class ObjectList(Out):
    """Presets, then uploads."""

    objects: list[ObjectInfo] = Field(description="presets, then uploaded meshes")


# ---- grasp plans ---------------------------------------------------------------------------------------

_MASS = "kg; give mass or density (for presets both optional: default the preset's)"


class _ObjectBase(In):
    pose: Pose = Field(default_factory=Pose, description="object frame in the world")
    mass: float | None = Field(None, gt=0, allow_inf_nan=False, description=_MASS)
    mu: float | None = Field(None, ge=0, allow_inf_nan=False, description="friction coefficient of the object")


class PrimitiveObject(_ObjectBase):
    """A primitive centred on its frame (cylinders and capsules along z)."""

    kind: Literal["sphere", "cylinder", "box", "capsule"] = Field(description="primitive shape")
    size: list[Annotated[float, Field(gt=0, le=10, allow_inf_nan=False)]] = Field(
        min_length=1, max_length=3, description="m: sphere (r), cylinder / capsule (r, length), box (x, y, z)"
    )
    density: float | None = Field(None, gt=0, allow_inf_nan=False, description="kg/m^3, instead of mass")


class PresetObject(_ObjectBase):
    """A named preset (see GET /objects)."""

    kind: Literal["preset"] = Field(description="a preset object")
    name: Name = Field(description="preset name")


class MeshObject(_ObjectBase):
    """An uploaded mesh (POST /objects)."""

    kind: Literal["mesh"] = Field(description="an uploaded mesh")
    mesh_id: Name = Field(description="id returned by POST /objects")
    density: float | None = Field(
        None, gt=0, allow_inf_nan=False, description="kg/m^3, instead of mass (watertight meshes)"
    )


ObjectSpec = Annotated[PrimitiveObject | PresetObject | MeshObject, Field(discriminator="kind")]


class ExplicitContact(In):
    """A contact given directly instead of found by geometry."""

    position: Vec3 = Field(description="m, world frame")
    normal: Direction = Field(description="inward surface normal (into the object), world frame; normalised")
    link: Name | None = Field(None, description="hand link touching here (needs hand_id): gives joint torques")
    tangent: Direction | None = Field(
        None,
        description="direction for the contact frame's x axis (projected); "
        "default the rule described at `ContactOut.force_local`",
    )


# Friction and Iterative are default_factory targets: their defaults are given as `default=`, the only
# spelling mypy's dataclass_transform reads (a positional default leaves the field required to it).
class Friction(In):
    """Coulomb friction and document 000's stability margin."""

    mu: float | None = Field(
        default=None,
        ge=0,
        allow_inf_nan=False,
        description=f"friction coefficient; default the object's, else {defaults.MU}",
    )
    margin: float = Field(
        default=defaults.MARGIN,
        ge=1,
        allow_inf_nan=False,
        description="lambda >= 1: cones tightened to |f_t| <= (mu / lambda) f_n (document 000's 1.2)",
    )


class Iterative(In):
    """Document 000's iterative method: alpha_{k+1} = beta alpha_k from alpha_0."""

    alpha0: float = Field(
        default=defaults.ALPHA0,
        gt=0,
        le=1e6,
        allow_inf_nan=False,
        description="N, initial weight of every contact normal in the null-space term",
    )
    beta: float = Field(default=defaults.BETA, gt=1, le=100, allow_inf_nan=False, description="growth factor > 1")


_C30, _S30 = math.cos(math.radians(30)), math.sin(math.radians(30))
DOCUMENT_000: JsonDict = {  # three contacts on the great circle of the 60 mm sphere, normals to the centre
    "contacts": [
        {"position": [0.03 * _C30, 0.03 * _S30, 0.0], "normal": [-_C30, -_S30, 0.0]},
        {"position": [-0.03 * _C30, 0.03 * _S30, 0.0], "normal": [_C30, -_S30, 0.0]},
        {"position": [0.0, -0.03, 0.0], "normal": [0.0, 1.0, 0.0]},
    ],
    "object_center": [0.0, 0.0, 0.0],
    "friction": {"mu": 0.3, "margin": 1.2},
    "external_wrench": [0.15, 0.173, 0.3, 0.0, 0.0, 0.0],
    "gravity": [0.0, 0.0, 0.0],
    "method": "iterative",
}


class MaterialSpec(In):
    """A pin material: its yield strength and the safety factor the allowable stress is taken with."""

    name: Name = Field(description="what it is, e.g. 'steel 45'")
    yield_strength: float = Field(gt=0, le=1e11, allow_inf_nan=False, description="Pa, σ0.2")
    safety_factor: float = Field(1.5, ge=1, le=100, allow_inf_nan=False, description="[σ] = yield / this")


class JointLoadsSpec(In):
    """Ask for the reaction at every joint and, with a pin's size, the pin's shear and bearing stress."""

    pin_diameter: float | None = Field(
        None, gt=0, le=1, allow_inf_nan=False, description="m; with pin_length: every revolute joint's pin checked"
    )
    pin_length: float | None = Field(
        None, gt=0, le=1, allow_inf_nan=False, description="m, the pin's length in contact with its holes"
    )
    shear_planes: Literal[1, 2] = Field(
        2, description="2: double shear (a clevis: plates on both sides of the next link, as in 001); 1: single"
    )
    material: Literal["LY12"] | MaterialSpec = Field(
        "LY12", description="'LY12' (document 001: yield 260 MPa, safety factor 1.5 → [σ] = 173.3 MPa) or your own"
    )


class GraspPlanRequest(In):
    """What to plan: a hand and an object (contacts found by geometry) and/or explicit contacts."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                DOCUMENT_000,
                {
                    "hand_id": "tri8",
                    "close": True,
                    "q": {
                        "middle_mcp": -0.5236,
                        "middle_ip": 0.5236,
                        "left_spread": 1.0472,
                        "left_mcp": -0.5236,
                        "left_ip": 0.5236,
                        "right_spread": 1.0472,
                        "right_mcp": -0.5236,
                        "right_ip": 0.5236,
                    },
                    "object": {"kind": "preset", "name": "sphere60", "pose": {"position": [0.0, 0.0, 0.1345]}},
                },
            ]
        }
    )

    hand_id: Name | None = Field(None, description="hand id; optional with explicit contacts without links")
    q: JointValues = Field(default_factory=dict)
    close: bool = Field(False, description="close the fingers from `q` until they touch the object")
    close_fingers: list[Name] | None = Field(
        None,
        min_length=1,
        max_length=MAX_FINGERS,
        description="the fingers `close` flexes, e.g. a pinch's two; default all fingers",
    )
    hand_pose: Pose = Field(default_factory=Pose, description="hand base in the world")
    object: ObjectSpec | None = Field(None, description="primitive, preset or uploaded mesh, with pose and mass")
    contacts: list[ExplicitContact] | None = Field(
        None, description="explicit contacts (at most HANDBENCH_MAX_CONTACTS, default 64), added to any found"
    )
    object_center: Vec3 | None = Field(
        None, description="m, point wrenches are taken about without an object; default the contacts' centroid"
    )
    mass: float = Field(
        0.0,
        ge=0,
        le=1e4,
        allow_inf_nan=False,
        description="kg, weight of an object given only through explicit contacts",
    )
    friction: Friction = Field(default_factory=Friction, description="friction coefficient and margin")
    gravity: Vec3 = Field(default=list(defaults.GRAVITY), description="m/s^2, world frame")
    external_wrench: Wrench = Field(
        default_factory=lambda: [0.0] * 6,
        description="[fx, fy, fz, mx, my, mz] on the object, N and N·m about the reference point, added to the weight",
    )
    method: Literal["socp", "iterative"] = Field(
        defaults.METHOD, description="socp (clarabel) or document 000's iterative"
    )
    iterative: Iterative = Field(
        default_factory=Iterative, description="parameters of the iterative method (document 000: 0.3 and 1.2)"
    )
    torque_limits: dict[Name, Annotated[float, Field(ge=0, allow_inf_nan=False)] | None] = Field(
        max_length=MAX_NAMES,
        default_factory=dict,
        description="N·m by actuated joint, overriding the hand's; null = no limit",
    )
    force_cap: float | None = Field(None, gt=0, allow_inf_nan=False, description="N, maximum normal force per contact")
    hand_gravity: bool = Field(False, description="add the hand's own gravity torques to the motor torques")
    quality: bool = Field(True, description="compute force closure, epsilon and the maximum payload")
    penetration_tolerance: float = Field(
        defaults.PENETRATION_TOLERANCE,
        ge=0,
        allow_inf_nan=False,
        description=f"m: a plan whose hand is deeper than this inside the object is `penetrating`, not feasible "
        f"(default {defaults.PENETRATION_TOLERANCE * 1e3:g} mm)",
    )
    joint_loads: JointLoadsSpec | None = Field(
        None, description="also report the reaction at every joint (and pin stresses with a pin size); needs a hand"
    )


CONTACT_FRAME = (
    "N, [f_x, f_y, f_n] in the contact frame: z = the inward normal, f_n = f_z; unless the contact's `tangent` "
    "set x, x = z × a / |z × a| with a the world axis least aligned with z (on ties z before y before x) and "
    "y = z × x. For normals within 54.7° of horizontal a = world z: x is the horizontal tangent and y the "
    "downward one (document 000's frames: on its great circle x = the counter-clockwise tangent, y = −world z)"
)


class ContactOut(Out):
    """One contact and the force the hand applies there."""

    position: list[float] = Field(description="m, world frame")
    normal: list[float] = Field(description="inward unit normal (into the object), world frame")
    quaternion: list[float] = Field(description="contact frame [w, x, y, z]: x, y tangents, z the inward normal")
    link: str | None = Field(description="hand link touching here, or null (explicit contact without link)")
    finger: str | None = Field(description="finger of that link, or null")
    phalanx: int | None = Field(description="phalanx index along the finger, 0 = proximal")
    gap: float = Field(description="m, signed distance: > 0 separation, < 0 penetration")
    force_local: list[float | None] = Field(description=CONTACT_FRAME)
    force_world: list[float | None] = Field(description="N, world frame")
    normal_force: float | None = Field(description="N")
    cone_margin: float | None = Field(description="N, (mu/lambda) f_n - |f_t|: < 0 slips")
    friction_use: float | None = Field(
        None,
        description="|f_t| / (mu f_n), dimensionless: the share of the physical (untightened) friction the "
        "force uses; > 1 slips, 0 for no force; null when the force is unknown or pulls",
    )


class JointTorque(Out):
    """A motor's load."""

    torque: float | None = Field(description="N·m the motor must deliver")
    limit: float | None = Field(description="N·m, null = unknown / unlimited")
    utilisation: float | None = Field(description="|torque| / limit, null when the limit is unknown")


class Quality(Out):
    """Grasp quality of the contact set."""

    force_closure: bool = Field(description="every wrench can be resisted")
    epsilon: float = Field(description="Ferrari-Canny epsilon, N per N of total normal force")
    closure_reason: str = Field(description="why not force closure; empty when closed")
    epsilon_reason: str = Field(description="why epsilon is 0; empty otherwise")
    length: float = Field(description="m, torque scale of epsilon")


class Payload(Out):
    """The largest weight the grasp holds within its limits."""

    status: Literal["bounded", "unbounded", "infeasible"] = Field(description="whether a largest load exists")
    weight: float | None = Field(description="N along gravity; null when unbounded or infeasible")
    mass: float | None = Field(description="kg = weight / g")
    limiting: list[str] = Field(description="constraint families that bind: friction, torque, force_cap")
    limiting_joints: list[str] = Field(description="joints at their torque limit at the maximum load")
    reason: str = Field(description="the limit in words")


class Timings(Out):
    """Wall-clock times, s."""

    kinematics: float = Field(0.0, description="s, forward kinematics (and closing the hand)")
    contacts: float = Field(0.0, description="s, contact detection")
    forces: float = Field(0.0, description="s, grasp force optimisation")
    quality: float = Field(0.0, description="s, force closure, epsilon, maximum payload")
    total: float = Field(0.0, description="s, plan_grasp itself")
    request: float = Field(0.0, description="s, the request's whole numerical work (objects, plan, answer)")


class PenetrationOut(Out):
    """A hand link deeper inside the object than the request's penetration tolerance."""

    link: str = Field(description="hand link")
    finger: str | None = Field(description="finger of that link, or null")
    depth: float = Field(description="m, > 0: how far the link reaches inside the object")
    position: list[float] = Field(description="m, world frame: the link's point deepest inside the object")


class PinStressOut(Out):
    """A joint's pin under its reaction (a pin formula, not an FEA)."""

    shear: float = Field(description="Pa, τ = F_r / (n π d²/4), the section's average over the shear planes")
    shear_equivalent: float = Field(description="Pa, √3 τ: the von Mises stress of that shear")
    bearing: float = Field(description="Pa, F_r / (d L) + 6 M_b / (d L²)")
    allowable: float = Field(description="Pa, [σ] = yield / safety factor")
    utilisation: float = Field(description="max(√3 τ, bearing) / [σ]: > 1 fails")


class JointLoadOut(Out):
    """The reaction at one joint: the force and moment its parent applies to everything beyond it."""

    joint: str = Field(description="joint name")
    kind: str = Field(description="revolute | prismatic")
    axis: list[float] = Field(description="unit axis, joint frame")
    force: list[float] = Field(description="N, joint frame")
    moment: list[float] = Field(description="N·m about the joint origin, joint frame")
    force_world: list[float] = Field(description="N, world axes")
    moment_world: list[float] = Field(description="N·m about the joint origin, world axes")
    axial_force: float = Field(description="N along the axis (shoulders / thrust faces)")
    radial_force: float = Field(description="N across the axis: the pin's shear and bearing load")
    drive_torque: float = Field(description="N·m about the axis: what the motor, coupling or spring carries")
    bending_moment: float = Field(description="N·m across the axis, carried by the pin in its holes")
    pin: PinStressOut | None = Field(description="null without a pin size, and for a prismatic joint")


class MaterialOut(Out):
    """Part of the joint loads."""

    name: str = Field(description="material")
    yield_strength: float = Field(description="Pa")
    safety_factor: float = Field(description="-")
    allowable: float = Field(description="Pa, yield / safety factor")


class PinOut(Out):
    """Part of the joint loads."""

    diameter: float = Field(description="m")
    length: float = Field(description="m")
    shear_planes: int = Field(description="2 double shear, 1 single")
    material: MaterialOut = Field(description="the pin's material")


class JointLoadsOut(Out):
    """Every joint's reaction under the plan's contact forces and the links' weight."""

    joints: list[JointLoadOut] = Field(description="every movable joint (empty when the plan has no forces)")
    pin: PinOut | None = Field(description="the pin checked at every revolute joint, or null")
    warnings: list[str] = Field(description="what to read beside these loads")
    method: str = Field(description="how they were computed")


class GraspPlanResponse(Out):
    """Where the hand touches, which forces hold the object, whether the motors can, how good it is."""

    status: Literal["feasible", "infeasible", "penetrating"] = Field(
        description="penetrating: a hand link is deeper inside the object than `penetration_tolerance` (checked "
        "first: the forces are still reported, quality is not computed); infeasible: no forces within "
        "every limit hold the load (or no contact); feasible: they do. Read `warnings` beside it"
    )
    reason: str = Field(
        description="empty when feasible; else why not, in words (penetrating: the deepest link, "
        "its depth and the tolerance; infeasible: which limit cannot be met)"
    )
    warnings: list[str] = Field(
        description="what to read beside the result, e.g. a feasible plan without force closure holds this load only"
    )
    max_penetration: float = Field(
        description="m >= 0: how deep the hand's deepest link is inside the object "
        "(0: not inside; explicit contacts have no depth)"
    )
    penetrating_links: list[PenetrationOut] = Field(
        description="links deeper than the tolerance, deepest first (non-empty iff status is penetrating)"
    )
    causes: list[str] = Field(
        description="penetration, friction, torque, force_cap, transmission (an underactuated hand's passive "
        "joints cannot be balanced), geometry (solver: a numerical failure)"
    )
    limiting_joints: list[str] = Field(description="joints whose torque limit cannot be met")
    method: str = Field(description="socp or iterative; empty without contacts")
    hand_id: str | None = Field(description="the hand planned with, or null")
    q: dict[str, float] | None = Field(description="rad (m) by actuated joint, the configuration planned at")
    reference_point: list[float] = Field(description="m, world point moments are taken about")
    contacts: list[ContactOut] = Field(description="found and explicit contacts, with their forces")
    joint_torques: dict[str, JointTorque] = Field(
        description="by motor (with links and a hand): the actuated joints, or a linkage hand's motors "
        "(hand.toml [[linkages]]: one per finger, its θ2, θ3 passive)"
    )
    passive_joints: dict[str, float] = Field(
        default_factory=dict,
        description="N·m by passive joint of an underactuated hand: its stop's reaction (0 off its stops, where "
        "its spring and linkage alone balance it); empty for other hands",
    )
    total_normal_force: float | None = Field(description="N")
    equilibrium_residual: float | None = Field(description="|G f + w_ext| (N and N·m)")
    quality: Quality | None = Field(description="null when not asked for, without contacts, or penetrating")
    max_payload: Payload | None = Field(description="null without gravity, without quality, or penetrating")
    timings: Timings = Field(description="where the time went, s")
    joint_loads: JointLoadsOut | None = Field(None, description="when asked for (`joint_loads` in the request)")


class GraspPresetInfo(Out):
    """A document's object in the open hand with its load case, as a plan request ready to POST."""

    name: str = Field(description="preset name")
    note: str = Field(description="where the object sits, how the hand closes on it, and why this load case")
    fingers: list[str] = Field(description="the fingers the document grasps it with")
    plan: GraspPlanRequest = Field(description="body for POST /grasp-plans: open pose, close, object, μ, λ, gravity")


HandDetail.model_rebuild()


# ---- document 000's analyses: STEP torques, fingertip force map ------------------------------------------


class StepTorquesRequest(In):
    """Document 000's dynamic analysis: a finger moves from `q_open` to `q_closed` along ADAMS STEP profiles."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {
                    "finger": "middle",
                    "q_open": {"middle_mcp": -0.5236, "middle_ip": 0.5236},
                    "q_closed": {"middle_mcp": -0.2618, "middle_ip": 0.7854},
                }
            ]
        }
    )

    finger: Name = Field(description="finger that moves (GET /hands/{hand_id}); the other joints stay at q_closed")
    q_open: JointValues = Field(default_factory=dict)
    q_closed: JointValues = Field(default_factory=dict)
    gravity: Vec3 = Field(default=list(defaults.GRAVITY), description="m/s^2, hand base frame")
    duration: float = Field(
        analyses.STEP_DURATION_S,
        gt=0,
        le=600,
        allow_inf_nan=False,
        description="s, the motion's length (document 000: 3 s)",
    )
    samples: int = Field(analyses.STEP_SAMPLES, ge=2, le=5001, description="samples along the motion, ends included")


class StepTorquesResponse(Out):
    """Motor torques of the finger's joints along the motion."""

    finger: str = Field(description="finger name")
    joint_names: list[str] = Field(description="the finger's actuated joints: the columns of q and torques")
    t: list[float] = Field(description="(T,) s, from 0 to the duration")
    q: list[list[float]] = Field(description="(T, k) rad (m), STEP(t, 0, q_open, duration, q_closed)")
    torques: list[list[float]] = Field(description="(T, k) N·m (N), what each motor delivers (inverse dynamics)")
    limits: dict[str, float | None] = Field(description="N·m (N) by joint, null = unknown / unlimited")


class ForceMapRequest(In):
    """Document 000's static analysis: |F| at a fingertip for fixed motor torques, over two joints' ranges."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [{"finger": "middle", "torques": {"middle_mcp": 0.05, "middle_ip": 0.02}, "grid": 31}]
        }
    )

    finger: Name = Field(description="finger name (GET /hands/{hand_id})")
    q: JointValues = Field(default_factory=dict)
    torques: dict[Name, Finite] | None = Field(
        None,
        max_length=MAX_NAMES,
        description="N·m by actuated joint of the finger, unnamed joints 0; null: the motors' limits "
        f"({analyses.DEFAULT_MAP_TORQUE:g} N·m where a limit is unknown)",
    )
    grid: int = Field(analyses.FORCE_MAP_GRID, ge=2, le=61, description="angles per swept joint")


class ForceMapResponse(Out):
    """|F| over the grid: rows follow joint_a, columns joint_b."""

    finger: str = Field(description="finger name")
    joint_a: str = Field(description="the rows' joint: the first flexion joint, or the document's A joint")
    joint_b: str = Field(description="the columns' joint: the next flexion (or spread) joint, or the document's B")
    a: list[float] = Field(description="rad, joint_a's angles")
    b: list[float] = Field(description="rad, joint_b's angles")
    force: list[list[float | None]] = Field(
        description="N, |F| = |(J^T)^+ tau|, (len(a), len(b)); null where the tip Jacobian is singular"
    )
    torques: dict[str, float] = Field(description="N·m by the finger's actuated joint, the torques mapped")
    ranges_from: str = Field(
        description="where the angle ranges come from (the document's operating ranges, or the joint limits)"
    )
