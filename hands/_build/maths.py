"""Small maths for the hand builders: rotations, homogeneous transforms, URDF angles, inertias.

Plain numpy; every transform is a (4, 4) homogeneous matrix, lengths in m, angles in rad.
"""

from __future__ import annotations

import math

import numpy as np

DEG = math.pi / 180.0  # rad per degree
G = 9.81  # m/s^2, gravity used for derived masses / weights


def rot_x(a: float) -> np.ndarray:
    """(3, 3) rotation by `a` rad about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """(3, 3) rotation by `a` rad about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def axes(x, y, z) -> np.ndarray:
    """(3, 3) rotation whose columns are the given (axis-aligned) x, y and z axes."""
    return np.column_stack([x, y, z]).astype(float)


def frame_from_axes(x_axis, z_hint) -> np.ndarray:
    """Rotation whose x axis is `x_axis` and whose z axis is `z_hint` made orthogonal to it."""
    x = np.asarray(x_axis, float)
    x = x / np.linalg.norm(x)
    z = np.asarray(z_hint, float)
    z = z - (z @ x) * x
    z = z / np.linalg.norm(z)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def rpy_of(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    sp = -R[2, 0]
    sp = max(-1.0, min(1.0, sp))
    pitch = math.asin(sp)
    if abs(sp) < 1.0 - 1e-12:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return roll, pitch, yaw


def quat_wxyz_of(R: np.ndarray) -> list[float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    if w > 1e-6:
        x = (R[2, 1] - R[1, 2]) / (4 * w)
        y = (R[0, 2] - R[2, 0]) / (4 * w)
        z = (R[1, 0] - R[0, 1]) / (4 * w)
    else:
        x = math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
        y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 1])
        z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[0, 2])
    return [w, x, y, z]


def T_of(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(4, 4) transform with rotation `R` (identity if None) and translation `p` (m)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def Tx(a: float) -> np.ndarray:
    """Translation by `a` m along x (a D-H link length)."""
    return T_of(p=(a, 0.0, 0.0))


def Rx_T(a: float) -> np.ndarray:
    """Rotation by `a` rad about x as a transform (a D-H twist)."""
    return T_of(rot_x(a))


def origin_of(T: np.ndarray) -> tuple[tuple[float, ...], tuple[float, float, float]]:
    """URDF `<origin>` (xyz in m, rpy in rad) of a transform."""
    return tuple(float(v) for v in T[:3, 3]), rpy_of(T[:3, :3])


def cyl_inertia(m: float, r: float, length: float) -> np.ndarray:
    """Solid cylinder of mass `m` kg, radius `r` and `length` m, axis along local z, about its centre."""
    a = m * (3 * r * r + length * length) / 12.0
    return np.diag([a, a, m * r * r / 2.0])


def box_inertia(m: float, size) -> np.ndarray:
    """Solid box of mass `m` kg and full extents `size` (x, y, z) m, about its centre."""
    x, y, z = size
    return np.diag([m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12])


def sphere_inertia(m: float, r: float) -> np.ndarray:
    """Solid sphere of mass `m` kg and radius `r` m."""
    return np.eye(3) * (2.0 / 5.0) * m * r * r
