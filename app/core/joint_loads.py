"""Joint reactions and pin stresses of a grasp (issue 16 part 4; document 001's strength check, for any hand).

Reactions. With the hand still (v = a = 0), Pinocchio's RNEA with the contact forces as external forces gives,
in `data.f[j]`, the spatial force the parent of joint j applies to the whole subtree beyond it (its links'
weight and the object's push on them balanced): the joint's reaction, about the joint origin, in the joint frame.
The object pushes each touching link with −f_i (f_i: the force the hand applies to the object, `ForceSolution`)
and, for a soft finger, −m_i along the normal. Split along the joint axis a:
- drive torque a·M (N·m): what the motor, the coupling or the spring carries (= RNEA's τ_j);
- bending moment |M − (a·M) a| (N·m): the couple across the axis, carried by the pin in its holes;
- axial force a·F (N): carried by the shoulders / thrust faces, not by the pin's section;
- radial force |F − (a·F) a| (N): the pin's shear and bearing load.

Pin stresses (closed forms, SI; a pin formula, not 001's FEA — see the README). For a pin of diameter d, length L
(the length in contact with its holes) and n shear planes (2: double shear, a clevis — the phalanx plates on both
sides of the next link, as in 001's thumb; 1: single shear, one plate on each side):
- shear τ = F_r / (n · π d² / 4) (the section's average), checked as its von Mises equivalent √3 τ;
- bearing σ_b = F_r / (d L) + 6 M_b / (d L²) (the projected-area pressure plus the peak of a linear pressure
  carrying the bending couple over the pin's length);
- both against the allowable [σ] = σ_yield / safety factor (001: LY12, 260 MPa / 1.5 = 173.3 MPa).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from app.core.dynamics import gravity_model
from app.core.errors import InvalidInputError
from app.core.grasp import Contact
from app.core.hand import HandModel
from app.core.kinematics import cross3, scratch_data
from app.core.plan import GraspPlan, GraspRequest


@dataclass(frozen=True)
class Material:
    """A pin material and its design margin."""

    name: str
    yield_strength: float  # Pa (σ0.2)
    safety_factor: float  # ≥ 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.yield_strength) and self.yield_strength > 0):
            raise InvalidInputError(f"yield strength must be > 0 Pa, got {self.yield_strength}", field="yield_strength")
        if not (math.isfinite(self.safety_factor) and self.safety_factor >= 1):
            raise InvalidInputError(f"safety factor must be ≥ 1, got {self.safety_factor}", field="safety_factor")

    @property
    def allowable(self) -> float:
        """[σ] = σ_yield / safety factor, Pa."""
        return self.yield_strength / self.safety_factor


LY12 = Material("LY12 aluminium (document 001)", 260e6, 1.5)  # 001: σ0.2 = 260 MPa, [σ] = 173.3 MPa
MATERIALS = {"LY12": LY12}


@dataclass(frozen=True)
class Pin:
    """The pin every revolute joint is checked with."""

    diameter: float  # m
    length: float  # m, in contact with its holes
    shear_planes: int = 2  # 2: double shear (a clevis), 1: single shear
    material: Material = LY12

    def __post_init__(self) -> None:
        for name, value in (("pin_diameter", self.diameter), ("pin_length", self.length)):
            if not (math.isfinite(value) and 0 < value <= 1.0):
                raise InvalidInputError(f"{name} must be in (0, 1] m, got {value}", field=name)
        if self.shear_planes not in (1, 2):
            raise InvalidInputError(
                f"shear_planes must be 1 (single shear) or 2 (double shear), got {self.shear_planes}",
                field="shear_planes",
            )


@dataclass(frozen=True)
class PinStress:
    """A joint's pin under its reaction."""

    shear: float  # Pa, τ = F_r / (n π d²/4)
    shear_equivalent: float  # Pa, von Mises of that shear, √3 τ
    bearing: float  # Pa, F_r / (d L) + 6 M_b / (d L²)
    allowable: float  # Pa, [σ]
    utilisation: float  # max(√3 τ, σ_b) / [σ]: > 1 fails


@dataclass(frozen=True, eq=False)
class JointLoad:
    """The reaction at one movable joint: the force and moment its parent applies to everything beyond it."""

    joint: str
    kind: str  # revolute | prismatic
    axis: np.ndarray  # (3,) unit, joint frame
    force: np.ndarray  # (3,) N, joint frame
    moment: np.ndarray  # (3,) N·m about the joint origin, joint frame
    force_world: np.ndarray  # (3,) N, world axes
    moment_world: np.ndarray  # (3,) N·m about the joint origin, world axes
    axial_force: float  # N, along the axis
    radial_force: float  # N, across the axis (a pin's shear load)
    drive_torque: float  # N·m about the axis (prismatic: the drive force, N)
    bending_moment: float  # N·m across the axis (prismatic: the whole moment, carried by the guides)
    pin: PinStress | None  # None without a pin, and for a prismatic joint


def pin_stress(radial_force: float, bending_moment: float, pin_: Pin) -> PinStress:
    """The closed forms of the module docstring."""
    d, L, n = pin_.diameter, pin_.length, pin_.shear_planes
    shear = radial_force / (n * math.pi * d * d / 4.0)
    bearing = radial_force / (d * L) + 6.0 * bending_moment / (d * L * L)
    allowable = pin_.material.allowable
    utilisation = max(math.sqrt(3.0) * shear, bearing) / allowable
    return PinStress(shear, math.sqrt(3.0) * shear, bearing, allowable, utilisation)


def joint_loads(
    hand: HandModel,
    q: np.ndarray,
    contacts: Sequence[Contact],
    f_world: np.ndarray,
    *,
    torsion: np.ndarray | None = None,
    T_world_hand: np.ndarray | None = None,
    gravity: np.ndarray | None = None,
    pin_: Pin | None = None,
) -> tuple[JointLoad, ...]:
    """The reaction at every movable joint (Pinocchio order) of `hand` at `q` (n_act, rad) under the contact forces
    `f_world` (m, 3) N the hand applies to the object (and soft-finger moments `torsion` (m,) N·m along the
    normals), with the links' weight under `gravity` (3,) m/s² world (default none). A contact on the base link or
    without a link loads no joint."""
    T = np.eye(4) if T_world_hand is None else np.asarray(T_world_hand, dtype=float)
    R = T[:3, :3]
    f_world = np.asarray(f_world, dtype=float).reshape(-1, 3)
    if len(f_world) != len(contacts) or not np.all(np.isfinite(f_world)):
        raise InvalidInputError(f"need {len(contacts)} finite contact forces (N), one per contact", field="forces")
    g_hand = R.T @ (np.zeros(3) if gravity is None else np.asarray(gravity, dtype=float))
    model = gravity_model(hand, g_hand)
    data = scratch_data(model)
    qj = hand.q_joints(hand.check_q(q))
    pin.forwardKinematics(model, data, qj)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    T_hand_world = np.linalg.inv(T)
    for i, c in enumerate(contacts):
        if c.link is None:
            continue
        j = model.frames[hand.frame_id(c.link)].parentJoint
        if j == 0:
            continue  # the base: no joint between it and the ground
        p = T_hand_world[:3, :3] @ c.p_world + T_hand_world[:3, 3]
        f = -(R.T @ f_world[i])  # the object pushes the hand back
        m = cross3(p, f)
        if torsion is not None:
            m = m - float(torsion[i]) * (R.T @ c.normal)
        fext[j] = fext[j] + data.oMi[j].actInv(pin.Force(f, m))
    zero = np.zeros(model.nv)
    pin.rnea(model, data, qj, zero, zero, fext)
    loads = []
    for j in range(1, model.njoints):
        info = hand.joint(model.names[j])
        S = np.asarray(data.joints[j].S).reshape(6, -1)[:, 0]
        revolute = info.type != "prismatic"
        axis = S[3:] if revolute else S[:3]
        axis = axis / _norm(axis)
        F, M = data.f[j].linear.copy(), data.f[j].angular.copy()
        axial = float(axis @ F)
        drive = float(axis @ M) if revolute else axial
        radial = _norm(F - axial * axis)
        bending = _norm(M - float(axis @ M) * axis) if revolute else _norm(M)
        R_world_joint = R @ data.oMi[j].rotation
        loads.append(
            JointLoad(
                joint=info.name,
                kind="revolute" if revolute else "prismatic",
                axis=axis,
                force=F,
                moment=M,
                force_world=R_world_joint @ F,
                moment_world=R_world_joint @ M,
                axial_force=axial,
                radial_force=radial,
                drive_torque=drive,
                bending_moment=bending,
                pin=pin_stress(radial, bending, pin_) if pin_ is not None and revolute else None,
            )
        )
    return tuple(loads)


def _norm(v: np.ndarray) -> float:
    return math.sqrt(float(v @ v))


@dataclass(frozen=True, eq=False)
class PlanJointLoads:
    """The joint loads of a grasp plan, with what a reader must know about them."""

    loads: tuple[JointLoad, ...]  # every movable joint, Pinocchio order (empty when the plan has no forces)
    pin: Pin | None
    warnings: tuple[str, ...]  # e.g. an infeasible plan's forces, contacts that load no joint


def plan_joint_loads(plan: GraspPlan, request: GraspRequest, pin_: Pin | None = None) -> PlanJointLoads:
    """The reactions (and pin stresses) of `plan`'s contact forces, the links' weight under the request's gravity."""
    hand, f = request.hand, plan.forces
    if hand is None or plan.q is None:
        raise InvalidInputError("joint loads need a hand: give hand_id", field="joint_loads")
    if f is None or not np.all(np.isfinite(f.f_world)):
        why = "the plan has no contact" if f is None else "the plan's force problem has no solution to load them with"
        return PlanJointLoads((), pin_, (f"no joint loads: {why}",))
    warnings = []
    if plan.status != "feasible":
        warnings.append(
            f"the plan is {plan.status}: these loads come from its least-relaxed forces, which break a limit"
        )
    free = sum(1 for c in plan.contacts if c.link is None)
    if free:
        warnings.append(f"{free} contact(s) name no hand link: their forces load no joint here")
    torsion = f.f_contact[:, 3] if f.f_contact.ndim == 2 and f.f_contact.shape[1] == 4 else None
    loads = joint_loads(
        hand,
        plan.q,
        plan.contacts,
        f.f_world,
        torsion=torsion,
        T_world_hand=request.T_world_hand,
        gravity=request.gravity,
        pin_=pin_,
    )
    return PlanJointLoads(loads, pin_, tuple(warnings))


METHOD = (
    "Pinocchio RNEA at rest with the contact forces as external forces and the links' weight (data.f: the spatial "
    "force each joint's parent applies to the subtree beyond it); pin stresses from closed forms (shear over the "
    "shear planes, bearing with a linear pressure for the bending couple), not a finite-element analysis"
)


def loads_json(r: PlanJointLoads) -> dict[str, Any]:
    """The `joint_loads` block of a plan response (SI: N, N·m, Pa, m)."""
    pin_json = None
    if r.pin is not None:
        m = r.pin.material
        pin_json = {
            "diameter": r.pin.diameter,
            "length": r.pin.length,
            "shear_planes": r.pin.shear_planes,
            "material": {
                "name": m.name,
                "yield_strength": m.yield_strength,
                "safety_factor": m.safety_factor,
                "allowable": m.allowable,
            },
        }
    joints = [
        {
            "joint": x.joint,
            "kind": x.kind,
            "axis": x.axis.tolist(),
            "force": x.force.tolist(),
            "moment": x.moment.tolist(),
            "force_world": x.force_world.tolist(),
            "moment_world": x.moment_world.tolist(),
            "axial_force": x.axial_force,
            "radial_force": x.radial_force,
            "drive_torque": x.drive_torque,
            "bending_moment": x.bending_moment,
            "pin": None if x.pin is None else dataclasses.asdict(x.pin),
        }
        for x in r.loads
    ]
    return {"joints": joints, "pin": pin_json, "warnings": list(r.warnings), "method": METHOD}
