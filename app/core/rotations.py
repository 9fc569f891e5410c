"""Rotations: quaternions (w, x, y, z) at every public boundary, converted here and nowhere else.

Pinocchio's own quaternions are (x, y, z, w); handbench never hands those out.
"""

from __future__ import annotations

from typing import cast

import numpy as np


def _shepperd_table() -> np.ndarray:
    """(10, 16): [1, R.flat] @ table = the 4 candidate numerator rows of Shepperd's method, flattened."""

    def lin(const: float = 0.0, **terms: float) -> np.ndarray:
        row = np.zeros(10)
        row[0] = const
        for name, coef in terms.items():
            row[1 + 3 * int(name[1]) + int(name[2])] = coef
        return row

    t = [
        lin(1, m00=1, m11=1, m22=1),
        lin(1, m00=1, m11=-1, m22=-1),
        lin(1, m00=-1, m11=1, m22=-1),
        lin(1, m00=-1, m11=-1, m22=1),
    ]
    a, b, c = lin(m21=1, m12=-1), lin(m02=1, m20=-1), lin(m10=1, m01=-1)
    d, e, f = lin(m01=1, m10=1), lin(m02=1, m20=1), lin(m12=1, m21=1)
    rows = [t[0], a, b, c, a, t[1], d, e, b, d, t[2], f, c, e, f, t[3]]
    return np.array(rows).T


_SHEPPERD = _shepperd_table()


def wxyz_from_matrices(R: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions (w, x, y, z), w >= 0, of (n, 3, 3) rotation matrices.

    Shepperd's method in one matrix product: per matrix, the largest of 4w², 4x², 4y², 4z² (the
    diagonal combinations) picks the numerically stable one of four candidate formulas."""
    R = np.asarray(R, dtype=float).reshape(-1, 9)
    n = len(R)
    X = np.empty((n, 10))
    X[:, 0], X[:, 1:] = 1.0, R
    candidates = (X @ _SHEPPERD).reshape(n, 4, 4)  # row k: the quaternion times 4 q_k
    diagonal = candidates[:, [0, 1, 2, 3], [0, 1, 2, 3]]  # 4 q_k^2
    k = np.argmax(diagonal, axis=1)
    rows = np.arange(n)
    q = candidates[rows, k] / (2.0 * np.sqrt(diagonal[rows, k]))[:, None]
    q *= np.where(q[:, :1] < 0.0, -1.0, 1.0)  # one sign convention: w >= 0
    return cast(np.ndarray, q / np.linalg.norm(q, axis=1, keepdims=True))


def matrices_from_wxyz(wxyz: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotation matrices of (n, 4) quaternions (w, x, y, z); the inverse of `wxyz_from_matrices`."""
    q = np.asarray(wxyz, dtype=float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1),
        ],
        axis=1,
    )
