"""Quasistatics of the linkage finger (Birglen, Laliberté & Gosselin; document 003's contact-force models).

Each phalanx i touches the object at distance k_i (m) from its proximal joint, on its axis, with a frictionless
normal force f_i (N) along the phalanx normal on the flexion side. Virtual work, with the joint springs:
    θa' T_a − τ_s·θ̇ = f·v,   v = J_m θ̇,   [θ̇a, θ̇2, θ̇3] = T θ̇
so  J_mᵀ f = Tᵀ [T_a, 0, 0] − τ_s, i.e. f = J_m⁻ᵀ (Tᵀ t_motor − τ_s): 003's f = J_m⁻ᵀ J_n⁻ᵀ t with its
springs' torques τ_s moved into joint space (003's own formula leaves them out: zero stiffness reproduces it).
A negative f_i is an ejection: that phalanx would have to pull the object to stay in equilibrium.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from app.core.linkage import fourbar
from app.core.linkage.finger import LinkageFinger, LinkageState, checked, closure, transmission_matrix
from app.core.linkage.fourbar import Array


def contact_jacobian(finger: LinkageFinger, theta: ArrayLike, k: ArrayLike) -> Array:
    """J_m (..., 3, 3): normal velocities of the three contact points per joint rate (m/rad).

    From the planar kinematics: J_m[i, j] = (c_i − o_j)·e(θ1 + … + θi) for j ≤ i (the lever of joint j
    projected on phalanx i's axis), which is 003's J_m."""
    th, kk = np.broadcast_arrays(np.asarray(theta, dtype=float), np.asarray(k, dtype=float))
    lengths = np.asarray(finger.phalanges, dtype=float)
    absolute = np.cumsum(th, axis=-1)  # Θ_i, rad
    axes = np.stack([np.cos(absolute), np.sin(absolute)], axis=-1)  # (..., 3, 2)
    joints = np.concatenate([np.zeros(th.shape[:-1] + (1, 2)), np.cumsum(lengths[:2, None] * axes[..., :2, :], -2)], -2)
    contacts = joints + kk[..., None] * axes  # (..., 3, 2)
    lever = contacts[..., :, None, :] - joints[..., None, :, :]  # (..., i, j, 2)
    jm = np.sum(lever * axes[..., :, None, :], axis=-1)
    return np.asarray(np.tril(jm), dtype=float)


def spring_torques(finger: LinkageFinger, theta: ArrayLike) -> Array:
    """τ_s (..., 3), N·m: each joint spring's torque resisting flexion (preload + stiffness·(θ − lower))."""
    th = np.asarray(theta, dtype=float)
    k = np.array([s.stiffness for s in finger.springs])
    pre = np.array([s.preload for s in finger.springs])
    return np.asarray(pre + k * (th - np.asarray(finger.lower)), dtype=float)


def forces_from(jm: Array, t: Array, motor_torque: ArrayLike, springs: Array) -> Array:
    """f (..., 3), N, from J_m, T (..., 3, 3), the motor torque (N·m) and the springs' torques (..., 3)."""
    rhs = np.asarray(motor_torque, dtype=float)[..., None] * t[..., 0, :] - springs
    return np.asarray(np.linalg.solve(np.swapaxes(jm, -1, -2), rhs[..., None])[..., 0], dtype=float)


def joint_torques(finger: LinkageFinger, theta: ArrayLike, motor_torque: float) -> Array:
    """τ (3,), N·m: the torques the motor (through the linkage) and the springs put on θ1, θ2, θ3 together,
    τ = Tᵀ [T_a, 0, 0] − τ_s. What a grasp-force solver must take as fixed for the passive joints: only the
    motor torque is free. Raises where the linkage cannot transmit."""
    state = checked(finger, theta)
    return np.asarray(motor_torque * transmission_matrix(state)[0] - spring_torques(finger, theta), dtype=float)


def phalanx_forces(finger: LinkageFinger, theta: ArrayLike, k: ArrayLike, motor_torque: float) -> Array:
    """003's enveloping model: f1, f2, f3 (N) with every phalanx in contact at k (m), motor torque in N·m:
    J_mᵀ f = τ (`joint_torques`). Raises UnassemblableError / SingularConfigurationError where the linkage
    cannot transmit."""
    tau = joint_torques(finger, theta, motor_torque)
    return np.asarray(np.linalg.solve(contact_jacobian(finger, theta, k).T, tau), dtype=float)


def fingertip_force(finger: LinkageFinger, theta: ArrayLike, k3: float, motor_torque: float) -> float:
    """003's fingertip model: f3 (N) with the finger locked as one body about o1 (the pinch mode's four-bar and
    springs hold θ2, θ3): T_a = f3·J_m[3, 1]; at θ2 = 0, θ3 = 90° − θ1 this is 003's
    f3 = T / ((l1 + l2) sin θ1 + k3)."""
    lever = float(contact_jacobian(finger, theta, [0.0, 0.0, k3])[2, 0])
    return motor_torque / lever


def isotropy_index(forces: ArrayLike) -> Array:
    """003's force-isotropy index 1 − σ/f̄ of the phalanx forces (..., n): σ the population standard deviation."""
    f = np.asarray(forces, dtype=float)
    return np.asarray(1.0 - np.std(f, axis=-1) / np.mean(f, axis=-1), dtype=float)


def transmission_angles(finger: LinkageFinger, theta: ArrayLike, state: LinkageState | None = None) -> Array:
    """μ1, μ2 (..., 2), rad: each four-bar's transmission angle (coupler to rocker) at joint angles θ (or of
    `state`, their closure, when given)."""
    state = closure(finger, theta) if state is None else state
    return np.stack(
        [
            fourbar.transmission_angle(finger.linkage1, state.pose1),
            fourbar.transmission_angle(finger.linkage2, state.pose2),
        ],
        -1,
    )


def range_grid(finger: LinkageFinger, n: int = 19) -> Array:
    """(n, n, 3) joint angles over θ2 × θ3 (each from its lower to its upper stop; θ1 at its lower stop:
    the loops and forces do not depend on θ1)."""
    t2 = np.linspace(finger.lower[1], finger.upper[1], n)
    t3 = np.linspace(finger.lower[2], finger.upper[2], n)
    a, b = np.meshgrid(t2, t3, indexing="ij")
    return np.stack([np.full_like(a, finger.lower[0]), a, b], axis=-1)


def force_map(finger: LinkageFinger, theta: ArrayLike, k: ArrayLike, motor_torque: float) -> Array:
    """f (..., 3), N, over a grid of joint angles and/or contact locations (broadcast), vectorised; NaN where a
    loop cannot close. Negative entries are the ejection region (`ejection_map`)."""
    state = closure(finger, theta)
    jm = contact_jacobian(finger, state.theta, k)
    t = transmission_matrix(state)
    springs = spring_torques(finger, state.theta)
    jm, t = np.broadcast_arrays(jm, t)
    springs = np.broadcast_to(springs, jm.shape[:-1])
    return forces_from(jm, np.nan_to_num(t, nan=0.0), motor_torque, springs) + np.where(
        state.assembled[..., None], 0.0, np.nan
    )


def ejection_map(forces: ArrayLike) -> Array:
    """True where some phalanx force is negative (the finger would push the object out), bool (...)."""
    return np.asarray(np.any(np.asarray(forces) < 0.0, axis=-1))
