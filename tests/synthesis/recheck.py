"""Independent re-checks of a returned grasp: nothing here goes through the search or the pipeline.

- penetration: coal.distance between every hand collision shape (placed by Pinocchio's own forward
  kinematics at the returned q) and the object's coal geometry, one query per pair;
- equilibrium: Σ f_i + m g = 0 and Σ (p_i − c) × f_i = 0 from the plan's world-frame forces and contact points;
- friction cones: (μ/λ) f_n − ‖f_t‖ ≥ 0 from the contact-frame forces;
- torques: τ = J(q)^T f with J each contact point's Jacobian from `pin.computeFrameJacobian` (actuation map
  applied, rotated into the world by the returned hand pose), against the plan's torques and the hand's limits.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from app.core import defaults


def deepest_penetration(hand, obj, T_world_hand: np.ndarray, q: np.ndarray) -> float:
    """m >= 0: how deep the deepest hand shape reaches into the object (0: none inside)."""
    model, data = hand.model, hand.model.createData()
    pin.framesForwardKinematics(model, data, hand.S @ q + hand.offset)
    T_obj = obj.T_world_object
    obj_tf = coal.Transform3s(T_obj[:3, :3].copy(), T_obj[:3, 3].copy())
    deepest = 0.0
    for shape in hand.collisions:
        T = T_world_hand @ data.oMf[shape.frame_id].homogeneous @ shape.T_link_shape
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        req.enable_signed_distance = True
        shape_tf = coal.Transform3s(T[:3, :3].copy(), T[:3, 3].copy())
        d = coal.distance(shape.geometry, shape_tf, obj.geometry, obj_tf, req, res)
        deepest = max(deepest, -d)
    return deepest


def equilibrium_residual(plan, obj, gravity) -> float:
    """‖(Σ f + m g, Σ (p − c) × f)‖ in N and N·m."""
    f = plan.forces.f_world
    p = np.array([c.p_world for c in plan.contacts])
    weight = obj.mass * np.asarray(gravity, dtype=float)
    force = f.sum(axis=0) + weight
    moment = np.cross(p - obj.com_world, f).sum(axis=0)
    return float(np.linalg.norm(np.concatenate([force, moment])))


def cone_margins(plan, mu: float, margin: float = defaults.MARGIN) -> np.ndarray:
    fc = plan.forces.f_contact
    return (mu / margin) * fc[:, 2] - np.linalg.norm(fc[:, :2], axis=1)


def joint_torques(hand, T_world_hand: np.ndarray, q: np.ndarray, plan) -> np.ndarray:
    """(n_act,) N·m: Σ_i J_i(q)^T f_i, J_i the world-frame Jacobian of contact point i on its link."""
    model, data = hand.model, hand.model.createData()
    qj = hand.S @ q + hand.offset
    pin.computeJointJacobians(model, data, qj)
    pin.updateFramePlacements(model, data)
    R, t = T_world_hand[:3, :3], T_world_hand[:3, 3]
    tau = np.zeros(hand.n_act)
    for c, f in zip(plan.contacts, plan.forces.f_world, strict=True):
        fid = model.getFrameId(c.link)
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        p_hand = R.T @ (c.p_world - t)
        r = p_hand - data.oMf[fid].translation
        J_point = J[:3] - pin.skew(r) @ J[3:]
        tau += (R @ J_point @ hand.S).T @ f
    return tau
