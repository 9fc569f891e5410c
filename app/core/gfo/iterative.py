"""Document 000's iterative method: F = -G^+ F_0 + (I - G^+ G) alpha, alpha_{k+1} = beta alpha_k.

From alpha_0, until every force lies in its margin-tightened friction cone. As in the document, alpha
weights the contact *normals*: it has alpha_i at contact i's normal component and 0 at its tangential
ones, so the internal forces squeeze the object along the normals (and do not depend on how the
tangents x, y are chosen); alpha_0 is one weight (N) for every contact or one per contact.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import numpy.typing as npt

from app.core.budget import checkpoint
from app.core.errors import InvalidInputError
from app.core.gfo.problem import ForceProblem
from app.core.gfo.solution import ForceSolution, force_solution, indices, torque_words
from app.core.grasp import cone_margin


def solve_iterative(p: ForceProblem, alpha0: npt.ArrayLike, beta: float, max_iter: int, start: float) -> ForceSolution:
    """Document 000: f_k = -G^+ w + beta^k (I - G^+ G) alpha_0, alpha_0 on the normals, until f_k is in the cones.

    Each contact's worst cone condition h_i(s) = min((mu/lambda) f_n - ||f_t||, f_n) along f = -G^+ w + s d is
    concave in the scale s (linear minus a norm): once it is negative and no larger than at the previous
    scaling (to rounding), it only falls from there, and no further scaling can succeed — the method stops
    and says so.
    """
    if not beta > 1:
        raise InvalidInputError(f"beta must be > 1, got {beta}", field="beta")
    G = p.G
    if not np.all(np.isfinite(G)):
        raise InvalidInputError(
            "the contacts' grasp matrix is not finite (a contact position, frame or the reference point is)",
            field="contacts",
        )
    try:
        G_pinv = np.linalg.pinv(G)
    except np.linalg.LinAlgError as exc:  # LAPACK's SVD gave up: a numerically degenerate contact set
        raise InvalidInputError(
            f"the contacts' grasp matrix is numerically degenerate ({exc})", field="contacts"
        ) from None
    particular = -G_pinv @ p.w_ext
    normals = np.arange(p.n_contacts) * p.k + 2  # where each f_n sits in f
    weights = _alpha(alpha0, p.n_contacts)
    internal = -G_pinv @ (G[:, normals] @ weights)  # (I - G^+ G) alpha_0 with alpha_0 on the normals
    internal[normals] += weights
    previous = None
    for k in range(max_iter + 1):
        checkpoint()
        f = particular + beta**k * internal  # alpha_k = beta^k alpha_0
        h = _worst_cone_condition(p, f)
        if np.all(h >= 0):
            return force_solution(p, f, "iterative", k, start, *_limit_check(p, f))
        if previous is not None and np.any(stuck := (h < 0) & (h <= previous + 1e-12 * _scale(f))):
            reason = (
                f"friction: document 000's iterative method cannot reach the tightened cones: scaling its "
                f"internal forces (I - G+ G) alpha along the normals pushes contact(s) {indices(stuck)} "
                f"further out (after {k} scalings); method 'socp' searches all internal forces"
            )
            return force_solution(p, f, "iterative", k, start, ("friction",), (), reason)
        previous = h
    reason = f"friction: no forces inside the tightened cones after {max_iter} scalings of alpha (beta = {beta})"
    return force_solution(p, f, "iterative", max_iter, start, ("friction",), (), reason)


def _scale(f: np.ndarray) -> float:
    """N, the size of a force set: rounding in its cone conditions is ~1e-16 of this."""
    return float(np.max(np.abs(f), initial=0.0))


def _alpha(alpha0: npt.ArrayLike, m: int) -> np.ndarray:
    """(m,) N, document 000's initial weights of the contact normals: a scalar for every contact or one each."""
    a = np.asarray(alpha0, dtype=float).reshape(-1)
    if a.size not in (1, m) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InvalidInputError(
            f"alpha0 must be one positive number or one per contact ({m}), got {alpha0!r}", field="alpha0"
        )
    return np.broadcast_to(a, (m,))


def _worst_cone_condition(p: ForceProblem, f: np.ndarray) -> np.ndarray:
    """(m,) N, min(cone margin, f_n) per contact: >= 0 where the force is inside its tightened cone."""
    fc = f.reshape(p.n_contacts, p.k)
    return cast(np.ndarray, np.minimum(cone_margin(fc, p.mu, p.margin, p.torsion_mu, checked=False), fc[:, 2]))


def _limit_check(p: ForceProblem, f: np.ndarray) -> tuple[tuple[str, ...], tuple[str, ...], str]:
    """Causes, limiting joints and reason for a force set that meets the cones (iterative method)."""
    causes: list[str] = []
    joints: tuple[str, ...] = ()
    words: list[str] = []
    if p.J_h is not None:
        assert p.tau_offset is not None and p.tau_max is not None  # force_problem sets them with J_h
        tau = p.tau_offset + p.J_h.T @ f
        over = np.abs(tau) > p.tau_max
        if over.any():
            joints = tuple(str(j) for j in np.asarray(p.joint_names)[over])
            causes.append("torque")
            words.append(torque_words(joints, tau[over], p.tau_max[over]))
    fn = f.reshape(p.n_contacts, p.k)[:, 2]
    if p.f_max is not None and np.any(fn > p.f_max):
        causes.append("force_cap")
        words.append("force_cap: normal force above f_max at contact(s) " + indices(fn > p.f_max))
    return tuple(causes), joints, "; ".join(words)
