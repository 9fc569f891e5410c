"""Plausibility of a hand file: effort limits, inertias and mimic ranges no real hand can have.

A URDF exported from CAD or copied from a template often carries placeholder numbers (efforts of 10,
100 or 1,000 N·m on finger joints, 1 kg·m² on 20 g links). Loaded as they are, they give payloads of
hundreds of kilograms and torques of several N·m. They are flagged here, never refused: the file still
loads, and `HandModel.flags` lets every result that depends on a flagged value say so.

Criteria (thresholds in `app.core.defaults`):
- effort: the force the limit produces at its largest lever, effort / lever, above MAX_FINGERTIP_FORCE. The
  lever is the largest distance, along the kinematic chain, from the joint's origin to a point of the links it
  moves (link origins and collision / visual primitive extents): an upper bound of the lever arm in any
  configuration, so a flag never depends on the pose. Prismatic joints: the effort is the force itself.
- inertia: the principal moments must be >= 0 and satisfy the triangle inequality (I1 + I2 >= I3), and the
  largest may not exceed INERTIA_SIZE_FACTOR * m * r², r = the radius of the link's geometry about its COM
  (every mass element lies within r of the COM, so no body can exceed m r²). Links without geometry skip the
  size test. mass: a link without mass but with inertia.
- mimic_range: a coupled joint whose source's range maps (multiplier, offset) outside its own limits by more
  than MIMIC_RANGE_TOLERANCE.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from app.core.defaults import INERTIA_SIZE_FACTOR, MAX_FINGERTIP_FORCE, MIMIC_RANGE_TOLERANCE, MIMIC_RANGE_TOLERANCE_M
from app.core.urdf import UrdfDoc, UrdfJoint, UrdfShape

if TYPE_CHECKING:
    from app.core.hand import CollisionShape, JointInfo

MIN_LEVER = 1e-3  # m: a joint moving less than this (no geometry below it) has no lever to judge
TRIANGLE_TOLERANCE = 1e-3  # relative to the largest principal moment: rounding in the file's digits
Sphere = tuple[np.ndarray, float]  # a bounding sphere: centre (3,) m in the link frame, radius m


@dataclass(frozen=True)
class Flag:
    """One implausible value of a hand file; the hand still loads."""

    kind: str  # effort | inertia | mass | mimic_range
    joint: str | None  # the joint it is about (effort, mimic_range), else None
    link: str | None  # the link it is about (inertia, mass), else None
    value: float  # what was found, in `unit`: N at the lever, kg·m² principal moment, rad / m beyond the limit
    limit: float  # the threshold it passes, in `unit`
    unit: str  # N | kg·m² | rad | m
    message: str  # one sentence naming the value, the criterion and the consequence

    def as_dict(self) -> dict[str, Any]:
        """JSON form (the API's `flags` entries and the upload manifest)."""
        return {
            "kind": self.kind,
            "joint": self.joint,
            "link": self.link,
            "value": float(self.value),
            "limit": float(self.limit),
            "unit": self.unit,
            "message": self.message,
        }


def hand_flags(doc: UrdfDoc, joints: Sequence[JointInfo], collisions: Sequence[CollisionShape]) -> tuple[Flag, ...]:
    """Every flag of a hand: effort limits, inertias, mimic ranges (in that order)."""
    spheres = _spheres(doc, collisions)
    return (*effort_flags(doc, joints, spheres), *inertia_flags(doc, spheres), *mimic_range_flags(joints))


# ---- effort -------------------------------------------------------------------------------------------------------
def effort_flags(doc: UrdfDoc, joints: Sequence[JointInfo], spheres: dict[str, list[Sphere]]) -> list[Flag]:
    """Joints whose effort limit, at the largest lever it can act on, pushes more than MAX_FINGERTIP_FORCE."""
    reach = _reach(doc, spheres)
    child = {j.name: j.child for j in doc.joints}
    flags = []
    for j in joints:
        if j.effort_limit is None:
            continue
        if j.type == "prismatic":
            force, lever = j.effort_limit, None
        else:
            lever = reach[child[j.name]]
            if lever < MIN_LEVER:
                continue
            force = j.effort_limit / lever
        if force > MAX_FINGERTIP_FORCE:
            message = _effort_message(j, force, lever)
            flags.append(Flag("effort", j.name, None, force, MAX_FINGERTIP_FORCE, "N", message))
    return flags


def _effort_message(j: JointInfo, force: float, lever: float | None) -> str:
    if lever is None:
        what = f"effort limit {j.effort_limit:g} N is a jaw force of {force:.0f} N"
    else:
        what = (
            f"effort limit {j.effort_limit:g} N·m pushes at least {force:.0f} N even at the farthest point "
            f"it moves ({lever * 1e3:.0f} mm away)"
        )
    return (
        f"joint '{j.name}': {what}, above {MAX_FINGERTIP_FORCE:g} N — likely a placeholder; "
        f"payloads and torque checks bounded by it are not meaningful"
    )


def _reach(doc: UrdfDoc, spheres: dict[str, list[Sphere]]) -> dict[str, float]:
    """link -> largest distance along the chain from the link's origin to a point of it or its descendants, m.

    One post-order pass over the tree (linear in links): reach(L) = max(extent(L), |t_K| + reach(child K)).
    """
    children: dict[str, list[UrdfJoint]] = {link: [] for link in doc.links}
    for j in doc.joints:
        children[j.parent].append(j)
    order, stack = [], [doc.root_link]
    while stack:  # pre-order; reversed, every child comes before its parent
        link = stack.pop()
        order.append(link)
        stack.extend(j.child for j in children[link])
    reach: dict[str, float] = {}
    for link in reversed(order):
        extent = max((float(np.linalg.norm(c)) + r for c, r in spheres.get(link, ())), default=0.0)
        below = (float(np.linalg.norm(j.origin[:3, 3])) + reach[j.child] for j in children[link])
        reach[link] = max(extent, max(below, default=0.0))
    return reach


# ---- inertia ------------------------------------------------------------------------------------------------------
def inertia_flags(doc: UrdfDoc, spheres: dict[str, list[Sphere]]) -> list[Flag]:
    """Links whose inertia their mass and size cannot have, and massless links with inertia."""
    flags = []
    for link, inertial in doc.inertials.items():
        moments = np.linalg.eigvalsh(inertial.inertia)  # ascending
        biggest = float(np.max(np.abs(moments)))
        if inertial.mass <= 0.0:
            if biggest > 0.0:
                flags.append(
                    Flag(
                        "mass",
                        None,
                        link,
                        biggest,
                        0.0,
                        "kg·m²",
                        f"link '{link}' has no mass but an inertia of {biggest:.3g} kg·m²; "
                        f"its dynamics are inconsistent",
                    )
                )
            continue
        if flag := _inertia_flag(doc, link, inertial.mass, moments, inertial.T_link_com[:3, 3], spheres):
            flags.append(flag)
    return flags


def _inertia_flag(
    doc: UrdfDoc, link: str, mass: float, moments: np.ndarray, com: np.ndarray, spheres: dict[str, list[Sphere]]
) -> Flag | None:
    i1, i2, i3 = (float(m) for m in moments)
    tol = TRIANGLE_TOLERANCE * abs(i3)
    if i1 < -tol:
        return Flag(
            "inertia",
            None,
            link,
            i1,
            0.0,
            "kg·m²",
            f"link '{link}': principal moment {i1:.3g} kg·m² is negative; no body has it",
        )
    if i1 + i2 < i3 - tol:
        return Flag(
            "inertia",
            None,
            link,
            i3,
            i1 + i2,
            "kg·m²",
            f"link '{link}': principal moments {i1:.3g}, {i2:.3g}, {i3:.3g} kg·m² break the triangle "
            f"inequality (I1 + I2 >= I3); no body has them",
        )
    if not spheres.get(link):
        return None  # no geometry: its size is unknown
    r = _radius_about(com, spheres[link])
    if i3 <= INERTIA_SIZE_FACTOR * mass * r**2:
        return None
    r = max(r, _visual_mesh_radius(doc, link, com))  # meshes read only for a link that would be flagged
    bound = INERTIA_SIZE_FACTOR * mass * r**2
    if i3 <= bound:
        return None
    return Flag(
        "inertia",
        None,
        link,
        i3,
        bound,
        "kg·m²",
        f"link '{link}': principal moment {i3:.3g} kg·m² is more than {INERTIA_SIZE_FACTOR:g} m r² = "
        f"{bound:.3g} kg·m² for its {mass * 1e3:.4g} g within {r * 1e3:.0f} mm of its COM — likely a "
        f"placeholder; dynamics (inverse-dynamics torques, gravity loads) are not meaningful",
    )


def _radius_about(point: np.ndarray, spheres: Iterable[Sphere]) -> float:
    return max((float(np.linalg.norm(np.asarray(c) - point)) + r for c, r in spheres), default=0.0)


def _visual_mesh_radius(doc: UrdfDoc, link: str, com: np.ndarray) -> float:
    from app.core.errors import MeshError
    from app.core.geometry import load_mesh_file

    r = 0.0
    for shape in doc.visuals:
        if shape.link != link or shape.kind != "mesh" or shape.mesh_path is None:
            continue
        try:
            vertices = np.asarray(load_mesh_file(shape.mesh_path, shape.scale).vertices, dtype=float)
        except MeshError:
            continue  # an unreadable visual mesh only matters to the viewer
        points = vertices @ shape.T_link_shape[:3, :3].T + shape.T_link_shape[:3, 3]
        r = max(r, float(np.max(np.linalg.norm(points - com, axis=1))))
    return r


# ---- geometry ------------------------------------------------------------------------------------------------------
def _spheres(doc: UrdfDoc, collisions: Sequence[CollisionShape]) -> dict[str, list[Sphere]]:
    """link -> [(centre in the link frame (3,), radius m)] bounding its collision shapes and visual primitives."""
    out: dict[str, list[Sphere]] = {}
    for c in collisions:
        out.setdefault(c.link, []).append((np.asarray(c.T_link_shape)[:3, 3], float(c.radius)))
    for v in doc.visuals:
        if v.kind != "mesh":
            out.setdefault(v.link, []).append((v.T_link_shape[:3, 3], _primitive_radius(v)))
    return out


def _primitive_radius(shape: UrdfShape) -> float:
    """Radius of the sphere about the shape's origin that holds it, m."""
    if shape.kind == "box":
        return 0.5 * float(np.linalg.norm(shape.size))
    if shape.kind == "cylinder":
        return float(np.hypot(shape.size[0], shape.size[1] / 2))
    if shape.kind == "capsule":
        return shape.size[0] + shape.size[1] / 2
    return shape.size[0]  # sphere


# ---- mimic ranges --------------------------------------------------------------------------------------------------
def mimic_range_flags(joints: Sequence[JointInfo]) -> list[Flag]:
    """Coupled joints that their source's range drives outside their own limits."""
    by_name = {j.name: j for j in joints}
    flags = []
    for j in joints:
        if j.actuated or j.source is None:
            continue
        src = by_name[j.source]
        a, b = sorted((j.multiplier * src.lower + j.offset, j.multiplier * src.upper + j.offset))
        excess = max(j.lower - a, b - j.upper, 0.0)
        tol = MIMIC_RANGE_TOLERANCE_M if j.type == "prismatic" else MIMIC_RANGE_TOLERANCE
        if excess > tol:
            unit = "m" if j.type == "prismatic" else "rad"
            flags.append(
                Flag(
                    "mimic_range",
                    j.name,
                    None,
                    excess,
                    tol,
                    unit,
                    f"joint '{j.name}' = {j.multiplier:g} * {j.source} + {j.offset:g}: {j.source}'s range "
                    f"[{src.lower:.4g}, {src.upper:.4g}] maps to [{a:.4g}, {b:.4g}] {unit}, outside its "
                    f"limits [{j.lower:.4g}, {j.upper:.4g}] by {excess:.3g} {unit}",
                )
            )
    return flags
