"""Primitive wrenches: each contact's friction cone as `n_edges` edges of unit normal force.

The cones are replaced by grasp.cone_edges (inscribed, so conservative); edge j of contact i gives the
wrench w = (f, (p_i - p_ref) x f / L), f = R_i e_j, with torques divided by a characteristic length L (m)
so force and torque are commensurate (default: the largest distance from p_ref to a contact; pass
GraspObject.characteristic_length for the object's largest radius). The L1 grasp wrench space (GWS) is
the convex hull of all primitive wrenches (total normal force <= 1).

A pyramid is not symmetric about its normal, so where its edges point decides epsilon (by a few %) and,
at the boundary, closure. A contact's own frame takes its tangents from the world axes
(grasp.frame_from_normal), so the same grasp turned as a whole would read another epsilon: the Grasps tab,
which turns the object instead of the hand, showed values a few % off the search's. With `R_world_ref`
(the object's orientation) the edges take their tangents from the object's axes instead, so epsilon and
closure depend only on where the contacts lie on the object.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from app.core.errors import InvalidInputError
from app.core.grasp import Contact, check_friction, cone_edges, frames_from_normals


def primitive_wrenches(
    contacts: Sequence[Contact],
    mu: npt.ArrayLike,
    p_world_ref: npt.ArrayLike,
    *,
    n_edges: int = 8,
    length: float | None = None,
    margin: float = 1.0,
    R_world_ref: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """((m n_edges, 6) wrenches, length L in m): unit-normal-force cone edges, torques divided by L.
    `R_world_ref` (3, 3): the frame whose axes orient each pyramid about its normal (see the module docstring);
    None: each contact's own frame (world axes)."""
    if not contacts:
        raise InvalidInputError("no contacts: quality needs at least one contact", field="contacts")
    mu = check_friction(mu, margin, len(contacts))
    ref = np.asarray(p_world_ref, dtype=float).reshape(3)
    if length is None:
        length = max(float(np.max([np.linalg.norm(c.p_world - ref) for c in contacts])), 1e-9)
    if not (math.isfinite(length) and length > 0):
        raise InvalidInputError(f"characteristic length must be > 0 (m), got {length}", field="length")
    R = np.array([c.R_world_contact for c in contacts])  # (m, 3, 3)
    if R_world_ref is not None:  # the same normals, tangents from the reference frame's axes
        R_ref = np.asarray(R_world_ref, dtype=float).reshape(3, 3)
        R = R_ref @ frames_from_normals(R[:, :, 2] @ R_ref)  # n_ref = R_ref^T n, row-wise
    r = np.array([c.p_world for c in contacts]) - ref  # (m, 3) lever arms
    if np.all(mu == mu[0]):
        f = np.matmul(R, cone_edges(mu[0], n_edges, margin).T).transpose(0, 2, 1)  # (m, n_edges, 3) world forces
    else:
        f = np.einsum("mij,mkj->mki", R, np.array([cone_edges(mu_i, n_edges, margin) for mu_i in mu]))
    W = np.empty((len(contacts), n_edges, 6))
    W[:, :, :3] = f
    rx, ry, rz = (r[:, None, k] / length for k in range(3))  # r x f / L, written out: np.cross costs 5x more here
    fx, fy, fz = f[:, :, 0], f[:, :, 1], f[:, :, 2]
    W[:, :, 3] = ry * fz - rz * fy
    W[:, :, 4] = rz * fx - rx * fz
    W[:, :, 5] = rx * fy - ry * fx
    return W.reshape(-1, 6), float(length)


def wrench_rank(W: np.ndarray) -> int:
    """Numerical rank of (N, 6) wrenches, scaled by their largest coordinate (tolerance 1e-9): the one rank
    closure and epsilon both need (6 for a grasp that can resist every wrench); plan_grasp computes it once."""
    return int(np.linalg.matrix_rank(W / max(float(np.abs(W).max()), 1e-300), tol=1e-9))
