"""Types of the compiled expansion (app/core/quality/_epa.c, whose header comment documents it)."""

import numpy as np

def expand(
    points: np.ndarray, wrenches: np.ndarray, upper: float, u_upper: np.ndarray, gap: float, within: float
) -> tuple[int, float, float, bytes, bytes, bytes, bytes, int, int]:
    """(status, lower, value, direction, vertices, normals, offsets, n_members, iterations); see _epa.c."""
