"""The hand's linkage transmission in MuJoCo: document 003's four-bars as bodies closed by `connect` equalities.

A linear coupling (`<mimic>`) is a joint equality (model.py). A linkage finger (`Transmission.linkages`) is not:
its motor turns the input link o1p1, and two four-bar loops (`app.core.linkage.finger`) turn θ2, θ3 through
their couplers. A polynomial joint coupling cannot stand for that (θa depends on θ1, θ2 and θ3 together, and
the torques the loop passes depend on where the contact is), so the mechanism is built as it is made:

- `<motor>`: the input link, a body on θ1's parent at θ1's pivot, hinged about θ1's axis (qpos = θa, rad);
- `<motor>/coupler1`: p1p2, hinged on the input link at p1;
- `<motor>/ternary`: the ternary link o2p2-o2p3, hinged on the proximal phalanx at o2 (θ2's pivot);
- `<motor>/coupler2`: p3p4, hinged on the ternary link at p3;
- two `connect` equalities between sites: coupler1's p2 with the ternary link's p2, coupler2's p4 with the
  distal phalanx's p4 (the rocker o3p4 is part of the distal phalanx, at ψ3 from its axis).

Each loop is planar, so of a connect's three rows one is redundant (MuJoCo's solver takes that). 7 hinges −
4 independent loop rows = 3 degrees of freedom per finger: the motor and the two passive joints. Every hinge of
the finger turns about its link's z axis and the planar coordinates of `app.core.linkage` are the links' x, y
(x along the phalanx): the hand's URDF must say so (checked). The loop bodies carry LINK_MASS each and no geoms.

The θ1, θ2, θ3 joints get the linkage's springs (MuJoCo joint stiffness with springref = lower − preload /
stiffness, so the torque is preload + stiffness·(θ − lower), `app.core.linkage.statics.spring_torques`) and
its stops as joint ranges. The θ1 coordinate's actuator moves to the motor joint (a torque motor: N·m on the
input link; a servo: targets are motor angles, `motor_inputs` turns coordinate targets into them); the θ2, θ3
coordinates keep an actuator slot (so ctrl stays in the hand's actuated order) that exerts nothing. A pinch-mode
finger (003's parallel four-bar locking θ2, θ3) is θ1 driven directly with θ2, θ3 held at their lower stops by
joint equalities.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.hand.transmission import LinkageDrive
from app.core.linkage import finger as closure_
from app.core.rotations import wxyz_from_matrices
from app.sim.settings import SimSettings

LINK_MASS = 1e-3  # kg per loop body (input link, couplers, ternary; assumed: a 35 mm link of 1 g)
LINK_INERTIA = 1e-7  # kg·m², about each principal axis of a loop body (≈ m L² / 12)
MOTOR_ARMATURE = 1e-3  # kg·m²: the motor's reflected inertia on the input link (assumed: a 1e-7 kg·m² rotor
# through a 100:1 gearbox). Without it a servo acts on a nearly massless link through soft loop constraints: a
# step target made it oscillate at its force limit with the loop joints 2 mm apart (1e-5 kg·m²), or diverge
LOOP_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)  # MuJoCo's stiffest impedance: a soft loop's static violation
# scales with (1 − d) and the light loop bodies' accelerations (0.99, the couplings' value: 28 µm at 0.02 N·m with
# 2 g links; 0.9999: 0.6 µm with 1 g links)
AXIS_TOLERANCE = 1e-9


@dataclass(frozen=True)
class LoopGeometry:
    """A linkage finger's loop at the MuJoCo reference pose (every hand joint at 0), planar points in m."""

    motor0: float  # rad, θa at θ = 0 (the motor joint's ref, so its qpos is θa)
    p1: np.ndarray  # (2,) crank tip in the proximal frame
    p2: np.ndarray  # (2,) linkage 1's rocker tip in the proximal frame
    p3: np.ndarray  # (2,) linkage 2's crank tip in the medial frame (origin o2)
    p4: np.ndarray  # (2,) linkage 2's rocker tip in the medial frame
    ground1: float  # m, l1 (o1o2)
    ground2: float  # m, l2 (o2o3)


@dataclass(frozen=True)
class LoopJoints:
    """Where one linkage finger's loop hinges sit in qpos (addresses) and its reference geometry."""

    drive: LinkageDrive
    geometry: LoopGeometry | None  # None: a pinch-mode finger (no loop bodies)
    qpos: tuple[int, int, int, int]  # motor, coupler1, ternary, coupler2 (−1 each for pinch)
    bodies: tuple[int, int, int, int] = (-1, -1, -1, -1)  # their body ids (same order)


def geometry(drive: LinkageDrive) -> LoopGeometry:
    """The loop at θ = 0 from the core's closure (raises where it cannot close there)."""
    f = drive.finger
    state = closure_.checked(f, [0.0, 0.0, 0.0])
    return LoopGeometry(
        float(state.motor),
        np.asarray(state.pose1.p, dtype=float),
        np.asarray(state.pose1.q, dtype=float),
        np.asarray(state.pose2.p, dtype=float),
        np.asarray(state.pose2.q, dtype=float),
        float(np.asarray(f.linkage1.ground)),
        float(np.asarray(f.linkage2.ground)),
    )


def _xyz(p: np.ndarray) -> np.ndarray:
    return np.array([p[0], p[1], 0.0])


def _check_planar(hand: HandModel, drive: LinkageDrive) -> None:
    assert hand.doc is not None
    by_name = {j.name: j for j in hand.doc.joints}
    for k, name in enumerate(drive.joints):
        j = by_name[name]
        ok = np.allclose(np.asarray(j.axis, dtype=float), [0.0, 0.0, 1.0], atol=AXIS_TOLERANCE)
        if k:  # θ2, θ3: on the previous link's x axis, one phalanx length out
            T = np.asarray(j.origin)
            ok &= np.allclose(T[:3, :3], np.eye(3), atol=AXIS_TOLERANCE)
            ok &= np.allclose(T[:3, 3], [drive.finger.phalanges[k - 1], 0.0, 0.0], atol=1e-6)
        if not ok:
            raise InvalidInputError(
                f"linkage finger {drive.motor}: joint {name} must turn about its link's z axis, and θ2, θ3 sit on "
                "the previous link's x axis without rotation (the planar frame of app.core.linkage); MuJoCo's "
                "loop bodies cannot be placed otherwise",
                field="linkages",
            )


def _body(parent: Any, name: str, pos: np.ndarray, quat: np.ndarray | None = None, ref: float = 0.0) -> Any:
    """A loop body with its hinge (named as the body) about z."""
    body = parent.add_body(name=name, pos=pos, quat=np.array([1.0, 0, 0, 0]) if quat is None else quat)
    body.explicitinertial = True
    body.mass = LINK_MASS
    body.inertia = np.full(3, LINK_INERTIA)
    body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0], ref=ref)
    return body


def add_linkages(
    spec: Any, hand: HandModel, bodies: dict[str, Any], settings: SimSettings, warnings: list[str]
) -> dict[str, str | None]:
    """Add every linkage finger's loop, springs and stops to `spec` (and what the run assumes for them to
    `warnings`); returns, per coordinate whose actuator changes, the joint it now drives (the motor) or None (a
    passive joint: an inert slot)."""
    if any(d.mode != "pinch" for d in hand.transmission.linkages):
        warnings.append(
            f"linkage fingers simulated as their four-bars with assumed loop links ({LINK_MASS * 1e3:g} g each) and "
            f"motor inertia ({MOTOR_ARMATURE:g} kg·m²); a linkage finger's θ1 torque is its motor's, θ2, θ3 have none"
        )
    assert hand.doc is not None
    by_name = {j.name: j for j in hand.doc.joints}
    targets: dict[str, str | None] = {}
    eq = {"solref": list(settings.equality_solref), "solimp": list(LOOP_SOLIMP)}
    for d in hand.transmission.linkages:
        f = d.finger
        for k, name in enumerate(d.joints):
            joint = spec.joint(name)
            joint.range = [f.lower[k], f.upper[k]]
            s = f.springs[k]
            if s.stiffness > 0.0:
                joint.stiffness = [s.stiffness, 0.0, 0.0]
                joint.springref = f.lower[k] - s.preload / s.stiffness
            elif s.preload != 0.0:
                raise InvalidInputError(
                    f"joint {name}: a spring preload without stiffness cannot be simulated (give a stiffness)",
                    field="linkages",
                )
        if d.mode == "pinch":
            for name, lower in zip(d.joints[1:], f.lower[1:], strict=True):
                spec.add_equality(
                    type=mujoco.mjtEq.mjEQ_JOINT,
                    name=f"pinch/{name}",
                    name1=name,
                    data=np.array([lower, *([0.0] * 11)]),  # θ = lower (polynomial with no θ_source terms)
                    **eq,
                )
                targets[name] = None
            continue
        _check_planar(hand, d)
        g = geometry(d)
        j1, j2, j3 = (by_name[n] for n in d.joints)
        origin = np.asarray(j1.origin)
        pos, quat = origin[:3, 3].copy(), wxyz_from_matrices(origin[:3, :3])[0]
        motor = _body(bodies[j1.parent], d.motor, pos, quat, ref=g.motor0)
        spec.joint(d.motor).armature = MOTOR_ARMATURE
        motor.add_site(name=f"{d.motor}/p1", pos=_xyz(g.p1))
        coupler1 = _body(motor, f"{d.motor}/coupler1", _xyz(g.p1))
        coupler1.add_site(name=f"{d.motor}/coupler1/p2", pos=_xyz(g.p2 - g.p1))
        o2 = np.array([g.ground1, 0.0])
        ternary = _body(bodies[j2.parent], f"{d.motor}/ternary", _xyz(o2))
        ternary.add_site(name=f"{d.motor}/ternary/p2", pos=_xyz(g.p2 - o2))
        coupler2 = _body(ternary, f"{d.motor}/coupler2", _xyz(g.p3))
        coupler2.add_site(name=f"{d.motor}/coupler2/p4", pos=_xyz(g.p4 - g.p3))
        bodies[j3.child].add_site(name=f"{d.motor}/p4", pos=_xyz(g.p4 - np.array([g.ground2, 0.0])))
        for a, b in (("coupler1/p2", "ternary/p2"), ("coupler2/p4", "p4")):
            spec.add_equality(
                type=mujoco.mjtEq.mjEQ_CONNECT,
                name=f"{d.motor}/{a.split('/')[0]}",
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                name1=f"{d.motor}/{a}",
                name2=f"{d.motor}/{b}",
                **eq,
            )
        targets[d.joints[0]] = d.motor
        targets[d.joints[1]] = targets[d.joints[2]] = None
    return targets


def loop_joints(model: Any, hand: HandModel) -> tuple[LoopJoints, ...]:
    """The qpos addresses of every linkage finger's loop hinges in a compiled model."""

    def adr(name: str) -> int:
        return int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)])

    out = []
    for d in hand.transmission.linkages:
        if d.mode == "pinch":
            out.append(LoopJoints(d, None, (-1, -1, -1, -1)))
            continue
        names = (d.motor, f"{d.motor}/coupler1", f"{d.motor}/ternary", f"{d.motor}/coupler2")
        bodies = tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in names)
        out.append(LoopJoints(d, geometry(d), tuple(adr(n) for n in names), bodies))  # type: ignore[arg-type]
    return tuple(out)


def _angle(v: np.ndarray) -> float:
    return float(np.arctan2(v[1], v[0]))


def _wrap(x: float) -> float:
    return float(np.angle(np.exp(1j * x)))


def loop_angles(loop: LoopJoints, theta: np.ndarray) -> np.ndarray:
    """(4,) rad: the motor, coupler1, ternary and coupler2 hinge angles that close the loop at θ (3,) rad.
    Raises where the loop cannot close (`app.core.linkage.finger.checked`)."""
    assert loop.geometry is not None
    g, f = loop.geometry, loop.drive.finger
    state = closure_.checked(f, theta)
    p1, p2 = np.asarray(state.pose1.p), np.asarray(state.pose1.q)
    p3, p4 = np.asarray(state.pose2.p), np.asarray(state.pose2.q)
    motor = float(state.motor)
    turn_motor = motor - g.motor0  # the input link's turn from its reference, in θ1's parent frame
    c1 = _angle(p2 - p1) + theta[0] - _angle(g.p2 - g.p1) - turn_motor
    ternary = float(state.pose1.phi) - _angle(g.p2 - np.array([g.ground1, 0.0]))  # the rocker o2p2's turn
    c2 = _angle(p4 - p3) + theta[1] - _angle(g.p4 - g.p3) - ternary
    return np.array([motor, _wrap(c1), _wrap(ternary), _wrap(c2)])


def set_loops(sim_loops: tuple[LoopJoints, ...], qpos: np.ndarray, q: np.ndarray) -> None:
    """Write every linkage finger's loop hinges into `qpos` (MuJoCo's, in place) for coordinates q (n_q,) rad,
    so a run starts with its loops closed."""
    q = np.asarray(q, dtype=float)
    for loop in sim_loops:
        if loop.geometry is None:
            continue
        qpos[list(loop.qpos)] = loop_angles(loop, q[list(loop.drive.index)])


def motor_inputs(hand: HandModel, servo: tuple[bool, ...], controls: np.ndarray) -> np.ndarray:
    """Actuator inputs (T, n_act) for a drive's inputs `controls` (T, n_act) in the coordinates' terms: a servo
    on a linkage finger's θ1 drives its motor, so its target becomes the motor angle the transmission gives at
    the target coordinates (θa(θ1, θ2, θ3) of that row). Torque inputs and other joints are unchanged."""
    out = np.array(controls, dtype=float)
    for d in hand.transmission.linkages:
        i1 = d.index[0]
        if not servo[i1] or d.mode == "pinch":
            continue
        out[:, i1] = closure_.checked(d.finger, out[:, list(d.index)]).motor  # every row at once; raises if one
        # cannot close
    return out
