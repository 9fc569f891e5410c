"""The URDF side of a hand: primitive shapes, links, joints, and their XML.

Only `revolute` and `fixed` joints; couplings as `<mimic>`; primitive geometry only. SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .text import fmt, fmt_all

GREY_PALM = (0.62, 0.63, 0.66, 1.0)
GREY_BASE = (0.32, 0.33, 0.36, 1.0)
GREY_MOUNT = (0.45, 0.46, 0.50, 1.0)
# axis of a URDF cylinder is its local z; this rotation (rpy, rad) lays it along x
ALONG_X = (0.0, math.pi / 2, 0.0)


@dataclass(frozen=True)
class Prim:
    """One primitive shape of a link, drawn and (unless `collide` is off) collided."""

    kind: str  # box | cylinder | sphere
    size: tuple  # m: box (x, y, z) full extents; cylinder (radius, length); sphere (radius,)
    xyz: tuple = (0.0, 0.0, 0.0)  # m, shape centre in the link frame
    rpy: tuple = (0.0, 0.0, 0.0)  # rad, shape orientation in the link frame
    rgba: tuple = GREY_PALM  # colour, each in [0, 1]
    material: str = "grey"  # URDF material name
    collide: bool = True  # also a collision shape


@dataclass(frozen=True)
class Link:
    """A URDF link: its shapes and (unless it is a massless frame) its inertial."""

    name: str
    prims: list = field(default_factory=list)  # [Prim]
    mass: float | None = None  # kg; None for a massless frame
    com: tuple = (0.0, 0.0, 0.0)  # m, centre of mass in the link frame
    inertia: np.ndarray | None = None  # (3, 3) kg·m², about the com, in link axes


@dataclass(frozen=True)
class Joint:
    """A URDF joint; `lower` … `velocity` and `mimic` only matter for revolute joints."""

    name: str
    type: str  # revolute | fixed
    parent: str
    child: str
    xyz: tuple = (0.0, 0.0, 0.0)  # m, child frame origin in the parent frame
    rpy: tuple = (0.0, 0.0, 0.0)  # rad, child frame orientation in the parent frame
    axis: tuple = (0.0, 0.0, 1.0)  # unit axis in the joint frame
    lower: float = 0.0  # rad
    upper: float = 0.0  # rad
    effort: float = 0.0  # N·m
    velocity: float = 0.0  # rad/s
    mimic: tuple | None = None  # (source joint, multiplier, offset rad): q = multiplier · q_source + offset


def _geom_xml(p: Prim) -> str:
    if p.kind == "box":
        return f'<box size="{fmt_all(p.size)}"/>'
    if p.kind == "cylinder":
        return f'<cylinder radius="{fmt(p.size[0])}" length="{fmt(p.size[1])}"/>'
    if p.kind == "sphere":
        return f'<sphere radius="{fmt(p.size[0])}"/>'
    raise ValueError(f"unknown primitive {p.kind!r}; valid: box, cylinder, sphere")


def _inertial_xml(lk: Link) -> list[str]:
    inertia = lk.inertia
    return [
        "    <inertial>",
        f'      <origin xyz="{fmt_all(lk.com)}" rpy="0 0 0"/>',
        f'      <mass value="{fmt(lk.mass)}"/>',
        f'      <inertia ixx="{fmt(inertia[0, 0])}" ixy="{fmt(inertia[0, 1])}" ixz="{fmt(inertia[0, 2])}" '
        f'iyy="{fmt(inertia[1, 1])}" iyz="{fmt(inertia[1, 2])}" izz="{fmt(inertia[2, 2])}"/>',
        "    </inertial>",
    ]


def _shape_xml(tag: str, name: str, p: Prim) -> list[str]:
    """A `<visual>` (with its material) or `<collision>` element of one primitive."""
    out = [
        f'    <{tag} name="{name}">',
        f'      <origin xyz="{fmt_all(p.xyz)}" rpy="{fmt_all(p.rpy)}"/>',
        f"      <geometry>{_geom_xml(p)}</geometry>",
    ]
    if tag == "visual":
        out.append(f'      <material name="{p.material}"><color rgba="{fmt_all(p.rgba)}"/></material>')
    return out + [f"    </{tag}>"]


def link_xml(lk: Link) -> list[str]:
    """The `<link>` element's lines: inertial, then every visual, then the colliding shapes."""
    if lk.mass is None and not lk.prims:
        return [f'  <link name="{lk.name}"/>']
    out = [f'  <link name="{lk.name}">']
    if lk.mass is not None:
        out += _inertial_xml(lk)
    for i, p in enumerate(lk.prims):
        out += _shape_xml("visual", f"{lk.name}_v{i}", p)
    for i, p in enumerate(q for q in lk.prims if q.collide):
        out += _shape_xml("collision", f"{lk.name}_c{i}", p)
    out.append("  </link>")
    return out


def joint_xml(j: Joint) -> list[str]:
    """The `<joint>` element's lines."""
    out = [
        f'  <joint name="{j.name}" type="{j.type}">',
        f'    <parent link="{j.parent}"/>',
        f'    <child link="{j.child}"/>',
        f'    <origin xyz="{fmt_all(j.xyz)}" rpy="{fmt_all(j.rpy)}"/>',
    ]
    if j.type == "revolute":
        out += [
            f'    <axis xyz="{fmt_all(j.axis)}"/>',
            f'    <limit lower="{fmt(j.lower)}" upper="{fmt(j.upper)}" effort="{fmt(j.effort)}" '
            f'velocity="{fmt(j.velocity)}"/>',
        ]
        if j.mimic:
            out.append(f'    <mimic joint="{j.mimic[0]}" multiplier="{fmt(j.mimic[1])}" offset="{fmt(j.mimic[2])}"/>')
    out.append("  </joint>")
    return out


def urdf_text(robot: str, title: str, source: str, links, joints) -> str:
    """The whole URDF file of a hand: header comments, every link, then every joint."""
    out = [
        '<?xml version="1.0"?>',
        f"<!-- {title}. Generated by hands/generate.py from {source}; do not edit by hand. -->",
        "<!-- SI units (m, kg, rad, N·m). Provenance of every number: README.md next to this file. -->",
        f'<robot name="{robot}">',
    ]
    for lk in links:
        out.extend(link_xml(lk))
    for j in joints:
        out.extend(joint_xml(j))
    out.append("</robot>")
    return "\n".join(out) + "\n"
