"""The Ferrari-Canny epsilon metric: the radius of the largest origin-centred ball inside the GWS.

In N per N of total normal force (Ferrari & Canny 1992), the GWS being the hull of the primitive
wrenches (wrenches.py). Epsilon is exact (equal to the full 6-D hull's nearest facet to ~1e-14
relative in the tests; the value returned is always the offset of a true supporting plane of the
GWS, so never below epsilon). It is found by expanding an inner polytope toward the origin (EPA, see
`epsilon_of_wrenches`), which hulls only the wrenches the nearest facets ask for: at 10 opposed
contacts about a third of them. The hull it grows is our own (`_epa.c`, compiled C), several times
cheaper per facet than rebuilding scipy's qhull. A nearly round GWS (contacts all around the object)
still needs most wrenches, so there the gain over the full hull is smallest (tests/benchmarks/
bench_quality.py and the README hold the measured numbers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import ConvexHull, QhullError

from app.core.grasp import Contact
from app.core.quality import _epa
from app.core.quality.wrenches import primitive_wrenches, wrench_rank


@dataclass(frozen=True)
class EpsilonResult:
    """The Ferrari-Canny epsilon metric."""

    value: float
    """N per N of total normal force (torques scaled by `length`); 0 for degenerate / open grasps."""
    reason: str
    """Why epsilon is 0; empty otherwise."""
    direction: np.ndarray
    """(6,) unit wrench direction of the weakest facet (zeros if degenerate)."""
    length: float
    """m, the torque scale used."""
    n_wrenches: int
    """Number of primitive wrenches."""
    n_hull_points: int
    """Primitive wrenches in the inner polytope when the search stopped."""
    iterations: int
    """Support-point additions."""


def epsilon(
    contacts: Sequence[Contact],
    mu: npt.ArrayLike,
    p_world_ref: npt.ArrayLike,
    *,
    n_edges: int = 8,
    length: float | None = None,
    tol: float = 1e-10,
    R_world_ref: np.ndarray | None = None,
) -> EpsilonResult:
    """Ferrari-Canny epsilon of frictional point contacts (see the module docstring); `R_world_ref`: the
    object's orientation, which orients the cone pyramids (`primitive_wrenches`)."""
    W, length = primitive_wrenches(contacts, mu, p_world_ref, n_edges=n_edges, length=length, R_world_ref=R_world_ref)
    return epsilon_of_wrenches(W, length, tol)


def epsilon_of_wrenches(
    W: np.ndarray, length: float = 1.0, tol: float = 1e-10, *, rank: int | None = None
) -> EpsilonResult:
    """Exact epsilon of the hull of (N, 6) wrenches by expansion of an inner polytope toward the origin.

    1. An upper bound: support values of 512 fixed unit directions D in one matrix product,
       min_k h(d_k) >= epsilon (h(u) = max_j u . w_j). A bound at or below 0 means the origin is out.
    2. Expansion (EPA, in the compiled `_epa`): from a simplex of the wrenches, take the inner
       polytope's facet nearest the origin and its support over ALL wrenches; if the support exceeds
       the facet's offset by more than `tol` (of the largest wrench coordinate), the support point joins
       the polytope, else that facet supports the GWS and its offset is epsilon. Only the wrenches the
       nearest facets ask for are ever hulled.
    3. Polish (also in `_epa`): the facets within `tol` of the nearest are refitted to the original
       wrenches at their vertices and their true supports h(u) taken; the smallest, or the sampled bound
       if smaller, is returned: the offset of a supporting plane of the GWS itself (never below
       epsilon), and epsilon to rounding but for near-ties within the joggle.

    The expansion works on a copy of W joggled by `_JOGGLE` of the largest coordinate (primitive
    wrenches are degenerate: each contact's lie in a 2-D plane). If it meets a floating-point
    inconsistency, the full qhull hull of W (the baseline) is taken instead.
    """
    W = np.ascontiguousarray(W, dtype=float)
    scale = max(float(np.abs(W).max()), 1e-300)
    rank = wrench_rank(W) if rank is None else rank  # the caller's, when it has it
    if rank < 6:
        return EpsilonResult(
            0.0, f"degenerate grasp: the wrenches span only {rank} of 6 dimensions", np.zeros(6), length, len(W), 0, 0
        )
    gap = tol * scale
    h_dir = (W @ _DIRECTIONS.T).max(axis=0)
    k = int(np.argmin(h_dir))
    value, u, members, iterations = float(h_dir[k]), _DIRECTIONS[k], 0, 0
    if value > gap:
        P = W + _joggle(W.shape) * (_JOGGLE * scale)
        status, _, value, direction, _, _, _, members, iterations = _epa.expand(P, W, value, u, gap, gap)
        u = np.frombuffer(direction)
        if status == _EPA_ERROR:
            try:
                value, u, members = *_nearest_facet_of_hull(W), len(W)
            except QhullError as e:
                return EpsilonResult(
                    0.0,
                    f"degenerate grasp: qhull failed ({str(e).splitlines()[0]})",
                    np.zeros(6),
                    length,
                    len(W),
                    len(W),
                    iterations,
                )
    if value <= gap:
        return EpsilonResult(
            0.0,
            "not force closure: the origin is not strictly inside the grasp wrench space",
            np.zeros(6),
            length,
            len(W),
            members,
            iterations,
        )
    return EpsilonResult(value, "", u.copy(), length, len(W), members, iterations)


_N_DIRECTIONS = 500  # random unit directions sampled for the upper bound (plus the 12 +-axes)
_JOGGLE = 1e-9  # of the largest wrench coordinate, the perturbation of the expansion's copy of the wrenches
_EPA_ERROR = 2  # _epa.expand's status when floating point broke the hull's topology


def _unit_directions(n: int, seed: int = 0) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 6))
    return np.vstack([np.eye(6), -np.eye(6), d / np.linalg.norm(d, axis=1, keepdims=True)])


_DIRECTIONS = _unit_directions(_N_DIRECTIONS)
_JOGGLES = np.random.default_rng(0).uniform(-1.0, 1.0, (4096, 6))  # fixed, so epsilon is deterministic


def _joggle(shape: tuple[int, ...]) -> np.ndarray:
    """A fixed uniform [-1, 1] perturbation of the given (N, 6) shape."""
    return _JOGGLES[: shape[0]] if shape[0] <= len(_JOGGLES) else np.random.default_rng(0).uniform(-1, 1, shape)


def _nearest_facet_of_hull(W: np.ndarray) -> tuple[float, np.ndarray]:
    """(offset, outward unit normal) of the full qhull hull's facet nearest the origin (raises QhullError)."""
    hull = ConvexHull(W)
    j = int(np.argmin(-hull.equations[:, 6]))
    return float(-hull.equations[j, 6]), hull.equations[j, :6].copy()


def epsilon_hull_baseline(W: np.ndarray) -> float:
    """Reference epsilon: the full 6-D qhull of all wrenches, nearest facet (0 if the origin is outside)."""
    try:
        return max(0.0, _nearest_facet_of_hull(W)[0])
    except QhullError:
        return 0.0
