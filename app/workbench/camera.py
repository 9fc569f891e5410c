"""Framing the view: where the camera goes so the hand and the object fill the part of the canvas the
panel leaves free, looking from a preset direction (issue 13, "Frame the view").

The fit is exact for a pinhole camera: with the camera's axes r (right), v (up), f (forward) fixed by
the view direction, a point p at camera-frame coordinates (X, Y, Z) = ((p - c)·r, (p - c)·v, (p - c)·f)
is drawn inside the free rectangle when -t_left Z <= X <= t_right Z and -t_half Z <= Y <= t_half Z —
linear in the camera position c. The closest camera that keeps every point inside is a 3-variable
linear program (`fit_view`); the panel's width only moves t_right.

Pixels here are CSS pixels of the canvas (viser reports the canvas size and the vertical field of view
with the camera; `CameraShot`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

UP = np.array([0.0, 0.0, 1.0])  # the workbench's world up (viser camera up_direction)
PANEL_PX = 320 + 16  # the control panel: viser's "medium" control_width (20 em of 16 px) and its margin
MARGIN_PX = 24  # free pixels kept around the subject
DEFAULT_FOV = math.radians(75.0)  # viser's initial vertical field of view
DEFAULT_CANVAS = (1280, 800)  # px, assumed until the browser reports its canvas
PRESETS = ("isometric", "palm", "side", "top")
NEAR = 0.02  # m, the closest a framed point comes to the camera (viser clips at 0.01)


@dataclass(frozen=True)
class CameraShot:
    """What the camera must show, and on what."""

    fov: float = DEFAULT_FOV  # rad, vertical field of view
    canvas: tuple[int, int] = DEFAULT_CANVAS  # px, width and height of the canvas
    panel_px: float = PANEL_PX  # px covered by the panel at the canvas's right edge
    margin_px: float = MARGIN_PX

    @classmethod
    def on_canvas(cls, fov: float, canvas: tuple[int, int], pixel_ratio: float) -> CameraShot:
        """The shot on a canvas as viser reports it: in drawing-buffer pixels, which are CSS pixels times the
        screen's `pixel_ratio` (devicePixelRatio) times viser's adaptive resolution factor (0.75–1: it lowers
        the resolution when frames are slow). The panel and margins are CSS pixels, so they are scaled by the
        ratio at factor 1: on a HiDPI screen the panel keeps its true share of the canvas, and when viser has
        lowered its resolution the allowance is up to a third larger than the panel (the subject a little
        smaller), never smaller."""
        return cls(fov=fov, canvas=canvas, panel_px=PANEL_PX * pixel_ratio, margin_px=MARGIN_PX * pixel_ratio)


@dataclass(frozen=True)
class CameraPose:
    """A fitted camera: position, the point it looks at (its orbit centre) and its up direction."""

    position: np.ndarray  # (3,) m, world
    look_at: np.ndarray  # (3,) m, world
    up: np.ndarray  # (3,) world up (the camera's roll keeps it vertical on screen)


def camera_axes(direction: np.ndarray, up: np.ndarray = UP) -> np.ndarray:
    """(3, 3) rows r (right), v (up on screen), f (forward) of a camera looking along -`direction`
    (`direction`: from the subject towards the camera)."""
    f = -np.asarray(direction, dtype=float)
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-6:  # looking straight along up: any right will do
        r = np.cross(f, np.array([0.0, 1.0, 0.0]))
    r /= np.linalg.norm(r)
    return np.stack([r, np.cross(r, f), f])


def free_tangents(shot: CameraShot) -> tuple[float, float, float]:
    """tan of the angles from the optical axis to the free rectangle's left, right and top edges."""
    width, height = shot.canvas
    focal = height / 2 / math.tan(shot.fov / 2)
    left = (width / 2 - shot.margin_px) / focal
    right = (width / 2 - shot.panel_px - shot.margin_px) / focal  # negative when the panel covers the middle
    half = (height / 2 - shot.margin_px) / focal
    if left + right <= 0 or half <= 0:
        raise ValueError(f"canvas {width}x{height} px leaves no room beside a {shot.panel_px:.0f} px panel")
    return left, right, half


def fit_view(points: np.ndarray, direction: np.ndarray, shot: CameraShot = CameraShot()) -> CameraPose:
    """The closest camera looking along -`direction` that draws every point of `points` ((n, 3) m,
    world) inside the canvas part the panel leaves free, `margin_px` from its edges."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) == 0 or not np.all(np.isfinite(p)):
        raise ValueError("fit_view needs at least one finite point")
    axes = camera_axes(direction)
    centre = (p.min(0) + p.max(0)) / 2
    local = (p - centre) @ axes.T  # (n, 3): x, y, z in the camera's axes, about the centre
    t_left, t_right, t_half = free_tangents(shot)
    # unknowns: the camera c = centre + axes.T @ (cx, cy, cz); each point gives four half-planes
    x, y, z = local.T
    one = np.ones_like(x)
    zero = np.zeros_like(x)
    rows = [
        (np.stack([-one, zero, t_right * one], 1), t_right * z - x),  # X <= t_right Z
        (np.stack([one, zero, t_left * one], 1), t_left * z + x),  # -X <= t_left Z
        (np.stack([zero, -one, t_half * one], 1), t_half * z - y),  # Y <= t_half Z
        (np.stack([zero, one, t_half * one], 1), t_half * z + y),  # -Y <= t_half Z
        (np.stack([zero, zero, one], 1), z - NEAR),  # in front of the near plane
    ]
    A = np.concatenate([a for a, _ in rows])
    b = np.concatenate([b for _, b in rows])
    span = float(np.max(p.max(0) - p.min(0))) or 1e-3
    result = linprog(c=[0.0, 0.0, -1.0], A_ub=A, b_ub=b, bounds=[(None, None)] * 2 + [(-100 * span, None)])
    if result.status != 0:
        raise ValueError(f"no camera frames these points: {result.message}")
    cz = float(result.x[2])
    Z = z - cz  # given the distance, the free offsets across the axis are intervals: take their middles
    cx = (np.max(x - t_right * Z) + np.min(x + t_left * Z)) / 2
    cy = (np.max(y - t_half * Z) + np.min(y + t_half * Z)) / 2
    position = centre + axes.T @ np.array([cx, cy, cz])
    depth = float(np.median(z) - cz)  # look at the subject's middle depth along the axis (the orbit centre)
    return CameraPose(position, position + depth * axes[2], UP.copy())


def project(points: np.ndarray, pose: CameraPose, shot: CameraShot) -> np.ndarray:
    """(n, 2) canvas pixels (x right, y down) of `points` seen from `pose` — the inverse check of `fit_view`."""
    axes = camera_axes(pose.position - pose.look_at, pose.up)
    local = (np.asarray(points, dtype=float).reshape(-1, 3) - pose.position) @ axes.T
    width, height = shot.canvas
    focal = height / 2 / math.tan(shot.fov / 2)
    return np.stack([width / 2 + focal * local[:, 0] / local[:, 2], height / 2 - focal * local[:, 1] / local[:, 2]], 1)


def preset_direction(name: str, center: np.ndarray, focus: np.ndarray, isometric: np.ndarray) -> np.ndarray:
    """Unit vector from the subject to the camera for a view preset.

    isometric: `isometric` (the default view, `drawing.view_direction`); palm: from the object's side
    along the line from the hand's centre to the object (the palm's face, where the object is held);
    side: horizontal, at right angles to that line; top: from above (tilted 1 % so the camera's up stays
    defined)."""
    if name not in PRESETS:
        raise ValueError(f"unknown view {name!r}; valid: {', '.join(PRESETS)}")
    toward = np.asarray(focus, dtype=float) - np.asarray(center, dtype=float)
    if np.linalg.norm(toward) < 1e-6:
        toward = np.asarray(isometric, dtype=float)
    toward = toward / np.linalg.norm(toward)
    if name == "isometric":
        d = np.asarray(isometric, dtype=float)
    elif name == "palm":
        d = toward
    elif name == "side":
        d = np.cross(UP, toward)
        if np.linalg.norm(d) < 1e-6:  # the object straight above the palm: any horizontal
            d = np.array([1.0, 0.0, 0.0])
    else:
        horizontal = toward - (toward @ UP) * UP
        tilt = horizontal / np.linalg.norm(horizontal) if np.linalg.norm(horizontal) > 1e-6 else np.array([0, -1.0, 0])
        d = UP + 0.01 * tilt
    return d / np.linalg.norm(d)
