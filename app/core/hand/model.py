"""HandModel: a URDF made into a Pinocchio model, coal collision shapes and its transmission.

Couplings are folded in once, as a constant linear map from actuated coordinates to joint
coordinates: q_joints = S @ q_act + offset. Pinocchio's own mimic support refuses a mimic joint
that comes before its source; one map for every ordering keeps kinematics, statics and dynamics
on a single path (J_act = J @ S, tau_act = S.T @ tau, M_act = S.T @ M @ S). build.py makes one.
`transmission` (transmission.py) owns that map and adds the motors: how they drive the coordinates
(linear: one per coordinate; linkage fingers: document 003's four-bars), springs and stops.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import pinocchio as pin

from app.core.errors import InvalidInputError
from app.core.hand.fingers import Finger
from app.core.hand.transmission import Transmission, linear
from app.core.plausibility import Flag
from app.core.urdf import UrdfDoc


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
    """A sensor (e.g. pressure pad) frame on a link: z the outward surface normal, x along the segment."""

    name: str
    link: str
    T_link_site: np.ndarray = field(repr=False)  # (4, 4)
    half_size: tuple[float, float, float] | None = None  # m, pad box half-extents in the site frame; None: default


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
    metadata: dict[str, Any] = field(default_factory=dict, repr=False)
    frame_ids: dict[str, int] = field(default_factory=dict, repr=False)  # every frame name -> Pinocchio id
    geometry_model: Any = field(default=None, repr=False)  # pin.GeometryModel: collisions[i] is object i
    thumb: str | None = None  # name of the finger that is the thumb (see app.core.hand.fingers), None: no thumb
    flags: tuple[Flag, ...] = ()  # implausible values of the file (placeholder limits, inertias, mimic ranges)
    transmission: Transmission = field(default=None, repr=False)  # type: ignore[assignment]  # None: linear S

    def __post_init__(self) -> None:
        if self.transmission is None:
            object.__setattr__(self, "transmission", linear(self.actuated_names, self.S, self.offset))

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
    def motor_limits(self) -> np.ndarray:
        """(n_motors,) N·m, the transmission's motor torque limits (a linkage motor's is its θ1 joint's)."""
        return cast(np.ndarray, self.torque_limits[self.transmission.drivers])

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
        return self.transmission.joints(q_act)

    def joint_values(self, q_act: np.ndarray) -> dict[str, float]:
        """{joint name: value} for every movable joint, couplings applied."""
        return dict(zip(self.joint_names, self.q_joints(q_act).tolist(), strict=True))

    def create_data(self) -> Any:
        return self.model.createData()
